"""Short videos of evaluated episodes: ``hdsumo evaluate ... --videos N``.

The first ``n`` finished episodes of each policy and of the Human baseline (by recording and ego), and up
to :data:`COLLISION_CAP` more of each policy's collisions, are driven again, in this process, exactly as
the evaluation drove them (the same environment settings, seed and episode,
:func:`hdsumo.eval.tasks.policy_episode`), with ``render_mode="rgb_array_list"``, and written as MP4s at the
decision rate to ``<results>/videos/<policy>/<recording>-ego<id>.mp4``. The Human's ego is held on its log. A
collision's last picture is saved beside its video (``...-collision.png``); ``hdsumo report`` links the
videos and shows those stills.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from PIL import Image

VIDEOS = "videos"
COLLISION_CAP = 5  # collision episodes filmed per policy, beyond the first n episodes
STILL = "-collision.png"  # the picture of a collision's last step, beside its video
MAX_VIDEOS = 100  # episodes filmed per policy (--videos N): each is a SUMO run and an MP4 of megabytes


def check_video_count(n: int) -> int:
    """``n`` videos per policy; raises ValueError unless it is a whole number from 0 to :data:`MAX_VIDEOS`
    (checked before the evaluation that they film starts)."""
    from hdsumo.common.checks import check_count

    return check_count("videos", n, 0, MAX_VIDEOS)


def write_videos(results: Path | str, n: int) -> list[Path]:
    """Film ``n`` episodes per policy (and Human) of an evaluation folder; returns the video files."""
    from hdsumo.agents.common import load_policy
    from hdsumo.common.atomic import replacing
    from hdsumo.env.envs import HighDEnv, HighDMultiEnv
    from hdsumo.eval.metrics import HUMAN
    from hdsumo.eval.results import load_episodes, read_manifest
    from hdsumo.eval.tasks import policy_episode
    from hdsumo.sim.render import video_writer

    check_video_count(n)
    results = Path(results)
    manifest = read_manifest(results)  # refuses one that names code to import
    episodes = load_episodes(results, manifest=manifest)
    episodes = episodes[episodes["rollout"] == 0]  # the episodes the tables count
    specs = {p["label"]: p for p in manifest["policies"]}
    written: list[Path] = []
    for label in [HUMAN, *specs]:
        mine = episodes[episodes["policy"] == label].sort_values(["recording", "ego_id"])
        # the same first n episodes for every policy, and then its collisions (a researcher sees why)
        crashes = mine[mine["collision"] == 1].head(COLLISION_CAP) if "collision" in mine else mine.head(0)
        chosen = mine.head(n)
        chosen = pd.concat([chosen, crashes[~crashes.index.isin(chosen.index)]])
        if chosen.empty:
            continue
        spec = specs.get(label)
        kwargs = _env_kwargs(spec["env_kwargs"] if spec else {}, manifest)
        multi = spec is not None and manifest.get("egos_at_once", 1) > 1
        if multi:
            env = HighDMultiEnv(num_egos=manifest["egos_at_once"], render_mode="rgb_array_list", **kwargs)
        else:
            env = HighDEnv(render_mode="rgb_array_list", **kwargs)
        try:
            policy = None
            if spec is not None:
                policy = load_policy(spec["folder"])
            for row in chosen.itertuples():
                recording, ego, seed = str(row.recording), int(row.ego_id), int(row.seed)
                if policy is None:
                    _hold_on_log(env, recording, ego)
                else:
                    policy_episode(env, policy, seed, recording, ego, bool(spec.get("deterministic", True)))
                path = results / VIDEOS / label / f"{recording}-ego{ego}.mp4"
                frames = env.render()
                with video_writer(path, env.metadata["render_fps"]) as writer:
                    for frame in frames:
                        writer.append_data(frame)
                written.append(path)
                if getattr(row, "collision", 0) == 1 and len(frames):
                    still = path.with_name(path.stem + STILL)
                    with replacing(still) as tmp:
                        Image.fromarray(frames[-1]).save(tmp)
                    written.append(still)
        finally:
            env.close()
    return written


def _env_kwargs(policy_kwargs: dict[str, Any], manifest: dict[str, Any]) -> dict[str, Any]:
    from hdsumo.eval.results import MANIFEST_DEFAULTS

    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in policy_kwargs.items()}
    return {
        **kwargs,
        "scenario_root": manifest["scenario_root"],
        "traffic": manifest.get("traffic", MANIFEST_DEFAULTS["traffic"]),
    }


def _hold_on_log(env: Any, recording: str, ego: int) -> None:
    """The recorded driver's episode: the ego placed on its log until its time or the stretch ends."""
    env.reset(options={"recording": recording, "ego_id": ego, "hold_on_log": True})
    while True:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        if terminated or truncated:
            return


def video_links(results: list[Path], report_dir: Path) -> list[str]:
    """Markdown lines linking every video of the results folders, relative to the report folder."""
    import os
    from urllib.parse import quote

    from hdsumo.study.paper_table import escape_markdown

    lines, stills = [], []
    for r in results:
        for path in sorted((Path(r) / VIDEOS).glob("*/*.mp4")):
            rel = Path(os.path.relpath(path, report_dir)).as_posix()
            still = path.with_name(path.stem + STILL)
            crashed = " (collision)" if still.is_file() else ""
            who, what = escape_markdown(path.parent.name), escape_markdown(path.stem)
            lines.append(f"- {who}: [{what}]({quote(rel)}){crashed}")
            if still.is_file():
                still_rel = Path(os.path.relpath(still, report_dir)).as_posix()
                stills += [f"**{who}, {what}**", "", f"![collision]({quote(still_rel)})", ""]
    if not lines:
        return []
    return ["## Videos", "", *lines, "", *(["### Collisions", "", *stills] if stills else [])]


def watch_episode(config: Any) -> str:
    """Drive one episode in sumo-gui at real time, the ego in red: the first policy of an
    :class:`~hdsumo.eval.plan.EvalConfig` (or, without one, the recorded driver) on its first recording's
    first selected ego, with the evaluation's settings and seed. Returns a one-line summary. Needs a display.
    """
    from hdsumo.agents.common import load_policy
    from hdsumo.data.builtin import ensure_scenarios
    from hdsumo.datatypes.scenario import recording_name
    from hdsumo.env.envs import HighDEnv
    from hdsumo.eval.evaluate import episode_seed, policy_specs, select_egos
    from hdsumo.eval.metrics import HUMAN, speed_mean
    from hdsumo.eval.tasks import policy_episode

    specs = policy_specs(config.policies[:1], config.sampling)
    spec = specs[0] if specs else None
    rid = config.recordings[0]
    ensure_scenarios([rid], config.highd_dir, config.scenario_root)
    recording = recording_name(rid)
    settings = {"scenario_root": config.scenario_root, "traffic": config.traffic}
    env = HighDEnv(gui=True, **_env_kwargs(spec.env_kwargs if spec else {}, settings))
    try:
        ego = select_egos(env.eligible_egos(recording), 1, config.seed, recording)[0]
        label = spec.label if spec else HUMAN
        seed = episode_seed(config.seed, label, recording, ego, 0)
        try:
            if spec is None:
                _hold_on_log(env, recording, ego)
                return f"watched {HUMAN} (the recorded driver) on {recording}, ego {ego}"
            policy = load_policy(spec.folder, device=config.device)  # as the evaluation would act
            trace, events = policy_episode(env, policy, seed, recording, ego, spec.deterministic)
        except Exception as err:
            if type(err).__name__ == "FatalTraCIError":  # the window was closed
                return f"sumo-gui was closed during {label} on {recording}, ego {ego}"
            raise
        speed = speed_mean(trace)
        end = f"{events['end']} after {trace.distance:.0f} m, {speed:.0f} km/h"
        return f"watched {label} on {recording}, ego {ego}: {end}"
    finally:
        env.close()

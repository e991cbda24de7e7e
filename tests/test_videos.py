"""`hdsumo evaluate --videos N`: the first N episodes of each policy and of Human, filmed as the evaluation
drove them, and linked from `hdsumo report`."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from hdsumo.agents.common import ActionSpec, Normaliser, Policy, register_policy
from hdsumo.env.observation import OBS_DIM
from hdsumo.eval.evaluate import EvalConfig, evaluate
from hdsumo.eval.metrics import HUMAN
from hdsumo.study.report import write_report
from hdsumo.study.videos import COLLISION_CAP, write_videos


@register_policy
class Coast(Policy):
    """No acceleration, straight ahead."""

    algo = "test-coast"

    def _act(self, obs: np.ndarray, deterministic: bool) -> np.ndarray:
        return np.zeros((len(obs), 2), dtype=np.float32)

    def _save_weights(self, directory: Path) -> None:
        pass

    def _load_weights(self, directory: Path) -> None:
        pass


def test_videos_of_evaluated_episodes_linked_from_the_report(nets: Path, tmp_path: Path) -> None:
    identity = Normaliser(np.zeros(OBS_DIM, np.float32), np.ones(OBS_DIM, np.float32))
    coast = Coast({}, identity, ActionSpec()).save(tmp_path / "coast")
    out = tmp_path / "results"
    config = EvalConfig(
        policies=(str(coast),), recordings=(7,), egos_per_recording=3, scenario_root=str(nets)
    )
    episodes = evaluate(config, out).episodes
    films = write_videos(out, 2)
    movies = [f for f in films if f.suffix == ".mp4"]
    # the first 2 episodes of each driver (the log never collides), and coasting's collisions beyond them
    coasting = episodes[episodes["policy"] == "coast"].sort_values(["recording", "ego_id"])
    beyond = int(coasting["collision"].iloc[2:].sum())
    assert len([f for f in movies if f.parent.name == HUMAN]) == 2
    assert len([f for f in movies if f.parent.name == "coast"]) == 2 + beyond
    expected = len(movies)
    for film in movies:
        ego = int(film.stem.rsplit("-ego", 1)[1])
        row = episodes[(episodes["policy"] == film.parent.name) & (episodes["ego_id"] == ego)].iloc[0]
        reader = imageio.get_reader(film)
        try:
            frames = reader.count_frames()
        finally:
            reader.close()
        if film.parent.name == "coast":  # the same episode again: its reset's picture and one per decision
            assert frames == int(row["steps"]) + 1
        else:
            assert frames > 10
    report = write_report([out])[0]
    text = report.read_text()
    assert "## Videos" in text
    links = [
        line.split("](")[1].split(")")[0]  # "- [name](path)" and maybe " (collision)"
        for line in text.splitlines()
        if line.startswith("- ") and ".mp4" in line
    ]
    assert len(links) == expected and all((report.parent / link).is_file() for link in links)


def test_collisions_are_filmed_and_shown_as_stills(nets: Path, policies, tmp_path: Path) -> None:  # noqa: F811
    out = tmp_path / "results"
    config = EvalConfig(policies=(str(policies["brake"]),), recordings=(7,), egos_per_recording=None,
                        scenario_root=str(nets))  # fmt: skip
    episodes = evaluate(config, out).episodes
    brake = episodes[episodes["policy"] == "brake"].sort_values(["recording", "ego_id"])
    crashes = brake[brake["collision"] == 1]
    assert len(crashes) > COLLISION_CAP  # more collisions than are filmed
    films = write_videos(out, 1)
    stills = [f for f in films if f.suffix == ".png"]
    filmed = {
        int(f.stem.rsplit("-ego", 1)[1]) for f in films if f.parent.name == "brake" and f.suffix == ".mp4"
    }
    expected = set(crashes["ego_id"].head(COLLISION_CAP)) | {int(brake.iloc[0]["ego_id"])}
    assert filmed == expected and len(stills) == min(len(crashes), COLLISION_CAP)
    for still in stills:
        assert still.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = write_report([out])[0].read_text()
    assert "### Collisions" in text and text.count("](../videos/brake/") >= 2 * len(stills)
    assert text.count("(collision)") == len(stills)

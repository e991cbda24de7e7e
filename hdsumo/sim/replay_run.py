"""``hdsumo replay``'s run: the rules its options obey, the replay (or video) they ask for, and the line it
prints. The command line only parses the options and prints; messages name the options as it spells them.
"""

from __future__ import annotations

import time
from pathlib import Path

from hdsumo.datatypes.scenario import Scenario
from hdsumo.sim.replay import ReplayStats, replay_scenario


def check_replay_options(
    begin: float | None, end: float | None, video: Path | None, gui: bool, fcd_output: Path | None
) -> None:
    """Raises ValueError for options that do not go together (``--end`` not after ``--begin``, ``--video``
    with ``--gui`` or ``--fcd-output``), or ``--gui`` without a display."""
    if begin is not None and end is not None and end <= begin:
        raise ValueError(f"--end ({end}) must be after --begin ({begin})")
    if video is not None and (gui or fcd_output):
        raise ValueError("--video replays headless by itself: use it without --gui and --fcd-output")
    if gui:
        from hdsumo.sim.render import has_display

        if not has_display():
            raise ValueError("--gui needs a display (DISPLAY is not set); --video writes the replay headless")


def replay_video_line(scenario: Scenario, video: Path, begin: float | None, end: float | None) -> str:
    """Write the replay of ``begin``..``end`` [s] to ``video`` (:func:`hdsumo.sim.render.replay_video`);
    returns the line that says so, with its frames and wall time [s]."""
    from hdsumo.sim.render import replay_video

    t0 = time.perf_counter()
    frames = replay_video(scenario, video, begin, end)
    return f"{video}: {frames} frames in {time.perf_counter() - t0:.1f} s"


def replay_line(
    scenario: Scenario,
    gui: bool,
    begin: float | None,
    end: float | None,
    fcd_output: Path | None,
    speed: float | None,
) -> str:
    """Replay ``begin``..``end`` [s] of ``scenario`` (:func:`hdsumo.sim.replay.replay_scenario`, writing
    SUMO's floating-car data to ``fcd_output`` if given); returns its summary line."""
    args = ["--fcd-output", str(fcd_output)] if fcd_output else []
    stats = replay_scenario(scenario, gui=gui, begin=begin, end=end, sumo_args=args, speed=speed)
    return summary_line(scenario, stats, paced=speed is not None or gui)


def summary_line(scenario: Scenario, stats: ReplayStats, paced: bool) -> str:
    """A replay's frames, simulated and wall time [s], real-time factor, SUMO collisions and teleports.

    ``paced``: the replay was held to a real-time multiple (``--speed``, or sumo-gui), so its wall time is
    the whole run's, pacing included (:attr:`ReplayStats.run_seconds`); else that of the steps alone."""
    wall = stats.run_seconds if paced else stats.wall_seconds
    simulated = stats.frames * scenario.step_length
    factor = simulated / wall if wall > 0 else float("inf")
    return (
        f"{scenario.name}: {stats.frames} frames ({simulated:.1f} s) in {wall:.2f} s wall, "
        f"{factor:.{0 if factor >= 10 else 2}f}x real time; {len(stats.collisions)} SUMO collisions, "
        f"{stats.teleports} teleports" + ("; the sumo-gui window was closed" if stats.window_closed else "")
    )

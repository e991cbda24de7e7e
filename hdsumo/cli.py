"""The ``hdsumo`` command line: ``synth``, ``convert`` and ``replay`` (``train``, ``evaluate`` and
``report`` follow as they are built)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

import hdsumo

app = typer.Typer(
    name="hdsumo",
    help="highD drone recordings as SUMO scenarios, for human-like highway driving research.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
err = Console(stderr=True, soft_wrap=True)
out = Console(soft_wrap=True)

HighdDir = Annotated[
    Path | None,
    typer.Option(
        "--highd-dir",
        help="highD folder (the download's root or its data/). Default: $HDSUMO_HIGHD_DIR, "
        "else the built-in synthetic recordings.",
        show_default=False,
    ),
]


def _fail(message: str) -> typer.Exit:
    err.print(f"[bold red]error:[/] {message}", highlight=False)
    return typer.Exit(code=2)


def _progress() -> Progress:
    return Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        console=err, transient=False,
    )  # fmt: skip


def _version(value: bool) -> None:
    if value:
        out.print(f"hdsumo {hdsumo.__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """highD drone recordings as SUMO scenarios, for human-like highway driving research."""


@app.command()
def synth(
    recordings: Annotated[
        str, typer.Option("--recordings", "-r", help="Recording ids, e.g. 7, track_07, 1-60 or 1-3,7.")
    ] = "1-60",
    out_dir: Annotated[
        Path, typer.Option("--out", "-o", help="Folder that receives the NN_*.csv files.")
    ] = Path("data/highd-synth"),
    duration: Annotated[
        float | None,
        typer.Option(help="Length of each recording in seconds. Default: full length (17 min).", min=1.0),
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help="Random seed. Default: derived from each recording id.")
    ] = None,
) -> None:
    """Write synthetic recordings in the exact highD format, with SUMO driving the traffic.

    Each recording gets its location (2+2 or 3+3 lanes, lane widths, speed limit), free or dense
    traffic, cars and trucks; the same id and seed always give the same files.
    """
    from hdsumo.converters.highd import parse_recording_spec
    from hdsumo.synth import synthesize_recording

    try:
        ids = parse_recording_spec(recordings)
    except ValueError as e:
        raise _fail(f"--recordings: {e}") from None
    with _progress() as progress:
        task = progress.add_task("synth", total=len(ids))
        for rid in ids:
            progress.update(task, description=f"synth {rid:02d}")
            t0 = time.perf_counter()
            files = synthesize_recording(rid, out_dir, duration=duration, seed=seed)
            progress.console.print(
                f"{files['tracks'].name} ... {time.perf_counter() - t0:.1f} s", highlight=False
            )
            progress.advance(task)
    out.print(f"wrote {len(ids)} recording(s) to {out_dir}")


def _available_recordings(highd_dir: Path | None) -> list[int]:
    from hdsumo.converters.highd import parse_recording_id, resolve_data_dir

    data_dir = resolve_data_dir(highd_dir)
    if data_dir is None:
        return list(range(1, 61))
    ids = sorted(parse_recording_id(p.name.split("_", 1)[0]) for p in data_dir.glob("*_recordingMeta.csv"))
    if not ids:
        raise _fail(f"{data_dir}: no NN_recordingMeta.csv files found")
    return ids


@app.command()
def convert(
    recordings: Annotated[
        str | None,
        typer.Argument(help="Recording(s) to convert: track_07, 07, 7, a range 1-15 or a list 1,3,5-7."),
    ] = None,
    highd_dir: HighdDir = None,
    out_dir: Annotated[
        Path, typer.Option("--out", "-o", help="Parent folder of the scenario folders.")
    ] = Path("sumo_nets"),
    all_recordings: Annotated[
        bool, typer.Option("--all", help="Convert every recording of the highD folder.")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing scenario folders.")] = False,
) -> None:
    """Convert highD recordings to SUMO scenarios: network, routes, .sumocfg and trajectories.

    Writes OUT/track_NN/ atomically; an existing folder is kept unless --force is given.
    """
    from hdsumo.converters.highd import HighDFormatError, load_recording, parse_recording_spec
    from hdsumo.converters.scenario import convert_recording
    from hdsumo.simulation import SumoError

    if all_recordings == (recordings is not None):
        raise _fail("give either recordings (e.g. track_07 or 1-15) or --all")
    try:
        ids = _available_recordings(highd_dir) if all_recordings else parse_recording_spec(recordings or "")
    except (ValueError, HighDFormatError) as e:
        raise _fail(str(e)) from None
    with _progress() as progress:
        task = progress.add_task("convert", total=len(ids))
        for rid in ids:
            progress.update(task, description=f"convert track_{rid:02d}")
            t0 = time.perf_counter()
            try:
                recording = load_recording(highd_dir, rid)
                folder, written = convert_recording(recording, out_dir, force=force)
            except (HighDFormatError, SumoError) as e:
                progress.stop()
                raise _fail(str(e)) from None
            what = "written" if written else "exists, kept (use --force to overwrite)"
            progress.console.print(
                f"{folder} ... {what}, {len(recording.tracks_meta)} vehicles, "
                f"{time.perf_counter() - t0:.1f} s",
                highlight=False,
            )
            progress.advance(task)


@app.command()
def replay(
    scenario: Annotated[str, typer.Argument(help="Scenario: track_07, 07, 7, or a scenario folder.")],
    root: Annotated[Path, typer.Option("--root", help="Folder holding the scenario folders.")] = Path(
        "sumo_nets"
    ),
    gui: Annotated[
        bool, typer.Option("--gui", help="Open sumo-gui (through TraCI) instead of headless.")
    ] = False,
    fcd_output: Annotated[
        Path | None,
        typer.Option("--fcd-output", help="Write SUMO's floating-car data (positions) to this file."),
    ] = None,
    begin: Annotated[float | None, typer.Option(help="Start at this recording time [s].", min=0.0)] = None,
    end: Annotated[float | None, typer.Option(help="Stop at this recording time [s].", min=0.0)] = None,
) -> None:
    """Replay a converted scenario in SUMO: every recorded vehicle forced along its log with moveToXY.

    Headless by default (libsumo); prints frames, wall time and the real-time factor.
    """
    from hdsumo.converters.scenario import ScenarioError, load_scenario
    from hdsumo.replay import replay_scenario
    from hdsumo.simulation import SumoError

    if begin is not None and end is not None and end <= begin:
        raise _fail(f"--end ({end}) must be after --begin ({begin})")
    try:
        sc = load_scenario(scenario, root)
        args = ["--fcd-output", str(fcd_output)] if fcd_output else []
        stats = replay_scenario(sc, gui=gui, begin=begin, end=end, sumo_args=args)
    except (ScenarioError, SumoError) as e:
        raise _fail(str(e)) from None
    simulated = stats.frames * sc.step_length
    factor = simulated / stats.wall_seconds if stats.wall_seconds > 0 else float("inf")
    out.print(
        f"{sc.name}: {stats.frames} frames ({simulated:.1f} s) in {stats.wall_seconds:.2f} s wall, "
        f"{factor:.0f}x real time; {len(stats.collisions)} SUMO collisions, {stats.teleports} teleports",
        highlight=False,
    )

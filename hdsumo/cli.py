"""The ``hdsumo`` command line: ``synth``, ``convert``, ``replay``, ``train``, ``evaluate``, ``experiment``
and ``report``."""

from __future__ import annotations

import functools
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, ParamSpec, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

import hdsumo
from hdsumo.agents.registry import trainable
from hdsumo.common.defaults import (
    BUILTIN_IDS,
    EGOS_PER_RECORDING,
    SYNTH_DIR,
    TEST_RECORDINGS,
    TRAIN_RECORDINGS,
    VAL_RECORDINGS,
    recording_spec,
)
from hdsumo.common.paths import SCENARIO_ROOT
from hdsumo.env.config import EnvConfig
from hdsumo.env.control import ControlConfig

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


ScenarioRoot = Annotated[
    Path, typer.Option("--scenario-root", help="Folder holding (or receiving) the scenario folders.")
]
# The names --scenario-root had before 0.2 (convert: --out/-o; replay, evaluate, experiment: --root), kept
# hidden for one release so that scripts written against 0.1 keep working, with a warning.
OldConvertOut = Annotated[Path | None, typer.Option("--out", "-o", hidden=True, show_default=False)]
OldRoot = Annotated[Path | None, typer.Option("--root", hidden=True, show_default=False)]


def _scenario_root(ctx: typer.Context, root: Path, old: Path | None, old_name: str) -> Path:
    """The scenario root from ``--scenario-root`` or from its deprecated name (never both)."""
    if old is None:
        return root
    # --scenario-root has a default, so only the context knows whether the user gave it too
    source = ctx.get_parameter_source("root")
    if source is not None and source.name == "COMMANDLINE":
        raise _fail(f"give --scenario-root or {old_name} (deprecated), not both")
    _warn(f"{old_name} is deprecated, use --scenario-root; {old_name} will be removed in 0.3")
    return old


def _device_option(does: str) -> typer.models.OptionInfo:
    # default cpu, not auto: a machine with a GPU would otherwise get other (not bit-for-bit repeatable)
    # results than the same command elsewhere, and hdsumo's small MLPs, fed a few rows at a time beside
    # SUMO, gain little from one
    return typer.Option(
        "--device",
        help=f"Where torch {does}: cpu, cuda, cuda:N, or auto (CUDA when torch sees a GPU, else cpu). "
        "Default cpu: the same results on every machine, bit for bit.",
    )


def _check_device(name: str, exists: bool = True) -> str:
    """``--device``'s value as given (``auto`` stays auto, resolved where the work runs), refused (exit 2)
    before any work: its form, and with ``exists`` that torch has it here."""
    from hdsumo.agents.nets import check_device, resolve_device

    try:
        if exists:
            resolve_device(name)
        return check_device(name)
    except ValueError as e:
        raise _fail(f"--device: {e}") from None


def _fail(message: str) -> typer.Exit:
    # escaped: a message's own brackets ([[drivers]], a path like run[1]) are text, not rich markup
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False)
    return typer.Exit(code=2)


def program() -> None:
    """The ``hdsumo`` program (the console script and ``python -m hdsumo``): :data:`app` as a process of its
    own. What it changes is the process's, so it is done here rather than in :data:`app`, which a caller
    may run inside a process of its own (typer's ``CliRunner``, a notebook):

    - Ctrl-C is Python's alone: pyarrow swaps in a SIGINT handler of its own for each CSV read and re-sends
      the signal when the read ends, one more place where a Ctrl-C can be lost or arrive twice. Our reads
      take under a second, so an interrupt waits for the read.
    - The first Ctrl-C raises KeyboardInterrupt, as Python's own handler does; further ones are ignored
      (:func:`_interrupt_once`). One more Ctrl-C while the command stops (a training run saving its
      checkpoint, the line that says how to resume, Python's exit) would otherwise raise a second
      KeyboardInterrupt wherever Python then is, and print its traceback. A process started with SIGINT
      ignored (``nohup``, a background job) keeps it ignored.
    """
    import pyarrow

    pyarrow.enable_signal_handlers(False)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt_once)
    app(prog_name="hdsumo")


def _interrupt_once(signum: int, frame: object) -> None:
    """The program's SIGINT handler: ignore SIGINT from now on, then raise KeyboardInterrupt. Ignoring comes
    first, inside the handler, so no later Ctrl-C finds a moment where it would still raise."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


P = ParamSpec("P")
R = TypeVar("R")


def _stops_on_os_errors(command: Callable[P, R]) -> Callable[P, R]:
    """``command``, ended by an ``OSError`` (a full disk, an unwritable --out) with one error line naming the
    file and the reason, not a traceback. The files a command writes are written whole or not at all
    (:mod:`hdsumo.common.atomic`), so a rerun once there is room finds nothing half-written."""

    @functools.wraps(command)
    def run(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return command(*args, **kwargs)
        except OSError as e:
            raise _fail(_os_error_line(e)) from None

    return run


def _os_error_line(e: OSError) -> str:
    from hdsumo.common.atomic import while_writing

    # pyarrow's message, imageio-ffmpeg's pages: the errno says it in the words every tool uses
    reason = os.strerror(e.errno) if e.errno else (str(e).splitlines() or [type(e).__name__])[0]
    if e.filename is None:
        return reason
    return f"{'could not write ' if while_writing(e) else ''}{e.filename}: {reason}"


def _warn(message: str) -> None:
    err.print(f"[yellow]warning:[/] {message}", highlight=False)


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
    if os.environ.get("HDSUMO_BUILTIN_DURATION"):  # read deep inside a command, once at work: checked first
        from hdsumo.data.builtin import builtin_duration

        try:
            builtin_duration()
        except ValueError as e:
            raise _fail(str(e)) from None


@app.command()
@_stops_on_os_errors
def synth(
    recordings: Annotated[
        str, typer.Option("--recordings", "-r", help="Recording ids, e.g. 7, track_07, 1-60 or 1-3,7.")
    ] = recording_spec(BUILTIN_IDS),
    out_dir: Annotated[
        Path, typer.Option("--out", "-o", help="Folder that receives the NN_*.csv files.")
    ] = SYNTH_DIR,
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
    from hdsumo.data.synth import synthesize_recording
    from hdsumo.data.synth.plan import check_duration

    try:
        ids = parse_recording_spec(recordings)
    except ValueError as e:
        raise _fail(f"--recordings: {e}") from None
    try:
        duration = None if duration is None else check_duration(duration)
    except ValueError as e:
        raise _fail(f"--{e}") from None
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


@app.command()
@_stops_on_os_errors
def convert(
    ctx: typer.Context,
    recordings: Annotated[
        str | None,
        typer.Argument(help="Recording(s) to convert: track_07, 07, 7, a range 1-15 or a list 1,3,5-7."),
    ] = None,
    highd_dir: HighdDir = None,
    root: ScenarioRoot = Path(SCENARIO_ROOT),
    old_out: OldConvertOut = None,
    all_recordings: Annotated[
        bool, typer.Option("--all", help="Convert every recording of the highD folder.")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing scenario folders.")] = False,
) -> None:
    """Convert highD recordings to SUMO scenarios: network, routes, .sumocfg and trajectories.

    Writes SCENARIO_ROOT/track_NN/ atomically; an existing folder is kept unless --force is given.
    """
    root = _scenario_root(ctx, root, old_out, "--out")
    from hdsumo.converters.highd import HighDFormatError, parse_recording_spec
    from hdsumo.data.conversion import available_recordings, convert_one
    from hdsumo.datatypes.scenario import recording_name
    from hdsumo.sim.simulation import SumoError

    if all_recordings == (recordings is not None):
        raise _fail("give either recordings (e.g. track_07 or 1-15) or --all")
    try:
        ids = available_recordings(highd_dir) if all_recordings else parse_recording_spec(recordings or "")
    except (ValueError, HighDFormatError) as e:
        raise _fail(str(e)) from None
    with _progress() as progress:
        task = progress.add_task("convert", total=len(ids))
        for rid in ids:
            progress.update(task, description=f"convert {recording_name(rid)}")
            t0 = time.perf_counter()
            try:
                folder, what = convert_one(rid, highd_dir, root, force)
            except (HighDFormatError, SumoError) as e:
                progress.stop()
                raise _fail(str(e)) from None
            progress.console.print(f"{folder} ... {what}, {time.perf_counter() - t0:.1f} s", highlight=False)
            progress.advance(task)


@app.command()
@_stops_on_os_errors
def replay(
    ctx: typer.Context,
    scenario: Annotated[str, typer.Argument(help="Scenario: track_07, 07, 7, or a scenario folder.")],
    root: ScenarioRoot = Path(SCENARIO_ROOT),
    old_root: OldRoot = None,
    gui: Annotated[
        bool, typer.Option("--gui", help="Open sumo-gui (through TraCI) instead of headless.")
    ] = False,
    fcd_output: Annotated[
        Path | None,
        typer.Option("--fcd-output", help="Write SUMO's floating-car data (positions) to this file."),
    ] = None,
    begin: Annotated[float | None, typer.Option(help="Start at this recording time [s].", min=0.0)] = None,
    end: Annotated[float | None, typer.Option(help="Stop at this recording time [s].", min=0.0)] = None,
    video: Annotated[
        Path | None,
        typer.Option(
            help="Write the replay top-down to this video (.mp4, or .gif), headless; no display needed."
        ),
    ] = None,
    speed: Annotated[
        float | None,
        typer.Option(
            help="Play at this multiple of real time (default with --gui: 1; headless: flat out).", min=0.01
        ),
    ] = None,
) -> None:
    """Replay a converted scenario in SUMO: every recorded vehicle forced along its log with moveToXY.

    Headless by default (libsumo); prints frames, wall time and the real-time factor. With --gui, sumo-gui
    plays the stretch by itself at --speed times real time, framed on the recorded road, and closes at the
    end (closing its window ends the replay).
    """
    root = _scenario_root(ctx, root, old_root, "--root")
    from hdsumo.datatypes.scenario import ScenarioError, load_scenario
    from hdsumo.sim.replay_run import check_replay_options, replay_line, replay_video_line
    from hdsumo.sim.simulation import SumoError

    try:
        check_replay_options(begin, end, video, gui, fcd_output)
    except ValueError as e:
        raise _fail(str(e)) from None
    try:
        sc = load_scenario(scenario, root)
        if video is not None:
            line = replay_video_line(sc, video, begin, end)
        else:
            line = replay_line(sc, gui, begin, end, fcd_output, speed)
    except (ScenarioError, SumoError) as e:
        raise _fail(str(e)) from None
    out.print(line, highlight=False)


@app.command()
@_stops_on_os_errors
def evaluate(
    ctx: typer.Context,
    policies: Annotated[
        list[Path] | None,
        typer.Option("--policy", "-p", help="A saved policy folder (repeat for several). None: Human only."),
    ] = None,
    recordings: Annotated[
        str, typer.Option("--recordings", "-r", help="Recording ids, e.g. 16-30 or 7,12.")
    ] = recording_spec(TEST_RECORDINGS),
    egos_per_recording: Annotated[
        int, typer.Option("--egos-per-recording", "-n", help="Egos drawn per recording.", min=1)
    ] = EGOS_PER_RECORDING,
    all_egos: Annotated[
        bool, typer.Option("--all-egos", help="Every eligible ego (overrides --egos-per-recording).")
    ] = False,
    workers: Annotated[int, typer.Option("--workers", "-w", help="Parallel worker processes.", min=1)] = 1,
    backend: Annotated[str, typer.Option(help="local (process pool) or ray.")] = "local",
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster address (ray.init). Default: start a local Ray.")
    ] = None,
    out_dir: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Results folder (resumed if it exists). Default: results/<policies>."
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of ego selection and episodes.")] = 0,
    traffic: Annotated[
        str,
        typer.Option(
            help="replay (vehicles follow their logs) or reactive (followers in the ego's way "
            "are handed over to SUMO's IDM)."
        ),
    ] = EnvConfig.traffic,
    egos_at_once: Annotated[
        int,
        typer.Option(
            "--egos-at-once", help="Drive each ego beside up to K-1 other policy-driven cars.", min=1
        ),
    ] = 1,
    root: ScenarioRoot = Path(SCENARIO_ROOT),
    old_root: OldRoot = None,
    highd_dir: HighdDir = None,
    stochastic: Annotated[
        bool,
        typer.Option(
            "--stochastic",
            help="Sample actions from every policy's distribution (MDN-BC's mixture, GAN's z, PPO's "
            "Gaussian) instead of acting on its mode; recorded in the results.",
        ),
    ] = False,
    videos: Annotated[
        int, typer.Option(help="Then film N episodes per policy (and Human) into <out>/videos/.", min=0)
    ] = 0,
    gui: Annotated[
        bool,
        typer.Option(
            "--gui",
            help="Instead of evaluating, watch one episode in sumo-gui at real time (the first policy on the "
            "first recording's first ego, the ego in red; Human without -p). Needs a display.",
        ),
    ] = False,
    rollouts: Annotated[
        int,
        typer.Option(
            "--rollouts",
            help="Episodes per (stochastic policy, ego), each with its own seed, for the realism score "
            "(a deterministic policy runs once).",
            min=1,
        ),
    ] = 1,
    constant_velocity: Annotated[
        bool,
        typer.Option(
            "--constant-velocity",
            help="Also evaluate the built-in constant-velocity driver (OUT/reference/ConstantVelocity), "
            "the realism score's floor.",
        ),
    ] = False,
    device: Annotated[str, _device_option("acts, in every worker")] = "cpu",
) -> None:
    """Drive every selected ego of every recording with every policy, headless, in the replayed traffic.

    Also scores the recorded drivers of the same egos (the Human baseline). Episodes stream to
    OUT/episodes/*.parquet; a rerun skips finished ones. Writes OUT/summary.csv per policy.
    """
    root = _scenario_root(ctx, root, old_root, "--root")
    from rich.progress import TimeRemainingColumn
    from rich.table import Table

    from hdsumo.converters.highd import HighDFormatError
    from hdsumo.datatypes.scenario import ScenarioError
    from hdsumo.eval.evaluate import EvaluationError
    from hdsumo.eval.evaluate import evaluate as run_evaluation
    from hdsumo.eval.options import EvaluateOptions, headline_table, plan_evaluation, result_line
    from hdsumo.eval.results import ERRORS_FILE, failure_summary
    from hdsumo.sim.simulation import SumoError
    from hdsumo.study.videos import check_video_count

    # Ray's workers resolve it on their own nodes: here only its form is checked
    device = _check_device(device, exists=backend != "ray")
    options = EvaluateOptions(
        tuple(policies or ()), recordings, egos_per_recording, all_egos, seed, workers, backend, ray_address,
        root, highd_dir, traffic, egos_at_once, stochastic, rollouts, device, constant_velocity, out_dir,
    )  # fmt: skip
    try:
        check_video_count(videos)
        config, out_dir = plan_evaluation(options)
    except (ValueError, EvaluationError, OSError) as e:
        raise _fail(str(e)) from None
    if gui:
        from hdsumo.sim.render import has_display
        from hdsumo.study.videos import watch_episode

        if not has_display():
            raise _fail("--gui needs a display (DISPLAY is not set); --videos N films episodes headless")
        try:
            line = watch_episode(config)
        except (EvaluationError, ScenarioError, HighDFormatError, SumoError, ValueError) as e:
            raise _fail(str(e)) from None
        out.print(line, highlight=False)
        return
    progress = Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("{task.fields[rate]} episodes/s"), TextColumn("{task.fields[retried]} retried"),
        TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=err, transient=False,
    )  # fmt: skip
    t0 = time.perf_counter()
    with progress:
        task = progress.add_task("evaluate", total=None, rate="-", retried=0)

        def on_retry(line: str) -> None:  # a Ray task lost with its worker or node, run again
            progress.update(task, retried=progress.tasks[0].fields["retried"] + 1)
            progress.console.print(f"retry: {line}", highlight=False, markup=False)

        def on_progress(n: int, total: int) -> None:
            progress.update(task, total=total, advance=n)
            done = progress.tasks[0].completed
            progress.update(task, rate=f"{done / max(time.perf_counter() - t0, 1e-9):.1f}")

        try:
            result = run_evaluation(config, out_dir, on_progress, warn=_warn, on_retry=on_retry)
        except (EvaluationError, ScenarioError, HighDFormatError, SumoError) as e:
            progress.stop()
            raise _fail(str(e)) from None
    out.print(result_line(out_dir, result), highlight=False)
    if len(result.episodes):
        headers, rows = headline_table(result.episodes)
        table = Table(*headers)
        for row in rows:
            table.add_row(*row)
        out.print(table)
    if videos:
        from hdsumo.study.videos import write_videos

        films = write_videos(out_dir, videos)
        out.print(f"{len(films)} videos in {out_dir / 'videos'}", highlight=False)
    if result.failed:  # a policy whose every episode failed is absent from the table: say so, and fail
        errors = escape(str(out_dir / ERRORS_FILE))  # a path's brackets are not markup
        err.print(f"[bold red]{result.failed} episode(s) failed[/] (all in {errors}):")
        for line in failure_summary(result.failures):
            err.print(f"  {line}", highlight=False, markup=False)
        raise typer.Exit(code=1)


@app.command()
@_stops_on_os_errors
def experiment(
    ctx: typer.Context,
    protocol_file: Annotated[
        Path | None,
        typer.Argument(
            help="A protocol TOML file, or the name of one shipped with hdsumo (e.g. yildirim2023; a file "
            "of that name wins).",
            show_default=False,
        ),
    ] = None,
    out_dir: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Study folder (resumed if it exists). Default: results/<name>[-quick]."
        ),
    ] = None,
    quick: Annotated[
        bool,
        typer.Option(
            "--quick", help="Shrink every budget (the protocol's \\[quick] table): minutes, not the result."
        ),
    ] = False,
    workers: Annotated[
        int | None,
        typer.Option("--workers", "-w", help="Evaluation workers (default: the protocol's).", min=1),
    ] = None,
    root: ScenarioRoot = Path(SCENARIO_ROOT),
    old_root: OldRoot = None,
    highd_dir: HighdDir = None,
    backend: Annotated[
        str,
        typer.Option(
            help="Expert data and evaluations on: local (process pool) or ray; training stays local."
        ),
    ] = "local",
    ray_address: Annotated[
        str | None, typer.Option(help="Ray cluster address (ray.init). Default: start a local Ray.")
    ] = None,
    list_shipped: Annotated[
        bool, typer.Option("--list", help="List the protocols shipped with hdsumo and exit.")
    ] = False,
    device: Annotated[str, _device_option("trains and acts (not part of the protocol)")] = "cpu",
) -> None:
    """Run a whole study from a protocol file: convert, expert data, train every driver for every seed,
    evaluate them and the Human baseline on the test recordings, and write the report (with the seed
    paper's Table 3 and confidence intervals). A rerun resumes; a changed protocol is refused."""
    root = _scenario_root(ctx, root, old_root, "--root")
    from hdsumo.converters.highd import HighDFormatError
    from hdsumo.datatypes.scenario import ScenarioError
    from hdsumo.eval.evaluate import EvaluationError
    from hdsumo.sim.simulation import SumoError
    from hdsumo.study.experiment import default_out_dir, resume_command, run_experiment
    from hdsumo.study.protocol import ProtocolError, load_protocol, shipped_descriptions

    if list_shipped:
        for name, description in shipped_descriptions().items():
            out.print(f"{name}: {description}", highlight=False, markup=False)
        return
    if protocol_file is None:
        raise _fail("give a protocol file or a shipped protocol's name (`hdsumo experiment --list`)")
    try:
        protocol = load_protocol(protocol_file, quick=quick)
    except ProtocolError as e:
        raise _fail(str(e)) from None
    device = _check_device(device, exists=backend != "ray")
    out_dir = out_dir or default_out_dir(protocol, quick)
    t0 = time.perf_counter()
    progress = _progress()
    task = None

    def on_progress(n: int, total: int) -> None:
        nonlocal task
        if task is None:
            progress.start()
            task = progress.add_task("episodes", total=total)
        progress.update(task, total=total, advance=n)
        if progress.tasks[0].finished:
            progress.stop()
            progress.remove_task(task)
            task = None

    try:
        files = run_experiment(
            protocol, out_dir, quick=quick, workers=workers, scenario_root=str(root),
            highd_dir=str(highd_dir) if highd_dir else None,
            status=lambda m: err.print(m, highlight=False, markup=False), on_progress=on_progress,
            backend=backend, ray_address=ray_address, device=device,
        )  # fmt: skip
    except KeyboardInterrupt:
        progress.stop()
        again = resume_command(protocol_file, out_dir, root, highd_dir, quick)
        err.print(f"interrupted; rerun the same command to resume: {again}", markup=False)
        raise typer.Exit(code=130) from None
    except (ProtocolError, EvaluationError, ScenarioError, HighDFormatError, SumoError, ValueError) as e:
        progress.stop()
        raise _fail(str(e)) from None
    except OSError:  # reported by the decorator, once the bar is gone
        progress.stop()
        raise
    progress.stop()
    out.print(f"{protocol.name}: {files[0]} ({time.perf_counter() - t0:.0f} s)", highlight=False)


@app.command()
@_stops_on_os_errors
def report(
    results: Annotated[list[Path], typer.Argument(help="Results folder(s) written by `hdsumo evaluate`.")],
    out_dir: Annotated[
        Path | None, typer.Option("--out", "-o", help="Report folder. Default: <first results>/report.")
    ] = None,
) -> None:
    """Write the comparison table (Markdown, CSV, JSON) and figures of one or more evaluations."""
    from hdsumo.study.report import ReportError, write_report

    try:
        files = write_report(results, out_dir, warn=lambda m: err.print(f"warning: {m}", highlight=False))
    except ReportError as e:
        raise _fail(str(e)) from None
    for f in files:
        out.print(str(f), highlight=False)


@app.command()
@_stops_on_os_errors
def train(
    algo: Annotated[str, typer.Option("--algo", "-a", help=f"{trainable()}.")],
    train_recordings: Annotated[
        str, typer.Option("--train-recordings", help="Recordings to imitate, e.g. 1-15 or 1,3,5-7.")
    ] = recording_spec(TRAIN_RECORDINGS),
    val_recordings: Annotated[
        str, typer.Option("--val-recordings", help="Held-out recordings for validation ('none': skip).")
    ] = recording_spec(VAL_RECORDINGS),
    out_dir: Annotated[
        Path | None, typer.Option("--out", "-o", help="Run folder. Default: runs/ALGO.", show_default=False)
    ] = None,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    epochs: Annotated[
        int | None,
        typer.Option(help="Training epochs (bc, mdn-bc, gan; catk-bc: rounds).", min=0, show_default=False),
    ] = None,
    timesteps: Annotated[
        int | None,
        typer.Option(help="Environment decisions (gail, air-gail).", min=0, show_default=False),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(help="Environment workers, one SUMO each (gail, air-gail).", min=1, show_default=False),
    ] = None,
    action_type: Annotated[
        str, typer.Option("--action-type", help="The env's action variant: continuous or discrete.")
    ] = ControlConfig.action_type,
    config_file: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help='JSON with "algo" (algorithm fields) and/or "run" (run fields), as a run\'s config.json.',
            show_default=False,
        ),
    ] = None,
    val_episodes: Annotated[
        int | None,
        typer.Option(help="Closed-loop held-out episodes (default 10).", min=0, show_default=False),
    ] = None,
    highd_dir: HighdDir = None,
    scenario_root: ScenarioRoot = Path(SCENARIO_ROOT),
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the run in --out from its last checkpoint.")
    ] = False,
    device: Annotated[str, _device_option("trains (also on --resume)")] = "cpu",
) -> None:
    """Train an imitation-learning driver on highD expert pairs and validate it on held-out recordings.

    Writes OUT/config.json, the policy (OUT/policy.json + weights, loadable by `hdsumo evaluate`),
    TensorBoard logs in OUT/tb and OUT/validation.json. Ctrl-C leaves a loadable checkpoint; --resume
    continues it (--epochs/--timesteps then give the new total).
    """
    from hdsumo.converters.highd import HighDFormatError

    device = _check_device(device)
    from hdsumo.agents.train import run_training
    from hdsumo.agents.train_options import (
        TrainOptions,
        interrupted_line,
        plan_run,
        progress_line,
        summary_line,
    )

    options = TrainOptions(
        algo, train_recordings, val_recordings, seed, action_type, scenario_root, device,
        highd_dir, epochs, timesteps, workers, val_episodes, config_file, out_dir,
    )  # fmt: skip
    try:
        trainer_cls, cfg, algo_overrides, out_dir = plan_run(options)
    except ValueError as e:
        raise _fail(str(e)) from None
    unit = trainer_cls.budget_field
    t0 = time.perf_counter()
    try:
        summary = run_training(
            cfg, algo_overrides, out_dir, resume=resume,
            listener=lambda step, metrics: err.print(progress_line(unit, step, metrics), highlight=False),
            status=lambda m: err.print(m, highlight=False),
        )  # fmt: skip
    except KeyboardInterrupt:
        err.print(interrupted_line(algo, out_dir))
        raise typer.Exit(code=130) from None
    except (FileExistsError, FileNotFoundError, ValueError, HighDFormatError) as e:
        raise _fail(str(e)) from None
    line = summary_line(algo, summary, unit, time.perf_counter() - t0, out_dir)
    out.print(line, highlight=False)

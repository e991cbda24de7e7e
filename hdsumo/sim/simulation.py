"""The one owner of the SUMO connection.

Everything in hdsumo that runs SUMO goes through :class:`SumoSimulation`: it starts SUMO (libsumo in
process by default, TraCI over a socket when a GUI is wanted), steps it and closes it. Nothing happens at
import time: libsumo is imported on first start, so that worker processes import it themselves.

libsumo holds one simulation per process. A second environment in a process runs in a worker process of
its own (:mod:`hdsumo.env.worker`, the faster way, measured); any other simulation started while libsumo is
taken (a replay beside an environment) runs SUMO as a process of its own over a TraCI connection of its
own, the same commands through the same :attr:`SumoSimulation.api`, and says so once. Asking for
``backend="libsumo"`` explicitly while libsumo is taken raises :class:`SumoError` instead.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import os
import subprocess
import warnings
from pathlib import Path
from typing import Any

_active: SumoSimulation | None = None
_connections = itertools.count()  # TraCI connection labels, unique in this process
_said_second = False

SECOND_SIMULATION = (
    "a libsumo simulation is already running in this process, so this one runs SUMO as a separate process "
    "over TraCI (several times slower per step; benchmarks/bench_envs_in_one_process.py measures it). For "
    "speed, run one simulation per process (worker processes)."
)


class SumoError(RuntimeError):
    """SUMO could not be started, or refused a command."""


def libsumo_taken(mine: SumoSimulation | None = None) -> bool:
    """Whether a libsumo simulation other than ``mine`` runs in this process (a start would go to TraCI)."""
    return _active is not None and _active is not mine


def sumo_home() -> Path:
    """The SUMO installation of the `eclipse-sumo` wheel (binaries in `bin/`, tools in `tools/`)."""
    import sumo  # the wheel's package: importing it only computes paths

    return Path(sumo.SUMO_HOME)


def sumo_binary(name: str) -> Path:
    """Path of a SUMO program (`sumo`, `sumo-gui`, `netconvert`, ...) from the installed wheel."""
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise SumoError(f"SUMO program {name!r} not found at {path}; is eclipse-sumo installed?")
    return path


def run_sumo_tool(name: str, args: list[str], cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """Run a SUMO program to completion; raise :class:`SumoError` with its output if it fails."""
    env = dict(os.environ, SUMO_HOME=str(sumo_home()))
    proc = subprocess.run(
        [str(sumo_binary(name)), *args], cwd=cwd, env=env, capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        raise SumoError(
            f"{name} failed (exit {proc.returncode}):\n{proc.stderr.strip() or proc.stdout.strip()}"
        )
    return proc


class SumoSimulation:
    """A running SUMO simulation, used as a context manager.

    Args:
        args: SUMO command-line options without the binary, e.g. ``["-c", "track_07.sumocfg"]``.
        gui: open sumo-gui (through TraCI) instead of running headless.
        backend: ``"libsumo"`` (in process, fast), ``"traci"`` (a SUMO process over a socket; the only
            choice with ``gui``), or None: libsumo headless, unless this process runs a libsumo simulation
            already, then TraCI.

    Attributes:
        api: the ``libsumo`` module or a TraCI connection; use its domains (``api.vehicle`` ...) for
            commands.
        backend: what the current (or last) start runs on.
    """

    def __init__(self, args: list[str], gui: bool = False, backend: str | None = None) -> None:
        self._asked = backend
        backend = backend or ("traci" if gui else "libsumo")
        if backend not in ("libsumo", "traci"):
            raise ValueError(f"backend must be 'libsumo' or 'traci', got {backend!r}")
        if gui and backend != "traci":
            raise ValueError("sumo-gui runs through traci; use backend='traci' with gui=True")
        self.args = list(args)
        self.gui = gui
        self.backend = backend
        self.api: Any = None

    def start(self, extra_args: list[str] | None = None) -> SumoSimulation:
        """Start SUMO with :attr:`args` plus ``extra_args`` (options for this start only)."""
        global _active, _said_second
        if not self.gui and self._asked is None:  # libsumo while it is free, each start anew
            self.backend = "libsumo" if _active is None else "traci"
            if self.backend == "traci" and not _said_second:
                _said_second = True
                warnings.warn(SECOND_SIMULATION, stacklevel=3)
        libsumo = self.backend == "libsumo"
        if _active is not None and libsumo:
            raise SumoError(
                "a libsumo simulation is already running in this process; close it first "
                "(libsumo holds one simulation per process; use one worker process per simulation)"
            )
        cmd = [str(sumo_binary("sumo-gui" if self.gui else "sumo")), *self.args, *(extra_args or [])]
        try:
            if libsumo:
                import libsumo as api

                api.start(cmd)
            else:  # a connection of its own: other TraCI simulations of this process are left alone
                import traci

                label = f"hdsumo-{next(_connections)}"
                with contextlib.redirect_stdout(io.StringIO()):  # its "Retrying in 1 seconds" as SUMO loads
                    traci.start(cmd, label=label, doSwitch=False, stdout=subprocess.DEVNULL)
                api = traci.getConnection(label)
        except Exception as err:  # libsumo raises its own TraCIException / FatalTraCIError
            raise SumoError(f"SUMO did not start with {' '.join(self.args)}: {err}") from err
        self.api = api
        if libsumo:
            _active = self
        return self

    def step(self, until: float = 0.0) -> None:
        """Advance one step (or up to time ``until`` in seconds)."""
        self.api.simulationStep(until)

    @property
    def time(self) -> float:
        """Current simulation time [s]."""
        return float(self.api.simulation.getTime())

    def close(self) -> None:
        global _active
        if self.api is None:
            return
        try:
            self.api.close()
        except Exception:  # noqa: BLE001 - SUMO already gone (it died or was closed elsewhere): nothing to close
            pass
        finally:
            self.api = None
            if _active is self:
                _active = None

    @property
    def running(self) -> bool:
        return self.api is not None

    def __enter__(self) -> SumoSimulation:
        return self.start() if self.api is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

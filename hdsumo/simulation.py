"""The one owner of the SUMO connection.

Everything in hdsumo that runs SUMO goes through :class:`SumoSimulation`: it starts SUMO (libsumo in
process by default, TraCI over a socket when a GUI is wanted), steps it and closes it. Nothing happens at
import time: libsumo is imported on first start, so that worker processes import it themselves.

libsumo holds one simulation per process; starting a second one while the first is open raises
:class:`SumoError` instead of silently sharing the first.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from types import ModuleType
from typing import Any

_active: SumoSimulation | None = None


class SumoError(RuntimeError):
    """SUMO could not be started, or refused a command."""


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
        backend: ``"libsumo"`` (in process, fast; the default headless) or ``"traci"`` (a SUMO process
            over a socket; the only choice with ``gui``).

    Attributes:
        api: the ``libsumo`` or ``traci`` module; use its domains (``api.vehicle`` ...) for commands.
    """

    def __init__(self, args: list[str], gui: bool = False, backend: str | None = None) -> None:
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
        global _active
        libsumo = self.backend == "libsumo"
        if _active is not None and libsumo:
            raise SumoError(
                "a libsumo simulation is already running in this process; close it first "
                "(libsumo holds one simulation per process; use one worker process per simulation)"
            )
        api: ModuleType
        if libsumo:
            import libsumo as api
        else:
            import traci as api
        binary = sumo_binary("sumo-gui" if self.gui else "sumo")
        try:
            api.start([str(binary), *self.args, *(extra_args or [])])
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

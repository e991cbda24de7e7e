"""The protocols of ``experiments/`` as the installed package ships them (``hdsumo.protocols``): found by a
bare name, listed with their descriptions, a path still winning; and, in a wheel installed into a fresh
virtualenv, a whole quick study run from outside the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

from conftest import REPO
from hdsumo.study.protocol import ProtocolError, find_protocol, load_protocol, shipped_protocols

SOURCE = sorted(p.stem for p in (REPO / "experiments").glob("*.toml"))


def _hdsumo(*args: str, cwd: Path, python: str = sys.executable, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [python, "-m", "hdsumo", *args], capture_output=True, text=True, cwd=cwd, env=os.environ | env,
        timeout=600,
    )  # fmt: skip


def test_every_protocol_of_experiments_is_shipped() -> None:
    assert SOURCE and list(shipped_protocols()) == SOURCE
    for name, resource in shipped_protocols().items():
        assert resource.read_text(encoding="utf-8") == (REPO / "experiments" / f"{name}.toml").read_text()
    assert load_protocol("yildirim2023") == load_protocol(REPO / "experiments" / "yildirim2023.toml")
    assert load_protocol("demo.toml", quick=True).name == "demo"


def test_a_path_wins_and_an_unknown_name_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demo").write_text('name = "mine"\n')
    assert find_protocol("demo") == Path("demo")  # the file here, not the shipped demo
    with pytest.raises(ProtocolError, match="demo: train_recordings: missing"):
        load_protocol("demo")
    assert find_protocol("yildirim2023") == shipped_protocols()["yildirim2023"]
    shipped = r"\(shipped: beyond-yildirim2023, demo, yildirim2023,"
    with pytest.raises(ProtocolError, match=rf"sub/demo: no such file.*{shipped}"):
        find_protocol("sub/demo")  # a path with folders is never a shipped name
    done = _hdsumo("experiment", "nosuch", cwd=tmp_path)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "nosuch: no such file, and no protocol of that name is shipped" in " ".join(done.stderr.split())


def test_experiment_list(tmp_path: Path) -> None:
    done = _hdsumo("experiment", "--list", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for name in SOURCE:
        description = tomllib.loads((REPO / "experiments" / f"{name}.toml").read_text())["description"]
        assert f"{name}: {description}" in done.stdout.splitlines()
    done = _hdsumo("experiment", cwd=tmp_path)
    assert done.returncode == 2 and "hdsumo experiment --list" in done.stderr


@pytest.mark.slow
def test_a_wheel_runs_the_quick_demo_from_anywhere(tmp_path: Path) -> None:
    """The wheel, installed (not editable) into a fresh virtualenv that borrows this one's dependencies,
    runs ``hdsumo experiment demo --quick`` from a folder outside the checkout."""
    wheels = tmp_path / "wheels"
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                            "-w", str(wheels), str(REPO)], capture_output=True, text=True)  # fmt: skip
    assert built.returncode == 0, built.stderr
    (wheel,) = wheels.glob("hdsumo-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = str(venv / "bin" / "python")
    purelib = "import sysconfig; print(sysconfig.get_path('purelib'))"
    site = Path(subprocess.check_output([python, "-c", purelib], text=True).strip())
    # this venv's dependencies, by a plain path line: it runs none of this venv's .pth files, so the
    # editable install's finder (which maps hdsumo to the checkout) stays out
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    installed = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps",
                                "--no-index", str(wheel)], capture_output=True, text=True)  # fmt: skip
    assert installed.returncode == 0, installed.stderr
    work = tmp_path / "work"
    work.mkdir()
    env = {"HDSUMO_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": "", "OMP_NUM_THREADS": "1"}
    where = subprocess.run([python, "-c", "import hdsumo.protocols as p, hdsumo.cli as c; "
                            "print(p.__file__); print(c.__file__)"],
                           capture_output=True, text=True, cwd=work, env=os.environ | env)  # fmt: skip
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(site)) for line in where.stdout.split()), where.stdout
    done = _hdsumo("experiment", "demo", "--quick", cwd=work, python=python, **env)
    assert done.returncode == 0, done.stderr
    assert (work / "results" / "demo-quick" / "report" / "report.md").is_file()

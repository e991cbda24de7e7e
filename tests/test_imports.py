"""The import graph: every module imports alone, low layers stay light, and no two modules import each other.

Two views: importing a module alone in a fresh interpreter (what it costs and pulls in when loaded), and its
source's imports, the ones inside functions too (an import deferred into a function still ties the two
modules together, and hides a cycle from the first view). Imports under ``if TYPE_CHECKING:`` are left out.
"""

from __future__ import annotations

import ast
import importlib
import json
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"hdsumo": "hdsumo", "hdsumo.agents": "agents", "hdsumo.converters": "converters"}


def _modules() -> dict[str, Path]:
    """Every module of the three packages and their subpackages, by dotted name."""
    found = {}
    for package, folder in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            dotted = ".".join((package, *parts))
            found[dotted.removesuffix(".__init__")] = path
    return found


MODULES = _modules()

# module -> what loading it must never pull in
CONVERTERS = tuple(
    f"hdsumo.converters.{m}" for m in ("highd", "highd_format", "highd_checks", "network", "scenario")
)
LIGHT = {
    "hdsumo.env.control": ("torch", "libsumo", "pandas", "hdsumo.env.envs"),
    "hdsumo.env.config": ("torch", "libsumo", "pandas", "hdsumo.env.envs", "hdsumo.env.core"),
    "hdsumo.env": ("libsumo", "hdsumo.env.envs"),  # the package alone: its environments load when named
    "hdsumo.datatypes.geometry": ("torch", "libsumo"),
    "hdsumo.env.observation": ("torch", "libsumo"),
    **dict.fromkeys(CONVERTERS, ("torch", "hdsumo.data", "hdsumo.env", "hdsumo.eval")),
    "hdsumo.agents": ("torch",),  # the package alone: its drivers load on demand
    "hdsumo.agents.registry": ("torch", "hdsumo.agents.common"),
    **dict.fromkeys(
        ("hdsumo.agents.common", "hdsumo.agents.nets"),
        (
            "stable_baselines3",
            "libsumo",
            "hdsumo.env.envs",
            "hdsumo.data.dataset",
            *(f"hdsumo.agents.{m}" for m in ("bc", "mdn", "gan", "gail", "air_gail", "constant", "train")),
        ),
    ),
    "hdsumo.data.dataset": ("torch", "libsumo", "hdsumo.env.envs", "hdsumo.eval.evaluate"),
}

# module -> modules it must not import, even inside a function (the layers under it)
BELOW = dict.fromkeys(
    CONVERTERS, ("hdsumo.data.synth", "hdsumo.data.builtin", "hdsumo.env.envs", "hdsumo.eval.evaluate")
)


def _imports(path: Path, name: str) -> set[str]:
    """The modules of :data:`MODULES` that ``path``'s source imports anywhere but under TYPE_CHECKING."""
    tree = ast.parse(path.read_text())
    skipped = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    deps: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            deps |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:  # hdsumo imports absolutely
            deps |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    # "import hdsumo" (its version, its env registration) is every module's root, not an edge of the graph
    return {d for d in deps if d in MODULES and d not in (name, "hdsumo")}


@cache
def _graph() -> dict[str, frozenset[str]]:
    return {name: frozenset(_imports(path, name)) for name, path in MODULES.items()}


def _reach(start: str) -> set[str]:
    """Every module ``start`` imports, directly or through others."""
    seen: set[str] = set()
    todo = list(_graph()[start])
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(_graph()[m])
    return seen


@cache
def _loaded_alone() -> dict[str, tuple[int, str, frozenset[str]]]:
    """Per module: exit status, stderr and ``sys.modules`` after importing it alone in a fresh interpreter."""
    probe = (
        "import importlib, json, sys; importlib.import_module(sys.argv[1]); print(json.dumps([*sys.modules]))"
    )

    def load(name: str) -> tuple[int, str, frozenset[str]]:
        run = subprocess.run([sys.executable, "-c", probe, name], capture_output=True, text=True, cwd=ROOT)
        loaded = frozenset(json.loads(run.stdout)) if run.returncode == 0 else frozenset()
        return run.returncode, run.stderr, loaded

    with ThreadPoolExecutor(4) as pool:
        return dict(zip(MODULES, pool.map(load, MODULES), strict=True))


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_imports_alone(name: str) -> None:
    status, stderr, _ = _loaded_alone()[name]
    assert status == 0, stderr


@pytest.mark.parametrize("name", sorted(LIGHT))
def test_low_layers_stay_light(name: str) -> None:
    status, stderr, loaded = _loaded_alone()[name]
    assert status == 0, stderr
    heavy = {h for h in LIGHT[name] if h in loaded or any(m.startswith(h + ".") for m in loaded)}
    assert not heavy, f"importing {name} loads {sorted(heavy)}"


@pytest.mark.parametrize("name", sorted(BELOW))
def test_converters_do_not_reach_up(name: str) -> None:
    above = _reach(name) & set(BELOW[name])
    assert not above, f"{name} imports {sorted(above)}, directly or through others"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_is_on_no_import_cycle(name: str) -> None:
    cycle = sorted(m for m in _reach(name) if name in _reach(m))
    assert not cycle, f"{name} imports, directly or through others, modules that import it: {cycle}"


# The layers, lowest first: a module may import its own folder and the folders before it, never one after
# (hdsumo.cli and hdsumo.__main__ stand above them all). Each folder's __init__ says so in "May import:".
LAYERS = (
    "hdsumo.common",
    "hdsumo.datatypes",
    "hdsumo.sim",
    "hdsumo.converters",
    "hdsumo.env",
    "hdsumo.data",
    "hdsumo.agents",
    "hdsumo.eval",
    "hdsumo.study",
)


def _layer(module: str) -> int:
    return next(
        (i for i, lay in enumerate(LAYERS) if module == lay or module.startswith(lay + ".")), len(LAYERS)
    )


def test_every_module_lives_in_a_layer() -> None:
    outside = sorted(m for m in MODULES if _layer(m) == len(LAYERS))
    assert outside == ["hdsumo", "hdsumo.__main__", "hdsumo.cli"]


@pytest.mark.parametrize("name", sorted(MODULES))
def test_module_imports_only_its_layer_and_those_below(name: str) -> None:
    above = sorted(d for d in _graph()[name] if _layer(d) > _layer(name))
    assert not above, (
        f"{name} ({LAYERS[_layer(name)] if _layer(name) < len(LAYERS) else 'top'}) imports {above}"
    )


@pytest.mark.parametrize("layer", LAYERS)
def test_each_layer_says_what_it_may_import(layer: str) -> None:
    doc = ast.get_docstring(ast.parse(MODULES[layer].read_text())) or ""
    assert "May import:" in doc, f"{layer}'s docstring does not say what it may import"
    said = set(re.findall(r":mod:`(hdsumo\.\w+)`", doc.split("May import:")[1].split("\n\n")[0]))
    assert said == set(LAYERS[: LAYERS.index(layer)]), f"{layer}'s docstring names {sorted(said)}"


# A deprecated alias resolved only when its old name is used, removed in 0.4: 0.2's
# hdsumo.agents.constant.save_reference, which moved up to the evaluation it needs.
UPWARD_ALIASES = {("hdsumo.agents.constant", "hdsumo.eval.evaluate")}


def test_deprecation_shims_point_down_the_layers() -> None:
    from hdsumo.common.deprecation import SHIMS

    for name in MODULES:
        importlib.import_module(name)  # each shim registers its table when its module is loaded
    assert len(SHIMS) >= 10, sorted(SHIMS)
    upward = sorted(
        (module, home)
        for module, homes in SHIMS.items()
        for home in set(homes.values())
        if _layer(home) > _layer(module) and (module, home) not in UPWARD_ALIASES
    )
    assert not upward, f"deprecated names forwarded up the layers: {upward}"


def test_the_layer_rule_would_catch_an_import_upwards(tmp_path: Path) -> None:
    up = tmp_path / "up.py"
    up.write_text("def f():\n    from hdsumo.study.report import write_report\n")
    assert _layer("hdsumo.study.report") > _layer("hdsumo.sim.replay")
    assert "hdsumo.study.report" in _imports(up, "hdsumo.sim.replay")


def test_the_graph_sees_imports_inside_functions() -> None:
    assert "hdsumo.data.dataset" in _graph()["hdsumo.agents.train"]  # module level
    assert "hdsumo.datatypes.scenario" in _graph()["hdsumo.agents.train"]  # inside env_config_for
    assert "hdsumo.data.dataset" not in _graph()["hdsumo.agents.common"]  # under TYPE_CHECKING only

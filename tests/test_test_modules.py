"""The test suite's own layout: test modules share helpers through ``conftest.py`` (fixtures, the registered
test policies) and ``helpers.py`` (plain functions and tables), never by importing one another, so that each
runs, and fails, on its own; and they reach hdsumo through public names, never its private ones."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
TEST_MODULES = frozenset(p.stem for p in TESTS.glob("test_*.py"))


def imported_test_modules(source: str) -> set[str]:
    """The test modules ``source`` imports, anywhere (inside functions too), by name or as ``tests.*``."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level:  # from . import test_x
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            stem = parts[1] if parts[0] == "tests" and len(parts) > 1 else parts[0]
            if stem in TEST_MODULES or (parts[0] == "tests" and stem.startswith("test_")):
                found.add(stem)
    return found


@pytest.mark.parametrize("module", sorted(TEST_MODULES))
def test_no_test_module_imports_another(module: str) -> None:
    assert not imported_test_modules((TESTS / f"{module}.py").read_text()), module


@pytest.mark.parametrize("helper", ["conftest.py", "helpers.py"])
def test_the_shared_helpers_import_no_test_module(helper: str) -> None:
    assert not imported_test_modules((TESTS / helper).read_text()), helper


def test_the_scan_would_catch_an_import_of_a_test_module() -> None:
    for source in (
        "from test_highd import BAD_CELLS\n",
        "import test_agents\n",
        "def f():\n    from tests.test_experiment import x\n",
        "from tests import test_replay\n",
        "from . import test_collision\n",
    ):
        assert imported_test_modules(source), source
    assert not imported_test_modules(
        "from helpers import BAD_CELLS\nfrom conftest import EGOS\nimport hdsumo\n"
    )


def private_names_imported(source: str) -> set[str]:
    """The private names (``_x``) of hdsumo that ``source`` imports: tests use public seams instead."""
    return {
        f"{node.module}.{a.name}"
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "hdsumo"
        for a in node.names
        if a.name.startswith("_") and not a.name.startswith("__")
    }


@pytest.mark.parametrize("module", sorted(TEST_MODULES | {"conftest", "helpers"}))
def test_no_test_imports_a_private_name_of_hdsumo(module: str) -> None:
    assert not private_names_imported((TESTS / f"{module}.py").read_text()), module


def test_the_scan_would_catch_a_private_import() -> None:
    found = private_names_imported("from hdsumo.data.backends import _next\n")
    assert found == {"hdsumo.data.backends._next"}
    assert not private_names_imported("from hdsumo import __version__\nfrom hdsumo.env import HighDEnv\n")

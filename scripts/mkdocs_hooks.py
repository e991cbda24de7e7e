"""MkDocs hook: the API reference reads hdsumo's sources as one package tree.

``hdsumo.agents`` and ``hdsumo.converters`` live in ``agents/`` and ``converters/`` (pyproject's
package-dir). griffe, which reads sources without importing them, looks for them inside ``hdsumo/``; this
hook links the three folders into ``build/docs-src/hdsumo/`` at startup, before mkdocstrings sets up its
search paths (it keeps only those that exist).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "build" / "docs-src" / "hdsumo"  # mkdocs.yml's mkdocstrings paths
SUBPACKAGES = ("agents", "converters")


def on_startup(command: str, dirty: bool, **_: Any) -> None:
    shutil.rmtree(TREE.parent, ignore_errors=True)  # links of a previous build, maybe to files since gone
    TREE.mkdir(parents=True)
    for entry in (ROOT / "hdsumo").iterdir():
        if entry.name != "__pycache__":
            (TREE / entry.name).symlink_to(entry)
    for name in SUBPACKAGES:
        (TREE / name).symlink_to(ROOT / name, target_is_directory=True)

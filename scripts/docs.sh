#!/usr/bin/env bash
# Build the documentation site into site/ (guides, docs/*.md and the API reference from the docstrings),
# strictly: a broken link or reference fails. Installs hdsumo's `docs` extra into .venv first.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || bash scripts/setup.sh
.venv/bin/python -m pip install -q -e '.[docs]' 2>&1 | grep -v '^WARNING: Location' || true
exec .venv/bin/python -m mkdocs build --strict --clean "$@"

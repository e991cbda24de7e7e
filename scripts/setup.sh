#!/usr/bin/env bash
# Create .venv and install hdsumo with its test tools. torch is pinned to the CPU build this machine
# carries (any other request pulls multi-GB CUDA wheels).
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v '^WARNING: Location' || true
.venv/bin/python -m pip install -q 'torch==2.13.0' 2>&1 | grep -v '^WARNING: Location' || true
.venv/bin/python -m pip install -q -e '.[dev]' 2>&1 | grep -v '^WARNING: Location' || true
.venv/bin/python -c "import hdsumo, libsumo, torch; print('hdsumo', hdsumo.__version__, '| torch', torch.__version__)"

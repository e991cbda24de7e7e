#!/usr/bin/env bash
# Set up .venv and run the default test suite (slow tests excluded; pass `-m slow` to run those).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m pytest "$@"

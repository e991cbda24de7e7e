#!/usr/bin/env bash
# The main job on the built-in data: set up, generate recording 07 (built-in synthetic highD), convert it to
# a SUMO scenario under sumo_nets/track_07/, and run that scenario headless in SUMO.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/hdsumo convert track_07 --force
.venv/bin/python - <<'PY'
from hdsumo.simulation import run_sumo_tool
proc = run_sumo_tool("sumo", ["-c", "sumo_nets/track_07/track_07.sumocfg", "--duration-log.statistics", "true"])
print("\n".join(line for line in proc.stdout.splitlines() if line.strip().startswith(("Inserted", "Running", "Waiting", "Collisions", "Teleports"))))
PY
echo "scenario: sumo_nets/track_07 (open it with: .venv/bin/sumo-gui -c sumo_nets/track_07/track_07.sumocfg)"

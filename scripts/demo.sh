#!/usr/bin/env bash
# The main job on the built-in data, small but real: set up; run the study experiments/demo.toml (convert
# built-in recordings 1-7 to SUMO scenarios, generated on first use; train mdn-bc and bc with two seeds
# each on 1-4; evaluate them and the Human baseline on held-out 5-6 in log-replayed and reactive traffic;
# write the report with the seed paper's Table 3 and confidence intervals); and run one scenario with
# `sumo -c` and replay it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
hd=.venv/bin/hdsumo
rm -rf results/demo
$hd experiment experiments/demo.toml --out results/demo
# a headless SUMO run of one scenario, as sumo -c would do it
.venv/bin/python - <<'PY'
from hdsumo.sim.simulation import run_sumo_tool
proc = run_sumo_tool("sumo", ["-c", "sumo_nets/track_05/track_05.sumocfg", "--duration-log.statistics", "true"])
keep = ("Inserted", "Running", "Waiting", "Collisions", "Teleports")
print("sumo -c track_05:", " | ".join(line.strip() for line in proc.stdout.splitlines() if line.strip().startswith(keep)))
PY
$hd replay track_05
echo
cat results/demo/report/report.md
echo "figures: results/demo/report/*.png"

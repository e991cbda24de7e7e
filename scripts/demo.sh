#!/usr/bin/env bash
# The main job on the built-in data, small but real: set up; convert built-in recordings 1-6 to SUMO
# scenarios (generated on first use); train mdn-bc and bc on 1-4; evaluate both and the Human baseline on
# held-out 5-6, in log-replayed and in reactive traffic; write the comparison report.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
hd=.venv/bin/hdsumo
$hd convert 1-6
# a headless SUMO run of one scenario, as sumo -c would do it
.venv/bin/python - <<'PY'
from hdsumo.simulation import run_sumo_tool
proc = run_sumo_tool("sumo", ["-c", "sumo_nets/track_05/track_05.sumocfg", "--duration-log.statistics", "true"])
keep = ("Inserted", "Running", "Waiting", "Collisions", "Teleports")
print("sumo -c track_05:", " | ".join(line.strip() for line in proc.stdout.splitlines() if line.strip().startswith(keep)))
PY
$hd replay track_05
for algo in mdn-bc bc; do
  rm -rf "runs/demo-$algo"
  $hd train --algo "$algo" --train-recordings 1-4 --val-recordings 5 --epochs 8 --val-episodes 4 --out "runs/demo-$algo"
done
for traffic in replay reactive; do
  rm -rf "results/demo-$traffic"
  $hd evaluate -p runs/demo-mdn-bc -p runs/demo-bc -r 5-6 -n 20 -w 2 --traffic "$traffic" --out "results/demo-$traffic"
done
$hd report results/demo-replay --out results/demo-replay/report
$hd report results/demo-reactive --out results/demo-reactive/report
echo
cat results/demo-replay/report/report.md
echo "figures: results/demo-replay/report/*.png; reactive traffic: results/demo-reactive/report/report.md"

#!/bin/bash
# Issue 4's benchmark, side by side in rounds (BENCHMARKS.md, "Simulation"):
# ours with Radau (the default) and Dormand-Prince, then scipy's solve_ivp
# Radau on the same settings file. Needs a release build
# (cargo build --release -p jumper) and bench/python/requirements.txt.
#   bash bench/simulate_rounds.sh [ROUNDS] [SETTINGS]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-6}
settings=${2:-jumper/examples/settings/task7-ground-ligament.toml}
python=${PYTHON:-python3}
jumper=target/release/jumper
ours() {
    "$jumper" simulate -s "$settings" --repeat 2000 --json "$@" | "$python" -c '
import json, sys
d = json.load(sys.stdin); t = d["timing"]; i = d["integrator"]
print("%.1f us (min %.1f), %d steps, %d f" % (t["median_seconds"] * 1e6, t["min_seconds"] * 1e6, i["accepted_steps"], i["rhs_evals"]))'
}
for r in $(seq "$rounds"); do
    radau=$(ours)
    dopri=$(ours --integrator dopri)
    scipy=$("$python" bench/python/scipy_jumper_sim.py --settings "$settings" --rtol 1e-8 --atol 1e-9 --runs 3 \
        | grep "wall time per simulation" | sed 's/.*median \([0-9.]*\) ms.*/\1 ms/')
    echo "round $r | radau $radau | dopri $dopri | scipy $scipy | load $(cut -d' ' -f1 /proc/loadavg)"
done

#!/usr/bin/env bash
# Benchmark of issue 6: the default problem (default pose, static torques as
# the input, all curves free) for each passive combination, and the task-9
# variant (knee and hip free), 30 s each, release build
# (`cargo build --release -p jumper` first; run from the workspace root).
# Each best file is re-simulated (`jumper simulate --out`) for the
# human-likeness numbers: peak F_N in body weights, push-off duration (from
# the first sample where the mass centre moves up faster than 0.05 m/s to
# tf) and the mass-centre rise above standing at the apex (= H_max).
# SEEDS="1 2" repeats each problem with other seeds (for `method = "cmaes"`;
# the SQP method is deterministic under an evaluation budget; with a time
# budget the number of iterations depends on the machine's load).
# FD_STEPS="0.9e-6 1e-6 1.1e-6" repeats each problem with other
# finite-difference steps (`[optimize] fd_step`): a change that only moves
# the rounding sends the SQP's first start to another local optimum and a
# 30 s result by up to 1.3 % (NOTES.md, session 7), so one run is one draw;
# with more than one step a second table gives each problem's median and
# range.
set -u
J=${JUMPER:-target/release/jumper}
OUT=${OUT:-/tmp/jumper-optimize-bench}
BUDGET=${BUDGET:-30}
SEEDS=${SEEDS:-1}
FD_STEPS=${FD_STEPS:-1e-6}
mkdir -p "$OUT"
for combo in "none:" "ground:--ground" "ligament:--ligament" "both:--ground --ligament"; do
  name=${combo%%:*}; flags=${combo#*:}
  # shellcheck disable=SC2086
  $J init $flags -o "$OUT/$name.toml" >/dev/null 2>&1
  for fd in $FD_STEPS; do
    settings="$OUT/$name.toml"
    # The default step (1e-6, however it is written) uses the plain file.
    default_step=$(awk -v s="$fd" 'BEGIN { print (s + 0 == 1e-6) ? 1 : 0 }')
    if [ "$default_step" = 0 ]; then
      settings="$OUT/$name.fd$fd.toml"
      printf '\n[optimize]\nfd_step = %s\n' "$fd" | cat "$OUT/$name.toml" - > "$settings"
    fi
    for seed in $SEEDS; do
      for variant in all task9; do
        extra=""; [ "$variant" = task9 ] && extra="--knee-hip-only"
        tag="$name.$variant.s$seed"
        [ "$default_step" = 0 ] && tag="$tag.fd$fd"
        # shellcheck disable=SC2086
        $J optimize -s "$settings" -o "$OUT/$tag.best.toml" --budget "$BUDGET" --seed "$seed" $extra --json > "$OUT/$tag.json" 2>/dev/null
        $J simulate -s "$OUT/$tag.best.toml" --out "$OUT/$tag.out" >/dev/null 2>&1
      done
    done
  done
done
python3 - "$OUT" <<'PY'
import csv, json, sys, glob, os
out = sys.argv[1]
print("| run | H_max (m) | feasible | envelope (N m) | pull (N) | friction (N) | F_N(tf) (N) | F_T(tf) (N) | joint (deg) | peak F_N (BW) | push-off (s) | evaluations | s | stop | phases (stop: best feasible H) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    d = json.load(open(f))
    v = d["violations"]
    tag = os.path.basename(f)[:-5]
    rows = list(csv.DictReader(open(os.path.join(out, tag + ".out", "timeseries.csv"))))
    start = next((float(r["t"]) for r in rows if float(r["Hdot"]) > 0.05), float("nan"))
    tf = float(rows[-1]["t"])
    bw = d["summary"]["body_weight"] if d.get("summary") else float("nan")
    peak = max(float(r["F_N"]) for r in rows) / bw
    phases = "; ".join(f"{p['stop']}: {p['best_feasible_height'] if p['best_feasible_height'] is not None else '-'}" for p in d["phases"])
    def fmt(x):
        return "-" if x is None else f"{x:.3g}"
    print(f"| {tag} | {d['max_jump_height']:.4f} | {'yes' if d['feasible'] else 'no'} | {v['envelope']:.2f} | {v['normal_force']:.2f} | {v['friction']:.2f} | {v['final_normal_force']:.2f} | {v['final_tangential_force']:.2f} | {v['joint_range']:.3f} | {peak:.2f} | {tf - start:.3f} | {d['evaluations']} | {d['seconds']:.1f} | {d['stop_reason']} | {phases} |")
PY
python3 - "$OUT" <<'PY'
# Each problem's median and range over its runs (seeds and fd steps).
import json, sys, glob, os, statistics
out = sys.argv[1]
runs = {}
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    tag = os.path.basename(f)[:-5]
    problem = ".".join(tag.split(".")[:2])
    d = json.load(open(f))
    runs.setdefault(problem, []).append(d)
if any(len(v) > 1 for v in runs.values()):
    print()
    print("| problem | runs | feasible | median H_max (m) | min | max |")
    print("|---|---|---|---|---|---|")
    for problem, ds in runs.items():
        hs = [d["max_jump_height"] for d in ds if d["feasible"]]
        cells = [f"{statistics.median(hs):.4f}", f"{min(hs):.4f}", f"{max(hs):.4f}"] if hs else ["-", "-", "-"]
        print(f"| {problem} | {len(ds)} | {len(hs)} | " + " | ".join(cells) + " |")
PY

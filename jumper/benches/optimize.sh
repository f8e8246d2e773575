#!/usr/bin/env bash
# Benchmark of issue 6: the default problem (default pose, static torques as
# the initial guess, all curves free) for each passive combination, and the
# task-9 variant (knee and hip free), 30 s each, release build.
set -u
J=${JUMPER:-target/release/jumper}
OUT=${OUT:-/tmp/jumper-optimize-bench}
mkdir -p "$OUT"
for combo in "none:" "ground:--ground" "ligament:--ligament" "both:--ground --ligament"; do
  name=${combo%%:*}; flags=${combo#*:}
  $J init $flags -o "$OUT/$name.toml" 2>/dev/null
  $J optimize -s "$OUT/$name.toml" -o "$OUT/$name.best.toml" --budget 30 --json > "$OUT/$name.json" 2>/dev/null
  $J optimize -s "$OUT/$name.toml" -o "$OUT/$name.task9.best.toml" --budget 30 --knee-hip-only --json > "$OUT/$name.task9.json" 2>/dev/null
done
for f in "$OUT"/*.json; do
  python3 -c "import json,sys; d=json.load(open('$f')); v=d['violations']; print(f\"{'$f'.split('/')[-1]:<22} H {d['max_jump_height']:8.4f} m feasible {d['feasible']!s:5} violation {d['violation']:9.3f} envelope {v['envelope']:7.1f} pull {v['normal_force']:7.1f} friction {v['friction']:7.1f} FN(tf) {v['final_normal_force']:7.1f} FT(tf) {v['final_tangential_force']:7.1f} joint {v['joint_range']:6.2f} evals {d['evaluations']} {d['seconds']:.1f} s stop {d['stop_reason']}\")"
done

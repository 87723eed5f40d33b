#!/usr/bin/env bash
# CLAP on scenario files it did not write: peer_scenario.py (an independent
# writer of the scenario format, Python standard library only, its own
# models of a walking humanoid, its IMU, its legs and a monocular camera with
# a real camera's errors) writes 60 s walks, `claploc localize --method clap`
# (default config) localizes them and `claploc eval` scores them from 20 s:
# no divergence, no velocity jump, position MAE at most 0.10 m and heading
# MAE at most 2 degrees on each.
#
#   tools/python/peer_check.sh [TARGET_DIR]     (default target/debug)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin_dir="$(cd "${1:-target/debug}" && pwd)"
claploc="$bin_dir/claploc"
[[ -x "$claploc" ]] || { echo "peer_check: $claploc missing (build the workspace first)" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
failed=0
for spec in "c 7" "x 10" "zigzag 9" "tour 8"; do
  set -- $spec
  walk="$1" seed="$2"
  scenario="$work/$walk.jsonl"
  python3 "$here/peer_scenario.py" --walk "$walk" --seed "$seed" --duration 60 \
    --camera-errors --odometry-errors --out "$scenario" 2>/dev/null
  "$claploc" localize --scenario "$scenario" --method clap --output "$work/$walk.csv" 2>"$work/$walk.log"
  "$claploc" eval --scenario "$scenario" --poses "$work/$walk.csv" --after 20 --json >"$work/$walk.json"
  if ! python3 - "$work/$walk.json" "$walk" "$seed" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
walk, seed = sys.argv[2], sys.argv[3]
line = "%s seed %s: %.3f m, %.2f deg, %.2f %% diverged, %d jumps" % (
    walk, seed, m["pos_mae_m"], m["heading_mae_deg"], m["divergence_pct"], m["jumps_both"])
ok = (m["divergence_pct"] == 0.0 and m["jumps_both"] == 0
      and m["pos_mae_m"] <= 0.10 and m["heading_mae_deg"] <= 2.0)
print(("ok   " if ok else "FAIL ") + line)
sys.exit(0 if ok else 1)
PY
  then
    failed=1
  fi
done
exit "$failed"

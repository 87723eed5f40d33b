#!/usr/bin/env bash
# CI checks with independent Python clients from PyPI:
#  1. frames published from Python with the iceoryx2 package come out of a
#     real claploc-intake;
#  2. a reset sent from Python moves a real claploc-fusion's pose;
#  3. traces (MCAP) read with the mcap package: one imported from a
#     simulated scenario (every message against its scenario record) and
#     one recorded from a live demo (every channel, each kind decoded);
#  0. (first) the ctypes mirror against the Rust layouts (`claploc layouts`,
#     check_layouts.py);
#  4. IMU and kinematics sent over UDP from Python (binary and JSON) come
#     out of a real claploc-intake on claploc/imu and claploc/kinematics,
#     and its health, read from Python, counts a bad one.
#  5. `claploc ros2` against the Cyclone DDS Python binding (cyclonedds):
#     the integration test tests/tests/ros2/ with this environment's
#     Python (poses, TF, /initialpose, relocalization, detections; IMU,
#     /tf and the support phase into a real claploc-inekf).
#  3c. the live demo's camera calibration (claploc/calibration) read with
#     read_calibration.py;
#  6. the live Foxglove view (`demo --view`) read with the websockets
#     package speaking foxglove.sdk.v1 (view_client.py), and the
#     integration test of `claploc view` with real services
#     (tests/tests/view.rs) run with that Python client.
#
#   tools/python/ci_check.sh [TARGET_DIR]     (default target/debug)
#
# Creates a virtual environment, installs requirements.txt (the exact
# iceoryx2 version the Rust side pins, mcap and websockets), starts claploc-intake under
# a unique prefix, starts read_landmarks.py on claploc/landmarks, publishes
# with publish_detections.py and fails unless the frames came out; then
# starts claploc-fusion under the same prefix and fails unless a reset sent
# with send_reset.py moves its pose; then runs read_trace.py on the two
# traces. Skips (exit 0, with a message) only when
# PyPI cannot be reached.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin_dir="$(cd "${1:-target/debug}" && pwd)"
intake="$bin_dir/claploc-intake"
claploc="$bin_dir/claploc"
for b in "$intake" "$claploc"; do
  [[ -x "$b" ]] || { echo "ci_check: $b missing (build the workspace first)" >&2; exit 1; }
done

work="$(mktemp -d)"
prefix="clpy$$_"
demo_prefix="clpydemo$$_"
intake_pid=""
reader_pid=""
demo_pid=""
fusion_pid=""
cleanup() {
  [[ -n "$reader_pid" ]] && kill "$reader_pid" 2>/dev/null || true
  for pid in "$fusion_pid" "$intake_pid" "$demo_pid"; do
    if [[ -n "$pid" ]]; then
      kill -TERM "$pid" 2>/dev/null || true
      wait "$pid" 2>/dev/null || true
    fi
  done
  # Every process of the prefix has exited: what iceoryx2 keeps after the
  # last node (its global management segment) goes, as the Rust side's
  # admin::teardown_prefix does for test prefixes.
  rm -f /dev/shm/"$prefix"* /dev/shm/"$demo_prefix"* 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

venv="${CLAPLOC_PY_VENV:-$work/venv}"
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import iceoryx2, mcap, cyclonedds, websockets' 2>/dev/null; then
  if ! "$venv/bin/pip" install --quiet --disable-pip-version-check \
      --timeout 20 -r "$here/requirements.txt" 2>"$work/pip.log"; then
    if grep -qiE "connection|network|resolve|timed out|unreachable|No matching distribution" "$work/pip.log" \
        && ! "$venv/bin/python" - <<'PY' 2>/dev/null
import urllib.request
urllib.request.urlopen("https://pypi.org/simple/iceoryx2/", timeout=10)
PY
    then
      echo "ci_check: SKIPPED: PyPI is unreachable, cannot install iceoryx2, mcap, cyclonedds and websockets (see below)"
      tail -3 "$work/pip.log"
      exit 0
    fi
    echo "ci_check: pip install failed:" >&2
    cat "$work/pip.log" >&2
    exit 1
  fi
fi
py="$venv/bin/python"

if ! "$claploc" layouts | PYTHONPATH="$here" "$py" "$here/check_layouts.py"; then
  echo "ci_check: FAILED: tools/python/claploc_messages.py does not match the Rust layouts" >&2
  exit 1
fi

"$intake" --prefix "$prefix" &
intake_pid=$!
# The reader subscribes first (history 0: only frames sent after it).
PYTHONPATH="$here" "$py" "$here/read_landmarks.py" --prefix "$prefix" \
  --expect 10 --timeout "${CLAPLOC_PY_TIMEOUT:-30}" --ready-file "$work/ready" &
reader_pid=$!
for _ in $(seq 300); do
  [[ -e "$work/ready" ]] && break
  kill -0 "$reader_pid" 2>/dev/null || break
  sleep 0.1
done
[[ -e "$work/ready" ]] || { echo "ci_check: the reader did not start" >&2; exit 1; }
kill -0 "$intake_pid" || { echo "ci_check: claploc-intake exited" >&2; exit 1; }
PYTHONPATH="$here" "$py" "$here/publish_detections.py" --prefix "$prefix" --frames 40 --rate 40
status=0
wait "$reader_pid" || status=$?
reader_pid=""
kill -TERM "$intake_pid"
intake_status=0
wait "$intake_pid" || intake_status=$?
intake_pid=""
if [[ $status -ne 0 ]]; then
  echo "ci_check: FAILED: frames published from Python did not come out of claploc-intake" >&2
  exit 1
fi
if [[ $intake_status -ne 0 ]]; then
  echo "ci_check: FAILED: claploc-intake exited with $intake_status" >&2
  exit 1
fi
echo "ci_check: ok: Python frames came out of claploc-intake (prefix $prefix)"

fusion="$bin_dir/claploc-fusion"
[[ -x "$fusion" ]] || { echo "ci_check: $fusion missing (build the workspace first)" >&2; exit 1; }
"$fusion" --prefix "$prefix" &
fusion_pid=$!
if ! PYTHONPATH="$here" "$py" "$here/send_reset.py" --prefix "$prefix" \
    --pose=-3,-2,1.5 --spread 0.01,0.01,0.01 --timeout "${CLAPLOC_PY_TIMEOUT:-30}" >"$work/reset.out"; then
  echo "ci_check: FAILED: no answer from claploc-fusion to a reset sent from Python" >&2
  exit 1
fi
cat "$work/reset.out"
# the answer: at the pose sent, flagged RESET
if ! "$py" - "$work/reset.out" <<'PY'
import re, sys
t = open(sys.argv[1]).read()
x, y, th = map(float, re.search(r"\(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\)", t).groups())
sys.exit(0 if "RESET" in t and abs(x + 3) < 0.1 and abs(y + 2) < 0.1 and abs(th - 1.5) < 0.1 else 1)
PY
then
  echo "ci_check: FAILED: the fused pose does not show the reset sent from Python" >&2
  exit 1
fi
kill -TERM "$fusion_pid"
fusion_status=0
wait "$fusion_pid" || fusion_status=$?
fusion_pid=""
if [[ $fusion_status -ne 0 ]]; then
  echo "ci_check: FAILED: claploc-fusion exited with $fusion_status" >&2
  exit 1
fi
echo "ci_check: ok: a reset sent from Python moved claploc-fusion's pose (prefix $prefix)"

# 4. IMU and kinematics over UDP into a real intake, read back from shared memory.
port="$("$py" -c 'import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
printf '[intake]\nudp_bind = "127.0.0.1:%s"\nudp_allow = ["127.0.0.1/32"]\n' "$port" >"$work/udp.toml"
"$intake" --prefix "$prefix" --config "$work/udp.toml" &
intake_pid=$!
sleep 1
kill -0 "$intake_pid" || { echo "ci_check: claploc-intake (UDP) exited" >&2; exit 1; }
for form in "" "--json"; do
  start=$([[ -z "$form" ]] && echo 1.0 || echo 10.0)
  if ! PYTHONPATH="$here" "$py" "$here/send_imu_udp.py" --to "127.0.0.1:$port" --prefix "$prefix" \
      --samples 250 --start "$start" --check $form --timeout "${CLAPLOC_PY_TIMEOUT:-30}"; then
    echo "ci_check: FAILED: IMU and kinematics sent over UDP from Python ($form) did not come out of claploc-intake" >&2
    exit 1
  fi
done
# a sample with a NaN gyro: counted under non_finite (intake reason 1)
"$py" - "$port" <<'PY'
import socket, struct, sys
b = struct.pack("<4sB3xd3d3d", b"CLPI", 1, 20.0, float("nan"), 0, 0, 0, 0, 9.81)
socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b, ("127.0.0.1", int(sys.argv[1])))
PY
if ! PYTHONPATH="$here" "$py" "$here/read_health.py" --prefix "$prefix" --expect intake --rejected 1=1 \
    --seconds "${CLAPLOC_PY_TIMEOUT:-30}" >"$work/health.out"; then
  cat "$work/health.out"
  echo "ci_check: FAILED: the intake's health, read from Python, does not count the bad UDP sample" >&2
  exit 1
fi
tail -1 "$work/health.out"
kill -TERM "$intake_pid"
intake_status=0
wait "$intake_pid" || intake_status=$?
intake_pid=""
[[ $intake_status -eq 0 ]] || { echo "ci_check: FAILED: claploc-intake exited with $intake_status" >&2; exit 1; }
echo "ci_check: ok: IMU and kinematics sent over UDP from Python came out of claploc-intake; its health read from Python"

# 3a. An imported trace: every message against its scenario record.
"$claploc" sim --output "$work/s.jsonl" --duration 10 --field kid-size --seed 3 >/dev/null
"$claploc" trace import --scenario "$work/s.jsonl" --output "$work/s.mcap"
if ! "$py" "$here/read_trace.py" "$work/s.mcap" --scenario "$work/s.jsonl" \
    --expect claploc/imu,claploc/kinematics,claploc/detections,claploc/odometry,claploc/truth,/foxglove/field,/foxglove/truth; then
  echo "ci_check: FAILED: the mcap package does not read the imported trace as its scenario" >&2
  exit 1
fi

# 3b. A trace recorded from a live demo: every channel, one of each kind
# decoded. The demo runs its live view too (step 6).
view_port="$("$py" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$claploc" demo --prefix "$demo_prefix" --duration 40 --output "$work/demo.svg" \
  --view-address "127.0.0.1:$view_port" >"$work/demo.log" 2>&1 &
demo_pid=$!
for _ in $(seq 600); do
  grep -q "attach the bundled tools" "$work/demo.log" && break
  kill -0 "$demo_pid" 2>/dev/null || break
  sleep 0.1
done
grep -q "attach the bundled tools" "$work/demo.log" \
  || { echo "ci_check: the demo did not start:" >&2; cat "$work/demo.log" >&2; exit 1; }
"$claploc" trace record --prefix "$demo_prefix" --output "$work/r.mcap" --duration 5
if ! "$py" "$here/read_trace.py" "$work/r.mcap" --recorded \
    --expect claploc/imu,claploc/kinematics,claploc/detections,claploc/landmarks,claploc/odometry,claploc/local-estimate,claploc/global-estimate,claploc/pose,claploc/particles,claploc/health,claploc/truth,/foxglove/field,/foxglove/pose,/foxglove/truth,/foxglove/pose_uncertainty,/foxglove/pose_status,/foxglove/detections,/foxglove/local_estimate,/foxglove/local_support,/foxglove/global_estimate,/foxglove/global_support,/foxglove/particles,/foxglove/health/fusion; then
  echo "ci_check: FAILED: the mcap package does not read the recorded trace" >&2
  exit 1
fi
echo "ci_check: ok: the mcap package reads the imported and the recorded trace"

# 3c. The demo's camera calibration, about 1 Hz from clap-local.
if ! PYTHONPATH="$here" "$py" "$here/read_calibration.py" --prefix "$demo_prefix" --expect 2 \
    --seconds "${CLAPLOC_PY_TIMEOUT:-30}" >"$work/calibration.out"; then
  cat "$work/calibration.out"
  echo "ci_check: FAILED: the demo's calibration reports, read from Python" >&2
  exit 1
fi
tail -1 "$work/calibration.out"
echo "ci_check: ok: the demo's calibration read from Python"

# 6a. The demo's live view, with the websockets package: every advertised
# channel sends a message (the demo feeds them all), the fused pose and the
# point clouds decode.
if ! "$py" "$here/view_client.py" --url "ws://127.0.0.1:$view_port" --timeout 20 --all \
    --expect /foxglove/field,/foxglove/pose,/foxglove/truth,/foxglove/pose_uncertainty,/foxglove/pose_status,/foxglove/detections,/foxglove/hypotheses,/foxglove/local_estimate,/foxglove/local_support,/foxglove/global_estimate,/foxglove/global_support,/foxglove/particles,/foxglove/calibration,/foxglove/health/intake,/foxglove/health/inekf,/foxglove/health/clap-local,/foxglove/health/global-verifier,/foxglove/health/fusion,/foxglove/health/view,/foxglove/view; then
  echo "ci_check: FAILED: the websockets client does not read the demo's live view" >&2
  cat "$work/demo.log" >&2
  exit 1
fi
kill -TERM "$demo_pid"
wait "$demo_pid" || true
demo_pid=""
echo "ci_check: ok: the websockets package reads the demo's live view"

# 6b. `claploc view` with real services (tests/tests/view.rs), its Python
# client required: built already by the workspace's tests (`--workspace`,
# not `-p`: one package alone unifies other features and rebuilds the lot).
if ! (cd "$here/../.." && CLAPLOC_PY="$py" CLAPLOC_PY_REQUIRED=1 \
    cargo test -q --workspace --test integration view:: >"$work/view-test.log" 2>&1); then
  echo "ci_check: FAILED: the view integration test with the Python client" >&2
  cat "$work/view-test.log" >&2
  exit 1
fi
echo "ci_check: ok: claploc view with real services, read by the Python websockets client"

# 5. The ROS 2 bridge against an independent DDS: Cyclone DDS from PyPI.
if ! CLAPLOC_ROS2_PYTHON="$py" CLAPLOC_ROS2_REQUIRED=1 \
    cargo test -q --workspace --test integration ros2:: -- --nocapture; then
  echo "ci_check: FAILED: claploc ros2 against the Cyclone DDS client" >&2
  exit 1
fi
echo "ci_check: ok: a Cyclone DDS client received claploc's pose and TF and reset and fed the stack (detections, IMU, feet from TF) through claploc ros2"

#!/usr/bin/env python3
"""Reads the camera's online calibration (claploc/calibration, about 1 Hz
from claploc-clap-local) under a prefix and prints one line per report:
the applied range scale, bearing offset, latency and ground-projection
tilt with their standard
deviations, the running estimate, the frames used and the status.

    python3 read_calibration.py --prefix claploc_ --seconds 5
    python3 read_calibration.py --prefix claploc_ --expect 2

Exits 0 once `--expect` reports came (each with finite values and a
range scale within 0.5 to 1.5; `enabled` in the status only when
`[calibration] enabled = true`, the default), 1 when the time is up
first or a report is not.
"""

import argparse
import math
import sys
import time

import claploc_messages as m

STATUS = [
    (m.CALIBRATION_ENABLED, "enabled"),
    (m.CALIBRATION_FROZEN, "frozen"),
    (m.CALIBRATION_SCALE_LEARNED, "scale"),
    (m.CALIBRATION_BEARING_LEARNED, "bearing"),
    (m.CALIBRATION_LATENCY_LEARNED, "latency"),
    (m.CALIBRATION_TILT_LEARNED, "tilt"),
]


def describe(c) -> str:
    status = ",".join(n for bit, n in STATUS if c.status & bit) or "-"
    a, s, e = c.applied, c.applied_std, c.estimate
    return (
        f"stamp {c.header.stamp_ns / 1e9:.3f} s: applied scale {a[0]:.4f} +- {s[0]:.4f}, "
        f"bearing {math.degrees(a[1]):.3f} +- {math.degrees(s[1]):.3f} deg, "
        f"latency {a[2] * 1e3:.1f} +- {s[2] * 1e3:.1f} ms, tilt {a[3]:.3f} +- {s[3]:.3f} /m; "
        f"estimate {e[0]:.4f}, {math.degrees(e[1]):.3f} deg, {e[2] * 1e3:.1f} ms, "
        f"{e[3]:.3f} /m; frames {c.frames_used}, "
        f"batches {list(c.batches)}, status {status}"
    )


def plausible(c) -> bool:
    values = list(c.applied) + list(c.applied_std) + list(c.estimate) + list(c.estimate_std)
    return (
        all(math.isfinite(v) for v in values)
        and 0.5 <= c.applied[0] <= 1.5
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="claploc_")
    ap.add_argument("--seconds", type=float, default=10.0, help="read this long at most")
    ap.add_argument("--expect", type=int, default=0, help="stop after this many reports (0: read until --seconds)")
    args = ap.parse_args()
    iox = m._iox()
    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    node = m.node(args.prefix, "python-calibration")
    service = m.calibration_service(node)
    sub = service.subscriber_builder().create()
    got = 0
    bad = 0
    deadline = time.monotonic() + args.seconds
    try:
        while time.monotonic() < deadline and (args.expect == 0 or got < args.expect):
            sample = sub.receive()
            if sample is None:
                time.sleep(0.01)
                continue
            c = sample.payload().contents
            print(describe(c))
            got += 1
            if not plausible(c):
                bad += 1
            sample.delete()
    finally:
        sub.delete()
        del service
        del node
    if bad:
        print(f"{bad} of {got} calibration reports are not plausible", file=sys.stderr)
        return 1
    if got < args.expect:
        print(f"{got} of {args.expect} calibration reports under {args.prefix!r} in time", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

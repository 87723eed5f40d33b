#!/usr/bin/env python3
"""Reads validated frames from "claploc/landmarks" (what the intake
publishes) and exits 0 once `--expect` frames with detections arrived, 1 if
they did not within `--timeout` seconds.

    python3 read_landmarks.py --prefix claploc_ --expect 10 --timeout 20
"""

import argparse
import sys
import time

import iceoryx2 as iox

import claploc_messages as m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="claploc_")
    ap.add_argument("--expect", type=int, default=10, help="frames to wait for")
    ap.add_argument("--timeout", type=float, default=20.0, help="s")
    ap.add_argument("--ready-file", help="touched once subscribed")
    args = ap.parse_args()

    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    node = m.node(args.prefix, "python-reader")
    service = m.frame_service(node, m.LANDMARKS)
    subscriber = service.subscriber_builder().create()
    if args.ready_file:
        open(args.ready_file, "w").close()
    got, bad = 0, 0
    deadline = time.monotonic() + args.timeout
    try:
        while got < args.expect and time.monotonic() < deadline:
            sample = subscriber.receive()
            if sample is None:
                time.sleep(0.002)
                continue
            f = sample.payload().contents
            n = f.count
            labels = sorted(f.landmarks[i].label for i in range(min(n, m.MAX_LANDMARKS)))
            # the publisher's frames: an L and a G, both within range
            if n == 2 and labels == [m.LABELS["L"], m.LABELS["G"]] and f.header.stamp_ns > 0:
                got += 1
            else:
                bad += 1
            sample.delete()
    finally:
        subscriber.delete()
        del service
        del node
    print(f"read {got} expected frames ({bad} others) from {m.LANDMARKS}")
    return 0 if got >= args.expect else 1


if __name__ == "__main__":
    sys.exit(main())

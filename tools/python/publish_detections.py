#!/usr/bin/env python3
"""Publishes landmark detections into claploc's intake over shared memory.

A vision process written in Python does what this example does: fill a
`LandmarkFrame` (ctypes mirror in claploc_messages.py), send it on
"claploc/detections" and notify "claploc/detections/notify" so the intake
wakes up. claploc-intake validates each frame and republishes it on
"claploc/landmarks".

    python3 publish_detections.py --prefix claploc_ --frames 40 --rate 40
"""

import argparse
import ctypes
import math
import sys
import time

import iceoryx2 as iox

import claploc_messages as m


def fill(frame: m.LandmarkFrame, k: int, stamp_ns: int) -> None:
    """Frame `k`: two detections moving slowly (a made-up detector)."""
    ctypes.memset(ctypes.addressof(frame), 0, ctypes.sizeof(frame))
    frame.header.stamp_ns = stamp_ns
    dets = [
        (m.LABELS["L"], 0.9, 2.0 + 0.01 * k, 1.0),
        (m.LABELS["G"], 0.8, 4.5, -0.8 + 0.01 * math.sin(k)),
    ]
    for i, (label, conf, x, y) in enumerate(dets):
        lm = frame.landmarks[i]
        lm.label, lm.confidence, lm.x, lm.y = label, conf, x, y
    frame.count = len(dets)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="claploc_", help="iceoryx2 prefix of the stack")
    ap.add_argument("--frames", type=int, default=40, help="frames to publish")
    ap.add_argument("--rate", type=float, default=40.0, help="frames per second")
    args = ap.parse_args()

    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    node = m.node(args.prefix, "python-vision")
    service = m.frame_service(node, m.DETECTIONS)
    publisher = service.publisher_builder().create()
    notifier = m.event_service(node, m.DETECTIONS).notifier_builder().create()

    frame = m.LandmarkFrame()
    period = 1.0 / args.rate
    start = m.monotonic_ns()
    try:
        for k in range(args.frames):
            # The camera's exposure time; here the host clock.
            stamp = m.monotonic_ns()
            fill(frame, k, stamp)
            frame.header.seq = k
            frame.header.origin_ns = stamp
            frame.header.publish_ns = m.monotonic_ns()
            sample = publisher.loan_uninit()
            sample = sample.write_payload(frame)
            sample.send()
            notifier.notify()
            time.sleep(max(0.0, start * 1e-9 + (k + 1) * period - m.monotonic_ns() * 1e-9))
    finally:
        # Drop the iceoryx2 objects before exit, or a dead node stays behind.
        notifier.delete()
        publisher.delete()
        del service
        del node
    print(f"published {args.frames} frames on {m.DETECTIONS} under prefix {args.prefix!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Sends one reset to a running claploc stack over shared memory and waits
for the fused pose that answers it (exit 0), or gives up (exit 1).

What a behaviour or referee handler in Python does: fill a `ResetRequest`
(ctypes mirror in claploc_messages.py), send it on "claploc/reset" and
notify "claploc/reset/notify"; fusion answers every reset it takes with a
pose on "claploc/pose" that carries the request's `origin_ns`.

    python3 send_reset.py --prefix claploc_ --pose=-3,-3,1.5708
    python3 send_reset.py --prefix claploc_ --pose=-3,3,-1.5708 --pose=-3,-3,1.5708
    python3 send_reset.py --prefix claploc_ --own-half
"""

import argparse
import ctypes
import math
import sys
import time

import iceoryx2 as iox

import claploc_messages as m


def triple(text: str):
    v = [float(x) for x in text.split(",")]
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (three finite numbers), got {text!r}")
    return v


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="claploc_", help="iceoryx2 prefix of the stack")
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--pose", type=triple, action="append", help="X,Y,THETA (write --pose=X,Y,THETA when X is negative); 1 to 4 times: candidates")
    what.add_argument("--own-half", action="store_true")
    what.add_argument("--global", dest="global_", action="store_true")
    what.add_argument("--fallen", action="store_true")
    ap.add_argument("--spread", type=triple, help="SX,SY,STH (default: the configured spread)")
    ap.add_argument("--timeout", type=float, default=5.0, help="s")
    args = ap.parse_args()
    if args.pose and len(args.pose) > m.MAX_RESET_POSES:
        ap.error(f"at most {m.MAX_RESET_POSES} --pose")

    r = m.ResetRequest()
    ctypes.memset(ctypes.addressof(r), 0, ctypes.sizeof(r))
    if args.pose:
        r.kind = m.SET_POSE
        for i, (x, y, th) in enumerate(args.pose):
            r.poses[i].x, r.poses[i].y, r.poses[i].theta = x, y, th
        r.count = len(args.pose)
        if args.spread:
            r.spread[0], r.spread[1], r.spread[2] = args.spread
    else:
        r.kind = m.OWN_HALF if args.own_half else m.GLOBAL if args.global_ else m.FALLEN

    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    node = m.node(args.prefix, "python-reset")
    poses = m.pose_service(node)
    subscriber = poses.subscriber_builder().create()
    resets = m.reset_service(node)
    publisher = resets.publisher_builder().create()
    notifier = m.event_service(node, m.RESET, m.REPORTS_MAX_EVENT_PORTS).notifier_builder().create()
    answer = None
    try:
        r.header.origin_ns = m.monotonic_ns()
        deadline = time.monotonic() + args.timeout
        next_send = 0.0
        while answer is None and time.monotonic() < deadline:
            if time.monotonic() >= next_send:
                # again every 0.5 s until answered: fusion's reader may
                # connect to a new publisher late
                r.header.publish_ns = m.monotonic_ns()
                sample = publisher.loan_uninit()
                sample = sample.write_payload(r)
                sample.send()
                notifier.notify()
                next_send = time.monotonic() + 0.5
            while True:
                sample = subscriber.receive()
                if sample is None:
                    break
                p = sample.payload().contents
                if p.header.origin_ns == r.header.origin_ns:
                    answer = (p.pose.x, p.pose.y, p.pose.theta, p.status, p.resets)
                sample.delete()
            time.sleep(0.005)
    finally:
        notifier.delete()
        publisher.delete()
        subscriber.delete()
        del resets
        del poses
        del node
    if answer is None:
        print(f"no answer from fusion under prefix {args.prefix!r} within {args.timeout} s", file=sys.stderr)
        return 1
    x, y, th, status, n = answer
    flags = [name for bit, name in [(m.LOCALIZED, "LOCALIZED"), (m.RESET_BIT, "RESET"),
                                    (m.NOT_LOCALIZED, "NOT_LOCALIZED"), (m.FALLEN_BIT, "FALLEN"),
                                    (m.CANDIDATES, "CANDIDATES")] if status & bit]
    print(f"taken: fused pose ({x:.3f}, {y:.3f}, {th:.3f}) [{'|'.join(flags)}], resets {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

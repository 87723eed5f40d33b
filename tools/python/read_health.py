#!/usr/bin/env python3
"""Reads the services' health reports (claploc/health, 1 Hz from every
service) under a prefix and prints one line per report: cycles, deadline
misses, worst cycle, drops and the rejections by reason code.

    python3 read_health.py --prefix claploc_ --seconds 5
    python3 read_health.py --prefix claploc_ --expect intake --rejected 15=1

Exits 0 once every `--expect` service reported (and, with `--rejected
CODE=N`, the last of them counts at least N under each CODE), 1 when the
time is up first.
"""

import argparse
import sys
import time

import claploc_messages as m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="claploc_")
    ap.add_argument("--seconds", type=float, default=10.0, help="read this long at most")
    ap.add_argument("--expect", action="append", default=[], help="a service that must report (repeatable)")
    ap.add_argument("--rejected", action="append", default=[], help="CODE=N: the expected services count >= N under CODE")
    args = ap.parse_args()
    need = {}
    for r in args.rejected:
        code, n = r.split("=")
        need[int(code)] = int(n)
    iox = m._iox()
    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    node = m.node(args.prefix, "python-health")
    service = m.health_service(node)
    sub = service.subscriber_builder().create()
    met = set()
    deadline = time.monotonic() + args.seconds
    try:
        while time.monotonic() < deadline:
            sample = sub.receive()
            if sample is None:
                if args.expect and met >= set(args.expect):
                    break
                time.sleep(0.01)
                continue
            h = sample.payload().contents
            name = h.service_name()
            rejected = {i: h.rejected[i] for i in range(m.MAX_REJECT_REASONS) if h.rejected[i]}
            print(
                f"{name}: cycles {h.cycles}, deadline misses {h.deadline_misses}, worst cycle "
                f"{h.worst_cycle_ns / 1e3:.1f} us, drops {h.drops}, rejected {rejected}, rss {h.rss_bytes >> 20} MiB"
            )
            if name in args.expect and all(h.rejected[c] >= n for c, n in need.items()):
                met.add(name)
            sample.delete()
    finally:
        sub.delete()
        del service
        del node
    missing = set(args.expect) - met
    if missing:
        print(f"no (matching) health report from {sorted(missing)} under {args.prefix!r}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

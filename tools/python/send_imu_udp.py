#!/usr/bin/env python3
"""Sends a standing robot's IMU samples and leg kinematics to a claploc
intake over UDP (what a walking controller without iceoryx2 does), in the
binary forms (`--json`: the JSON forms), at `--rate` Hz.

    python3 send_imu_udp.py --to 127.0.0.1:5700 --samples 1000
    python3 send_imu_udp.py --to 127.0.0.1:5700 --check --prefix claploc_

With `--check` it also subscribes to claploc/imu and claploc/kinematics
under `--prefix` (needs iceoryx2) and fails (exit 1) unless every sample it
sent came out of the intake with its values.
"""

import argparse
import json
import socket
import sys
import time

import claploc_messages as m

GYRO = (0.0, 0.0, 0.01)
ACCEL = (0.0, 0.0, 9.81)
FEET = [(0, True, (0.0, 0.1, -0.7), None), (1, True, (0.0, -0.1, -0.7), None)]


def datagrams(k: int, t: float, as_json: bool):
    """The k-th IMU sample and kinematics at time t, as datagrams."""
    if as_json:
        imu = {"type": "imu", "t": t, "gyro": list(GYRO), "accel": list(ACCEL)}
        kin = {
            "type": "kinematics",
            "t": t,
            "feet": [{"id": i, "contact": c, "pos": list(p)} for i, c, p, _ in FEET],
        }
        return [json.dumps(imu).encode(), json.dumps(kin).encode()]
    return [m.udp_imu(t, GYRO, ACCEL), m.udp_kinematics(t, FEET)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--to", default="127.0.0.1:5700", help="the intake's udp_bind, IP:PORT")
    ap.add_argument("--samples", type=int, default=500)
    ap.add_argument("--rate", type=float, default=500.0, help="Hz")
    ap.add_argument("--start", type=float, default=1.0, help="time of the first sample, s")
    ap.add_argument("--json", action="store_true", help="send the JSON forms")
    ap.add_argument("--check", action="store_true", help="read them back from shared memory")
    ap.add_argument("--prefix", default="claploc_", help="iceoryx2 prefix of the stack (--check)")
    ap.add_argument("--timeout", type=float, default=10.0, help="s (--check)")
    args = ap.parse_args()
    host, port = args.to.rsplit(":", 1)
    subs = None
    if args.check:
        iox = m._iox()
        iox.set_log_level_from_env_or(iox.LogLevel.Warn)
        node = m.node(args.prefix, "python-udp-check")
        services = [m.stream_service(node, m.IMU, m.ImuSample), m.stream_service(node, m.KINEMATICS, m.LegKinematics)]
        subs = [s.subscriber_builder().create() for s in services]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    period = 1.0 / args.rate
    t0 = time.monotonic()
    for k in range(args.samples):
        for d in datagrams(k, args.start + k * period, args.json):
            sock.sendto(d, (host, int(port)))
        # paced on the host clock
        delay = t0 + (k + 1) * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    print(f"sent {args.samples} IMU samples and kinematics to {args.to} ({'JSON' if args.json else 'binary'})")
    if subs is None:
        return 0
    stamps = [set(), set()]
    want = {round((args.start + k * period) * 1e9) for k in range(args.samples)}
    bad = 0
    deadline = time.monotonic() + args.timeout
    while (len(stamps[0]) < len(want) or len(stamps[1]) < len(want)) and time.monotonic() < deadline:
        for i, sub in enumerate(subs):
            while True:
                sample = sub.receive()
                if sample is None:
                    break
                p = sample.payload().contents
                if i == 0:
                    ok = tuple(p.gyro) == GYRO and tuple(p.accel) == ACCEL
                else:
                    ok = p.count == 2 and all(p.feet[j].contact == 1 for j in range(2))
                if ok and p.header.stamp_ns in want and p.header.origin_ns > 0:
                    stamps[i].add(p.header.stamp_ns)
                else:
                    bad += 1
                sample.delete()
        time.sleep(0.005)
    for sub in subs:
        sub.delete()
    print(f"read back {len(stamps[0])} IMU samples and {len(stamps[1])} kinematics ({bad} others)")
    return 0 if stamps[0] == want and stamps[1] == want and bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

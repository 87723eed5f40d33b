#!/usr/bin/env python3
"""An independent Foxglove WebSocket client for `claploc view`.

Connects with the subprotocol foxglove.sdk.v1 (the Foxglove WebSocket
protocol as the official Foxglove SDK's server speaks it; the `websockets`
package from PyPI, no claploc code), checks the serverInfo and the
advertised channels, subscribes to every advertised channel (channels
advertised later too) and decodes the message data frames (opcode 1,
subscription id u32 LE, log time u64 LE, JSON payload). Fails unless every
channel of --expect (with --all: every advertised channel) sent at least
one message within --timeout seconds and the fused pose decodes as a
foxglove.PoseInFrame in the field frame; the point clouds (hypotheses,
particles) must decode (base64 data, whole points of float32 fields).

    view_client.py --url ws://127.0.0.1:8765 \
        --expect /foxglove/field,/foxglove/pose,/foxglove/detections
    view_client.py --url ws://127.0.0.1:8765 --all

Prints one line per channel (messages received, the first one's fields)
and a sample of the pose. Exit 0 on success, 1 on a failed check.
"""

import argparse
import base64
import json
import math
import struct
import sys
import time

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"


def fail(msg):
    print(f"view_client: FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def check_pose(p):
    """A foxglove.PoseInFrame in the field frame with a unit quaternion."""
    if p.get("frame_id") != "field":
        fail(f"pose frame_id {p.get('frame_id')!r}, expected 'field'")
    pos, q = p["pose"]["position"], p["pose"]["orientation"]
    for k in ("x", "y", "z"):
        if not isinstance(pos[k], (int, float)) or not math.isfinite(pos[k]):
            fail(f"pose position {k} = {pos[k]!r}")
    norm = math.sqrt(sum(q[k] ** 2 for k in ("x", "y", "z", "w")))
    if abs(norm - 1.0) > 1e-6:
        fail(f"pose orientation is not a unit quaternion (norm {norm})")
    ts = p["timestamp"]
    if not (isinstance(ts["sec"], int) and 0 <= ts["nsec"] < 1_000_000_000):
        fail(f"pose timestamp {ts!r}")
    theta = 2.0 * math.atan2(q["z"], q["w"])
    return pos["x"], pos["y"], theta


def check_cloud(topic, c):
    """A foxglove.PointCloud in the field frame: whole points of float32
    fields (x, y, theta, weight among them), finite; their number."""
    if c.get("frame_id") != "field":
        fail(f"{topic}: frame_id {c.get('frame_id')!r}")
    names = [f["name"] for f in c["fields"]]
    for k in ("x", "y", "theta", "weight"):
        if k not in names:
            fail(f"{topic}: no field {k!r} in {names}")
    if any(f["type"] != 7 for f in c["fields"]):
        fail(f"{topic}: a field is not FLOAT32: {c['fields']}")
    data = base64.b64decode(c["data"], validate=True)
    stride = c["point_stride"]
    if stride != 4 * len(names) or len(data) % stride:
        fail(f"{topic}: {len(data)} bytes of points of stride {stride}")
    values = struct.unpack(f"<{len(data) // 4}f", data)
    if not all(math.isfinite(v) for v in values):
        fail(f"{topic}: a value that is not finite")
    return len(data) // stride


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--url", required=True)
    ap.add_argument("--expect", default="/foxglove/field,/foxglove/pose",
                    help="comma-separated topics that must send a message")
    ap.add_argument("--all", action="store_true",
                    help="every advertised channel must send a message")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args()
    expect = [t for t in args.expect.split(",") if t]
    clouds = {}        # topic -> points in its first message

    deadline = time.monotonic() + args.timeout
    ws = None
    while ws is None:
        try:
            ws = connect(args.url, subprotocols=[SUBPROTOCOL], open_timeout=5,
                         max_size=16 << 20)
        except (OSError, TimeoutError) as e:
            if time.monotonic() > deadline:
                fail(f"cannot connect to {args.url}: {e}")
            time.sleep(0.2)
    with ws:
        if ws.subprotocol != SUBPROTOCOL:
            fail(f"the server chose the subprotocol {ws.subprotocol!r}")
        info = json.loads(ws.recv(timeout=10))
        if info.get("op") != "serverInfo" or not isinstance(info.get("capabilities"), list):
            fail(f"first message is not a serverInfo: {info}")
        print(f"view_client: serverInfo: {info['name']!r}, metadata {info.get('metadata')}")

        channels = {}      # id -> channel
        subs = {}          # subscription id -> channel id
        counts = {}        # topic -> messages
        first = {}         # topic -> first decoded message
        pose_sample = None
        while time.monotonic() < deadline:
            wanted = expect + ([c["topic"] for c in channels.values()] if args.all else [])
            if all(counts.get(t, 0) > 0 for t in wanted) and pose_sample is not None \
                    and (not args.all or channels):
                break
            try:
                m = ws.recv(timeout=max(0.05, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(m, str):
                msg = json.loads(m)
                op = msg.get("op")
                if op == "advertise":
                    new = []
                    for c in msg["channels"]:
                        for k in ("id", "topic", "encoding", "schemaName", "schema"):
                            if k not in c:
                                fail(f"advertised channel without {k!r}: {c}")
                        if c["encoding"] != "json":
                            fail(f"channel {c['topic']}: encoding {c['encoding']!r}")
                        json.loads(c["schema"])  # a JSON Schema
                        channels[c["id"]] = c
                        sid = len(subs) + 1
                        subs[sid] = c["id"]
                        new.append({"id": sid, "channelId": c["id"]})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif op == "status":
                    fail(f"status from the server: {msg}")
                continue
            if len(m) < 13 or m[0] != 1:
                fail(f"binary message of {len(m)} bytes, opcode {m[0] if m else None}")
            sid, log_time = struct.unpack_from("<IQ", m, 1)
            if sid not in subs:
                fail(f"message data for subscription {sid}, never made")
            c = channels[subs[sid]]
            payload = json.loads(m[13:])
            topic = c["topic"]
            counts[topic] = counts.get(topic, 0) + 1
            first.setdefault(topic, payload)
            if c["schemaName"] == "foxglove.PointCloud" and topic not in clouds:
                clouds[topic] = check_cloud(topic, payload)
            if topic == "/foxglove/pose":
                pose_sample = check_pose(payload)
                if log_time <= 0:
                    fail(f"pose log time {log_time}")

        # bad input is answered with an error status (level 2), the
        # connection stays up
        ws.send("{not json")
        answer = {}
        while answer.get("op") != "status":
            m = ws.recv(timeout=10)
            answer = json.loads(m) if isinstance(m, str) else {}
        if answer.get("level") != 2 or not answer.get("message"):
            fail(f"bad JSON answered with {answer}")

    for t in sorted(channels.values(), key=lambda c: c["id"]):
        n = counts.get(t["topic"], 0)
        keys = ",".join(sorted(first[t["topic"]].keys())) if n else "-"
        print(f"view_client: {t['topic']:<32} {t['schemaName']:<22} {n:>5} messages  ({keys})")
    if args.all:
        expect += [c["topic"] for c in channels.values()]
        if not channels:
            fail("no channel advertised")
    missing = sorted({t for t in expect if counts.get(t, 0) == 0})
    if missing:
        fail(f"no message within {args.timeout} s on {', '.join(missing)} "
             f"(advertised: {', '.join(c['topic'] for c in channels.values())})")
    if pose_sample is None:
        fail("no fused pose decoded")
    scene = first.get("/foxglove/field")
    if scene is not None and not scene["entities"][0]["lines"]:
        fail("the field scene has no lines")
    x, y, th = pose_sample
    points = ", ".join(f"{t} {n} points" for t, n in sorted(clouds.items()))
    print(f"view_client: ok: {len(counts)} of {len(channels)} channels sent; pose ({x:.2f}, {y:.2f}, "
          f"{math.degrees(th):.1f} deg) in frame field; {points or 'no point cloud'}; "
          f"bad JSON answered with an error status ({answer['message']!r})")


if __name__ == "__main__":
    main()

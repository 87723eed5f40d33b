"""Reads a claploc trace (MCAP) with the `mcap` package from PyPI and checks it.

An independent reader: the message layouts below are written from the
documentation (docs/architecture.md, docs/traces.md), not from the Rust
code, and decoded with `struct`. It checks

- the file is chunked, compressed and indexed (summary, statistics, chunk
  indexes), and the statistics' message counts are the messages read;
- every channel: its message encoding, its schema's name (the versioned
  type name) and encoding, and the layout in the schema (size, alignment,
  each field's offset and size) against the documented one;
- every message: its size, and that it decodes; one message of each kind
  is printed;
- with --scenario FILE (the scenario the trace was imported from): the
  scenario header in the metadata, the count of each kind, and that every
  message decodes to the values of its scenario record;
- with --recorded: stamps and sequence numbers go forward per publisher,
  and the decoded values are plausible (finite poses, known service names);
- every channel of --expect has messages;
- the Foxglove view (channels under /foxglove/, JSON in Foxglove's types):
  the field scene once with its lines and the map's 31 landmarks, the poses
  in the field frame with unit quaternions, the uncertainty ellipse, the
  detections, the status, the log and the markers of resets and merges,
  the health reports, the estimates' scenes and numbers, and the point
  clouds (hypotheses, particles).

    python3 read_trace.py TRACE.mcap [--scenario S.jsonl | --recorded] [--expect a,b,c]

Exits 0 when every check passes, 1 with the failures listed otherwise.
"""

import argparse
import base64
import json
import math
import struct
import sys

from mcap.reader import make_reader

MESSAGE_ENCODING = "claploc-repr-c"
SCHEMA_ENCODING = "claploc-layout"

# The Foxglove view: topic -> Foxglove type (JSON messages, jsonschema schemas).
VIEW = {
    "/foxglove/field": "foxglove.SceneUpdate",
    "/foxglove/pose": "foxglove.PoseInFrame",
    "/foxglove/truth": "foxglove.PoseInFrame",
    "/foxglove/pose_uncertainty": "foxglove.SceneUpdate",
    "/foxglove/pose_status": "claploc.PoseStatus",
    "/foxglove/detections": "foxglove.SceneUpdate",
    "/foxglove/log": "foxglove.Log",
    "/foxglove/events": "foxglove.SceneUpdate",
    "/foxglove/hypotheses": "foxglove.PointCloud",
    "/foxglove/local_estimate": "foxglove.SceneUpdate",
    "/foxglove/local_support": "claploc.LocalEstimate",
    "/foxglove/global_estimate": "foxglove.SceneUpdate",
    "/foxglove/global_support": "claploc.GlobalEstimate",
    "/foxglove/particles": "foxglove.PointCloud",
    "/foxglove/calibration": "claploc.Calibration",
}
VIEW.update({f"/foxglove/health/{s}": "claploc.Health" for s in (
    "intake", "inekf", "clap-local", "global-verifier", "fusion", "view")})

# The documented layouts: (field, struct format), little-endian, no implicit
# padding (the messages have explicit padding fields).
HEADER = [("seq", "Q"), ("stamp_ns", "Q"), ("origin_ns", "Q"), ("publish_ns", "Q")]
POSE = [("x", "d"), ("y", "d"), ("theta", "d")]
FOOT = [("id", "B"), ("contact", "B"), ("has_cov", "B"), ("_pad", "5s"),
        ("pos", "3d"), ("cov", "3d")]
LANDMARK = [("label", "B"), ("_pad", "3s"), ("confidence", "f"), ("x", "d"), ("y", "d")]
HYPOTHESIS = [("pose", POSE), ("weight", "d")]

MAX_RESET_POSES = 4
MAX_FEET = 4
MAX_LANDMARKS = 32
MAX_HYPOTHESES = 4096
MAX_PARTICLE_SAMPLES = 128

# topic -> (type name, fields); a field's format is a struct format, a
# nested field list, or (field list, count) for an array of structs.
TYPES = {
    "claploc/imu": ("claploc::ImuSampleV1", [
        ("header", HEADER), ("gyro", "3d"), ("accel", "3d")]),
    "claploc/kinematics": ("claploc::LegKinematicsV1", [
        ("header", HEADER), ("count", "I"), ("_pad", "I"), ("feet", (FOOT, MAX_FEET))]),
    "claploc/detections": ("claploc::LandmarkFrameV2", [
        ("header", HEADER), ("count", "I"), ("_pad", "I"),
        ("landmarks", (LANDMARK, MAX_LANDMARKS))]),
    "claploc/landmarks": ("claploc::LandmarkFrameV2", None),  # as detections
    "claploc/odometry": ("claploc::OdometryV1", [
        ("header", HEADER), ("orientation", "4d"), ("velocity", "3d"), ("position", "3d"),
        ("planar", POSE), ("planar_cov", "9d"), ("status", "I"), ("_pad", "I")]),
    "claploc/hypotheses": ("claploc::HypothesesV1", [
        ("header", HEADER), ("frame_seq", "Q"), ("odometry_at_frame", POSE), ("count", "I"),
        ("truncated", "I"), ("poses", (HYPOTHESIS, MAX_HYPOTHESES))]),
    "claploc/local-estimate": ("claploc::LocalEstimateV2", [
        ("header", HEADER), ("frame_seq", "Q"), ("pose", POSE), ("cov", "9d"),
        ("prior", POSE), ("support", "I"), ("total", "I"), ("valid", "B"),
        ("observations", "B"), ("fitting", "B"), ("_pad", "5s")]),
    "claploc/global-estimate": ("claploc::GlobalEstimateV2", [
        ("header", HEADER), ("centroids", (POSE, 2)), ("support", "2I"), ("chosen", "I"),
        ("pooled", "I"), ("valid", "B"), ("_pad", "3s"), ("prior_support", "I")]),
    "claploc/pose": ("claploc::FusedPoseV1", [
        ("header", HEADER), ("pose", POSE), ("cov", "9d"), ("status", "I"), ("resets", "I")]),
    "claploc/reset": ("claploc::ResetRequestV2", [
        ("header", HEADER), ("kind", "I"), ("count", "I"), ("poses", (POSE, MAX_RESET_POSES)),
        ("spread", "3d")]),
    "claploc/particles": ("claploc::ParticlesV1", [
        ("header", HEADER), ("total", "I"), ("count", "I"), ("modes", "I"), ("_pad", "I"),
        ("samples", (HYPOTHESIS, MAX_PARTICLE_SAMPLES))]),
    "claploc/health": ("claploc::HealthV2", [
        ("header", HEADER), ("service", "24s"), ("cycles", "Q"), ("deadline_misses", "Q"),
        ("worst_cycle_ns", "Q"), ("recent_worst_cycle_ns", "Q"), ("period_ns", "Q"),
        ("drops", "Q"), ("rejected", "16Q"), ("rss_bytes", "Q"), ("cpu_ns", "Q")]),
    "claploc/truth": ("claploc::TruthPoseV1", [("header", HEADER), ("pose", POSE)]),
    "claploc/calibration": ("claploc::CalibrationV2", [
        ("header", HEADER), ("applied", "4d"), ("applied_std", "4d"), ("estimate", "4d"),
        ("estimate_std", "4d"), ("sigma_factor", "d"), ("frames_used", "Q"), ("batches", "4I"),
        ("status", "I"), ("_pad", "I")]),
    "claploc/progress": ("claploc::ProgressV1", [
        ("header", HEADER), ("service", "24s"), ("reads", "I"), ("writes", "I"),
        ("received", "16Q"), ("published", "16Q")]),
}
TYPES["claploc/landmarks"] = ("claploc::LandmarkFrameV2", TYPES["claploc/detections"][1])

SERVICES = {"intake", "inekf", "clap-local", "global-verifier", "fusion"}
LABELS = ["L", "T", "X", "G"]


def size_of(fmt):
    if isinstance(fmt, str):
        return struct.calcsize("<" + fmt)
    if isinstance(fmt, tuple):
        return size_of(fmt[0]) * fmt[1]
    return sum(size_of(f) for _, f in fmt)


def decode(fields, data, at=0):
    """The fields' values from `data` at offset `at`, as a dict."""
    out = {}
    for name, fmt in fields:
        if isinstance(fmt, str):
            v = struct.unpack_from("<" + fmt, data, at)
            out[name] = v[0] if len(v) == 1 else list(v)
        elif isinstance(fmt, tuple):
            one = size_of(fmt[0])
            out[name] = [decode(fmt[0], data, at + k * one) for k in range(fmt[1])]
        else:
            out[name] = decode(fmt, data, at)
        at += size_of(fmt)
    return out


class Checker:
    def __init__(self):
        self.failures = []

    def check(self, ok, what):
        if not ok:
            self.failures.append(what)
        return ok


def check_layout(c, topic, schema):
    """The schema's layout against the documented one."""
    type_name, fields = TYPES[topic]
    c.check(schema.name == type_name, f"{topic}: schema {schema.name!r}, documented {type_name!r}")
    c.check(schema.encoding == SCHEMA_ENCODING,
            f"{topic}: schema encoding {schema.encoding!r}, not {SCHEMA_ENCODING!r}")
    try:
        layout = json.loads(schema.data)
    except ValueError as e:
        c.check(False, f"{topic}: the schema's layout is not JSON: {e}")
        return
    size = size_of(fields)
    c.check(layout.get("type_name") == type_name, f"{topic}: layout names {layout.get('type_name')!r}")
    c.check(layout.get("size") == size, f"{topic}: layout size {layout.get('size')}, documented {size}")
    c.check(layout.get("align") == 8, f"{topic}: layout align {layout.get('align')}, documented 8")
    c.check(layout.get("byte_order") == "little", f"{topic}: byte order {layout.get('byte_order')!r}")
    theirs = [(f["name"], f["offset"], f["size"]) for f in layout.get("fields", [])]
    ours, at = [], 0
    for name, fmt in fields:
        ours.append((name, at, size_of(fmt)))
        at += size_of(fmt)
    c.check(theirs == ours, f"{topic}: fields {theirs} in the schema, documented {ours}")
    header = layout.get("types", {}).get("claploc::HeaderV1", {}).get("fields", [])
    c.check([(f["name"], f["offset"]) for f in header] ==
            [(n, 8 * k) for k, (n, _) in enumerate(HEADER)],
            f"{topic}: the schema's claploc::HeaderV1 is {header}")


def stamp(t):
    """A scenario time as the trace's stamp_ns (rounded to the ns)."""
    return round(t * 1e9)


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def expected_message(rec):
    """(topic, check) for one scenario record: check(decoded) -> mismatch or None."""
    kind = rec["type"]
    if kind == "imu":
        def check(m):
            if (m["gyro"], m["accel"]) != (rec["gyro"], rec["accel"]):
                return f"gyro {m['gyro']} accel {m['accel']}"
        return "claploc/imu", check
    if kind == "kinematics":
        def check(m):
            feet = m["feet"][:m["count"]]
            want = rec["feet"][:MAX_FEET]
            if len(feet) != len(want):
                return f"{len(feet)} feet, {len(want)} in the scenario"
            for f, w in zip(feet, want):
                cov = w.get("cov")
                got = (f["id"], bool(f["contact"]), f["pos"], f["cov"] if f["has_cov"] else None)
                if got != (w["id"], w["contact"], w["pos"], cov):
                    return f"foot {got}, scenario {w}"
        return "claploc/kinematics", check
    if kind == "landmarks":
        def check(m):
            got = m["landmarks"][:m["count"]]
            want = rec["observations"][:MAX_LANDMARKS]
            if len(got) != len(want):
                return f"{len(got)} landmarks, {len(want)} in the scenario"
            for g, w in zip(got, want):
                conf = f32(w["confidence"]) if "confidence" in w else 1.0
                if (LABELS[g["label"]], g["x"], g["y"], g["confidence"]) != \
                        (w["label"], w["x"], w["y"], conf):
                    return f"landmark {g}, scenario {w}"
        return "claploc/detections", check
    if kind in ("odometry", "truth"):
        key = "planar" if kind == "odometry" else "pose"

        def check(m):
            p = m[key]
            if (p["x"], p["y"], p["theta"]) != (rec["x"], rec["y"], rec["theta"]):
                return f"{key} {p}"
        return f"claploc/{kind}", check
    return None, None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trace")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--scenario", help="the scenario file the trace was imported from")
    mode.add_argument("--recorded", action="store_true", help="a trace recorded from a live stack")
    ap.add_argument("--expect", default="", help="channels that must be there, comma separated")
    a = ap.parse_args()
    c = Checker()

    with open(a.trace, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        c.check(header.profile == "claploc", f"MCAP profile {header.profile!r}")
        summary = reader.get_summary()
        if not c.check(summary is not None and summary.statistics is not None,
                       "no summary with statistics: not indexed"):
            return report(c)
        c.check(len(summary.chunk_indexes) > 0, "no chunk index: not chunked")
        c.check(all(ci.compression == "zstd" for ci in summary.chunk_indexes),
                f"chunk compression {sorted({ci.compression for ci in summary.chunk_indexes})}")
        channels = {ch.id: ch for ch in summary.channels.values()}
        topics = {ch.topic: ch for ch in channels.values()}
        for t in filter(None, a.expect.split(",")):
            c.check(t in topics, f"no channel {t} (channels: {sorted(topics)})")
        for ch in channels.values():
            if ch.topic in VIEW:
                schema = summary.schemas[ch.schema_id]
                c.check((schema.name, schema.encoding, ch.message_encoding) ==
                        (VIEW[ch.topic], "jsonschema", "json"),
                        f"{ch.topic}: {schema.name} {schema.encoding} {ch.message_encoding}")
                continue
            if not c.check(ch.topic in TYPES, f"unknown channel {ch.topic}"):
                continue
            c.check(ch.message_encoding == MESSAGE_ENCODING,
                    f"{ch.topic}: message encoding {ch.message_encoding!r}")
            check_layout(c, ch.topic, summary.schemas[ch.schema_id])
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}

        counts = {t: 0 for t in topics}
        first = {}
        last = {}  # topic -> (seq, stamp) of the previous message
        decoded = {}  # topic -> decoded messages (imported: all, in order)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            if topic in VIEW:
                counts[topic] += 1
                first.setdefault(topic, json.loads(message.data))
                continue
            if topic not in TYPES:
                continue
            fields = TYPES[topic][1]
            counts[topic] += 1
            if not c.check(len(message.data) == size_of(fields),
                           f"{topic}: a message of {len(message.data)} bytes"):
                continue
            m = decode(fields, message.data)
            first.setdefault(topic, m)
            h = m["header"]
            if a.recorded:
                c.check(message.log_time == h["publish_ns"],
                        f"{topic}: log time {message.log_time}, publish_ns {h['publish_ns']}")
                # per publisher: health comes from five of them
                key = (topic, m.get("service"))
                if key in last:
                    seq, st = last[key]
                    c.check(h["seq"] > seq, f"{topic}: seq {h['seq']} after {seq}")
                    if topic in ("claploc/imu", "claploc/odometry", "claploc/pose"):
                        c.check(h["stamp_ns"] >= st, f"{topic}: stamp {h['stamp_ns']} after {st}")
                last[key] = (h["seq"], h["stamp_ns"])
            else:
                c.check(message.log_time == h["stamp_ns"],
                        f"{topic}: log time {message.log_time}, stamp_ns {h['stamp_ns']}")
                decoded.setdefault(topic, []).append(m)

    stats = summary.statistics.channel_message_counts
    for t, n in counts.items():
        c.check(stats.get(topics[t].id, 0) == n,
                f"{t}: {n} messages read, the statistics say {stats.get(topics[t].id, 0)}")

    for t in filter(None, a.expect.split(",")):
        c.check(counts.get(t, 0) > 0, f"{t}: no message")
    check_view(c, counts, first)
    view = {t: counts.pop(t) for t in list(counts) if t in VIEW}
    if a.scenario:
        check_scenario(c, a.scenario, metadata, counts, decoded)
    else:
        check_recorded(c, first)
    counts.update(view)

    print(f"{a.trace}: {len(channels)} channels, {len(summary.chunk_indexes)} chunks, "
          f"{summary.statistics.message_count} messages")
    for t in sorted(counts):
        example = first.get(t)
        print(f"  {t:<26} {VIEW.get(t) or TYPES.get(t, ('?',))[0]:<28} {counts[t]:>8}  first: "
              f"{short(example) if example else '-'}")
    return report(c)


def short_message(m):
    keep = {k: v for k, v in m.items() if not k.startswith("_") and k not in (
        "landmarks", "feet", "poses", "rejected", "cov", "planar_cov")}
    keep["header"] = {k: m["header"][k] for k in ("seq", "stamp_ns")}
    if isinstance(keep.get("service"), bytes):
        keep["service"] = keep["service"].rstrip(b"\0").decode(errors="replace")
    s = json.dumps(keep, default=str)
    return s if len(s) < 160 else s[:157] + "..."


def check_view(c, counts, first):
    """The Foxglove view: the field scene once, poses in the field frame."""
    if "/foxglove/field" in counts:
        c.check(counts["/foxglove/field"] == 1, f"{counts['/foxglove/field']} field scenes")
        e = first["/foxglove/field"]["entities"][0]
        c.check(e["frame_id"] == "field" and len(e["lines"]) >= 8 and len(e["texts"]) == 31,
                f"the field scene: frame {e['frame_id']}, {len(e['lines'])} lines, "
                f"{len(e['texts'])} labels")
    for t in ("/foxglove/pose", "/foxglove/truth"):
        if t in first:
            p = first[t]
            q = p["pose"]["orientation"]
            c.check(p["frame_id"] == "field" and abs(math.hypot(q["z"], q["w"]) - 1) < 1e-9,
                    f"{t}: {p}")
    for t in ("/foxglove/pose_uncertainty", "/foxglove/detections"):
        if t in first:
            e = first[t]["entities"][0]
            c.check(e["frame_id"] == "field" and isinstance(e["spheres"], list)
                    and isinstance(e["lines"], list), f"{t}: {e}")
    if "/foxglove/pose_uncertainty" in first:
        e = first["/foxglove/pose_uncertainty"]["entities"][0]
        c.check(len(e["lines"]) >= 1 and len(e["lines"][0]["points"]) > 8,
                f"the uncertainty scene has no ellipse: {e}")
    if "/foxglove/pose_status" in first:
        s = first["/foxglove/pose_status"]
        c.check(isinstance(s["status"], str) and isinstance(s["bits"], int), f"status {s}")
    if "/foxglove/log" in first:
        m = first["/foxglove/log"]
        c.check(m["level"] in (1, 2, 3, 4, 5) and "reset" in m["message"], f"log {m}")
    for t, m in first.items():
        if t.startswith("/foxglove/health/"):
            c.check(m["service"] == t.rsplit("/", 1)[1] and m["cycles"] >= 0, f"{t}: {m}")
            c.check(m["cpu_s"] >= 0, f"{t}: cpu_s {m.get('cpu_s')}")
        if VIEW.get(t) == "foxglove.PointCloud":
            names = [f["name"] for f in m["fields"]]
            data = base64.b64decode(m["data"], validate=True)
            c.check(m["frame_id"] == "field" and names == ["x", "y", "z", "theta", "weight"]
                    and m["point_stride"] == 20 and len(data) % 20 == 0,
                    f"{t}: fields {names}, stride {m['point_stride']}, {len(data)} bytes")
    if "/foxglove/events" in first:
        e = first["/foxglove/events"]["entities"][0]
        c.check(e["frame_id"] == "field" and e["lifetime"]["sec"] > 0
                and e["texts"][0]["text"].split()[0] in ("reset", "merge"),
                f"reset or merge marker {e}")
    if "/foxglove/local_estimate" in first:
        e = first["/foxglove/local_estimate"]["entities"][0]
        c.check(e["frame_id"] == "field" and isinstance(e["arrows"], list), f"local estimate {e}")
    if "/foxglove/global_support" in first:
        g = first["/foxglove/global_support"]
        c.check(g["chosen"] in (0, 1) and g["pooled"] >= 0, f"global support {g}")


def short(m):
    if "point_stride" in m:
        return f"a point cloud of {len(base64.b64decode(m['data'])) // m['point_stride']} points"
    if "entities" in m:
        e = m["entities"][0]
        return (f"a scene of {len(e['lines'])} lines, {len(e['texts'])} labels, "
                f"{len(e.get('spheres', []))} spheres")
    if "frame_id" in m:
        return json.dumps(m["pose"]["position"])
    if "header" not in m:  # a JSON message of the view (log, status, health)
        t = json.dumps({k: v for k, v in m.items() if k != "timestamp"})
        return t if len(t) < 160 else t[:157] + "..."
    return short_message(m)


def check_scenario(c, path, metadata, counts, decoded):
    with open(path) as f:
        lines = [json.loads(line) for line in f if line.strip()]
    header, records = lines[0], lines[1:]
    meta = metadata.get("claploc.scenario", {}).get("header")
    c.check(meta is not None and json.loads(meta) == header,
            "the claploc.scenario metadata is not the scenario's header line")
    by_topic = {}
    for r in records:
        topic, check = expected_message(r)
        if topic:
            by_topic.setdefault(topic, []).append((r, check))
    for topic, want in by_topic.items():
        got = decoded.get(topic, [])
        if not c.check(len(got) == len(want), f"{topic}: {len(got)} messages, "
                                              f"{len(want)} records in the scenario"):
            continue
        # the trace keeps each kind in its scenario order
        bad = 0
        for m, (r, check) in zip(got, want):
            why = check(m)
            if m["header"]["stamp_ns"] != stamp(r["t"]):
                why = f"stamp_ns {m['header']['stamp_ns']}, t {r['t']}"
            if why:
                if bad < 3:
                    c.check(False, f"{topic} at t = {r['t']}: {why}")
                bad += 1
        c.check(bad == 0, f"{topic}: {bad} messages differ from their scenario records")
    c.check(set(counts) == set(by_topic),
            f"channels {sorted(counts)}, scenario kinds {sorted(by_topic)}")


def check_recorded(c, first):
    finite = lambda p: all(math.isfinite(p[k]) for k in ("x", "y", "theta"))  # noqa: E731
    if "claploc/pose" in first:
        c.check(finite(first["claploc/pose"]["pose"]), "claploc/pose: not finite")
    if "claploc/truth" in first:
        c.check(finite(first["claploc/truth"]["pose"]), "claploc/truth: not finite")
    if "claploc/health" in first:
        name = first["claploc/health"]["service"].rstrip(b"\0").decode(errors="replace")
        c.check(name in SERVICES, f"claploc/health: service {name!r}")
    for t in ("claploc/detections", "claploc/landmarks"):
        if t in first:
            m = first[t]
            c.check(m["count"] <= MAX_LANDMARKS, f"{t}: count {m['count']}")
            c.check(all(l["label"] < 4 for l in m["landmarks"][:m["count"]]), f"{t}: a bad label")
    if "claploc/imu" in first:
        g = first["claploc/imu"]["accel"]
        c.check(5.0 < math.hypot(*g) < 15.0, f"claploc/imu: accel {g} is not about 1 g")


def report(c):
    if c.failures:
        print(f"read_trace: FAILED, {len(c.failures)} checks:", file=sys.stderr)
        for f in c.failures[:40]:
            print("  " + f, file=sys.stderr)
        return 1
    print("read_trace: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""What the fixes of a simulated scenario tell about the camera's bearing
offset: the bearing learned from motion by an estimator that is told what
no localizer knows.

The bearing offset turns every detection about the body, so no single
frame shows it; its evidence is the direction the fixes move in against
the odometry's (docs/calibration.md). This script reads a claploc
scenario file (JSON Lines v1, adult-size field) with its truth records
and, for every frame exposed in [--from, --to] s:

  * takes out the camera's true range scale and latency (given as
    options: the scenario's header says which were simulated);
  * associates every detection with the map landmark nearest to it under
    the true pose (so no association is ever wrong);
  * fits the frame's pose to its detections (least squares, each
    detection weighted by 1 / (0.05 + 0.03 r)^2 at range r).

Then, with a perfect odometry (the true path), the best estimate of the
bearing from motion is the rotation that carries the true path, turned
into the field by the fixes' mean heading, onto the fixes' positions (the
least-squares rotation about the centroids). Its error is the rotation of
the fixes' positions against the true path minus their mean heading error:
what the fixes' own noise leaves in any estimate of the bearing from
their motion over that span. A real odometry's errors come on top of it.

Usage: bearing_bound.py SCENARIO [--scale 1.03] [--bearing-deg 1]
       [--latency 0.045] [--from 3] [--to 30]
Needs numpy.
"""

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from box_bound import adult_size_map, associate, records, wrap  # noqa: E402


def truth_at(truth, t):
    """The true pose at `t`, interpolated between the truth records."""
    i = int(np.searchsorted(truth[:, 0], t))
    i = min(max(i, 1), len(truth) - 1)
    a, b = truth[i - 1], truth[i]
    u = (t - a[0]) / (b[0] - a[0])
    return (a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2]),
            wrap(a[3] + u * wrap(b[3] - a[3])))


def rotation(a, b, w=None):
    """The least-squares rotation carrying points `a` onto `b` about their
    (weighted) centroids, rad."""
    w = np.ones(len(a)) if w is None else w
    a = a - (w[:, None] * a).sum(0) / w.sum()
    b = b - (w[:, None] * b).sum(0) / w.sum()
    cross = (w * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])).sum()
    dot = (w * (a * b).sum(1)).sum()
    return math.atan2(cross, dot)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--scale", type=float, default=1.03, help="true range scale")
    ap.add_argument("--bearing-deg", type=float, default=1.0, help="true bearing offset")
    ap.add_argument("--latency", type=float, default=0.045, help="true mean latency, s")
    ap.add_argument("--from", dest="t0", type=float, default=3.0)
    ap.add_argument("--to", dest="t1", type=float, default=30.0)
    args = ap.parse_args()
    beta = math.radians(args.bearing_deg)
    landmarks = adult_size_map()
    truth, frames = [], []
    for r in records(args.scenario):
        if r.get("type") == "truth":
            truth.append((r["t"], r["x"], r["y"], r["theta"]))
        elif r.get("type") == "landmarks":
            frames.append(r)
    if len(truth) < 2:
        sys.exit(f"{args.scenario}: fewer than two truth records")
    truth = np.array(truth)
    fixes, true_pos, heading_err = [], [], []
    for f in frames:
        t = f["t"] - args.latency
        if not args.t0 <= t <= args.t1:
            continue
        x, y, th = truth_at(truth, t)
        # the heading that explains the detections (turned by +beta)
        seen = (x, y, th - beta)
        obs, mapped, w = [], [], []
        for o in f["observations"]:
            d = {"label": o["label"], "x": o["x"] / args.scale, "y": o["y"] / args.scale}
            m = associate(d, seen, landmarks)
            if m is None:
                continue
            obs.append((d["x"], d["y"]))
            mapped.append((m[1], m[2]))
            w.append((0.05 + 0.03 * math.hypot(d["x"], d["y"])) ** -2)
        if len(obs) < 2:
            continue
        obs, mapped, w = np.array(obs), np.array(mapped), np.array(w)
        phi = rotation(obs, mapped, w)
        oc = (w[:, None] * obs).sum(0) / w.sum()
        mc = (w[:, None] * mapped).sum(0) / w.sum()
        c, s = math.cos(phi), math.sin(phi)
        fixes.append(mc - np.array([c * oc[0] - s * oc[1], s * oc[0] + c * oc[1]]))
        true_pos.append((x, y))
        heading_err.append(wrap(phi - (th - beta)))
    if len(fixes) < 3:
        sys.exit(f"{args.scenario}: fewer than three fixes in [{args.t0}, {args.t1}] s")
    fixes, true_pos, heading_err = np.array(fixes), np.array(true_pos), np.array(heading_err)
    rot = rotation(true_pos, fixes)
    err = wrap(rot - heading_err.mean())
    pos_rms = math.sqrt(((fixes - true_pos) ** 2).sum(1).mean())
    print(f"{args.scenario}, {args.t0:g}-{args.t1:g} s: {len(fixes)} fixes, "
          f"position error {pos_rms:.3f} m rms, heading error "
          f"{math.degrees(math.sqrt((heading_err ** 2).mean())):.2f} deg rms; "
          f"bearing from motion with a perfect odometry: error "
          f"{math.degrees(err):+.2f} deg (positions {math.degrees(rot):+.2f}, "
          f"mean heading {math.degrees(heading_err.mean()):+.2f})")


if __name__ == "__main__":
    main()

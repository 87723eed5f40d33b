#!/usr/bin/env python3
"""What the data of a simulated scenario allows: a reference filter that is
told what no localizer knows.

It reads a claploc scenario file (JSON Lines v1, adult-size field, odometry
records) with its truth records, associates every detection with the map
landmark nearest to it under the true pose (so no association is ever
wrong), and runs one of two causal filters with the exact error models of
the paper's simulation (`claploc sim --noise uniform --noise-amp A
--odom-noise paper`):

  ekf  an extended Kalman filter: odometry increments with 0.02 / sqrt(3)
       per 10 ms step on each axis and the heading, detections with
       A / sqrt(3) per body axis;
  pf   a particle filter with the uniform errors themselves: +-0.02 per
       step, and a likelihood that is flat inside +-A and falls off steeply
       outside (exp(-(e / A)^8) per axis), which uses the bounded noise.

It prints the position and heading MAE and the divergence (more than 0.5 m
or 0.15 rad, the paper's measure) over every odometry sample, scored as
`claploc eval` scores a poses file. No localizer can be expected to do
better than these on the same file; docs/results.md uses them for the
paper's box simulation.

Usage: box_bound.py SCENARIO [--filter ekf|pf] [--amp 0.5] [--particles N]
Needs numpy.
"""

import argparse
import json
import math
import sys

import numpy as np

STEP_NOISE = 0.02  # the paper's odometry noise, +- per 10 ms step


def adult_size_map():
    """The landmarks of rt-config's adult-size field (LandmarkMap::from_dimensions)."""
    hl, hw = 7.0, 4.5
    signs = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    m = []
    m += [("L", sx * hl, sy * hw) for sx, sy in signs]
    m += [("L", sx * (hl - 1.0), sy * 2.0) for sx, sy in signs]
    m += [("L", sx * (hl - 3.0), sy * 3.0) for sx, sy in signs]
    m += [("T", sx * hl, sy * 2.0) for sx, sy in signs]
    m += [("T", sx * hl, sy * 3.0) for sx, sy in signs]
    m += [("T", 0.0, hw), ("T", 0.0, -hw)]
    m += [("X", 0.0, 0.0), ("X", hl - 2.1, 0.0), ("X", -(hl - 2.1), 0.0)]
    m += [("X", 0.0, 1.5), ("X", 0.0, -1.5)]
    m += [("G", sx * hl, sy * 1.3) for sx, sy in signs]
    return m


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def records(path):
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                yield json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"{path}:{n}: not JSON: {e}")


def associate(obs, truth, landmarks):
    """The map landmark of the same label nearest to the detection under the
    true pose, or None beyond 1 m (a false detection)."""
    c, s = math.cos(truth[2]), math.sin(truth[2])
    fx = truth[0] + c * obs["x"] - s * obs["y"]
    fy = truth[1] + s * obs["x"] + c * obs["y"]
    same = [m for m in landmarks if m[0] == obs["label"]]
    if not same:
        return None
    m = min(same, key=lambda m: (m[1] - fx) ** 2 + (m[2] - fy) ** 2)
    return m if (m[1] - fx) ** 2 + (m[2] - fy) ** 2 <= 1.0 else None


class Ekf:
    def __init__(self, pose, amp):
        self.x = np.array(pose, dtype=float)
        self.p = np.diag([1e-4, 1e-4, 1e-4])
        self.q = (STEP_NOISE / math.sqrt(3.0)) ** 2
        self.r = (amp / math.sqrt(3.0)) ** 2

    def predict(self, d):
        c, s = math.cos(self.x[2]), math.sin(self.x[2])
        f = np.array([[1, 0, -s * d[0] - c * d[1]], [0, 1, c * d[0] - s * d[1]], [0, 0, 1]])
        self.x += np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]])
        self.p = f @ self.p @ f.T + np.eye(3) * self.q

    def update(self, obs, m):
        c, s = math.cos(self.x[2]), math.sin(self.x[2])
        dx, dy = m[1] - self.x[0], m[2] - self.x[1]
        h = np.array([c * dx + s * dy, -s * dx + c * dy])
        jac = np.array([[-c, -s, -s * dx + c * dy], [s, -c, -c * dx - s * dy]])
        sm = jac @ self.p @ jac.T + np.eye(2) * self.r
        k = self.p @ jac.T @ np.linalg.inv(sm)
        self.x += k @ (np.array([obs["x"], obs["y"]]) - h)
        self.x[2] = wrap(self.x[2])
        self.p = (np.eye(3) - k @ jac) @ self.p

    def frame_done(self):
        pass

    def pose(self):
        return self.x


class UniformPf:
    def __init__(self, pose, amp, n):
        self.rng = np.random.default_rng(0)
        self.p = np.tile(np.array(pose, dtype=float), (n, 1))
        self.w = np.full(n, 1.0 / n)
        self.lw = np.zeros(n)
        self.amp = amp

    def predict(self, d):
        n = len(self.w)
        c, s = np.cos(self.p[:, 2]), np.sin(self.p[:, 2])
        u = lambda: self.rng.uniform(-STEP_NOISE, STEP_NOISE, n)
        self.p[:, 0] += c * d[0] - s * d[1] + u()
        self.p[:, 1] += s * d[0] + c * d[1] + u()
        self.p[:, 2] += d[2] + u()

    def update(self, obs, m):
        c, s = np.cos(self.p[:, 2]), np.sin(self.p[:, 2])
        dx, dy = m[1] - self.p[:, 0], m[2] - self.p[:, 1]
        ex = c * dx + s * dy - obs["x"]
        ey = -s * dx + c * dy - obs["y"]
        self.lw -= (np.abs(ex) / self.amp) ** 8 + (np.abs(ey) / self.amp) ** 8

    def frame_done(self):
        w = self.w * np.exp(self.lw - self.lw.max())
        self.w = w / w.sum()
        self.lw[:] = 0.0
        n = len(self.w)
        if 1.0 / (self.w * self.w).sum() < n / 2:
            idx = self.rng.choice(n, n, p=self.w)
            self.p = self.p[idx]
            self.w = np.full(n, 1.0 / n)

    def pose(self):
        w = self.w
        th = math.atan2((w * np.sin(self.p[:, 2])).sum(), (w * np.cos(self.p[:, 2])).sum())
        return np.array([(w * self.p[:, 0]).sum(), (w * self.p[:, 1]).sum(), th])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--filter", choices=["ekf", "pf"], default="ekf")
    ap.add_argument("--amp", type=float, default=0.5, help="half width of the uniform landmark noise, m")
    ap.add_argument("--particles", type=int, default=5000)
    a = ap.parse_args()
    landmarks = adult_size_map()
    filt, truth, last, pos_err, head_err = None, None, None, [], []
    for r in records(a.scenario):
        kind = r.get("type")
        if kind == "header":
            if r.get("field") != "adult-size":
                sys.exit(f"{a.scenario}: header: field {r.get('field')!r}: only adult-size is known here")
            ip = r["initial_pose"]
            pose = (ip["x"], ip["y"], ip["theta"])
            filt = Ekf(pose, a.amp) if a.filter == "ekf" else UniformPf(pose, a.amp, a.particles)
        elif filt is None:
            sys.exit(f"{a.scenario}: a {kind} record before the header")
        elif kind == "truth":
            truth = (r["x"], r["y"], r["theta"])
        elif kind == "odometry":
            o = (r["x"], r["y"], r["theta"])
            if last is not None:
                c, s = math.cos(last[2]), math.sin(last[2])
                dx, dy = o[0] - last[0], o[1] - last[1]
                filt.predict((c * dx + s * dy, -s * dx + c * dy, wrap(o[2] - last[2])))
            last = o
            if truth is not None:
                e = filt.pose()
                pos_err.append(math.hypot(e[0] - truth[0], e[1] - truth[1]))
                head_err.append(abs(wrap(e[2] - truth[2])))
        elif kind == "landmarks" and truth is not None:
            for obs in r["observations"]:
                m = associate(obs, truth, landmarks)
                if m is not None:
                    filt.update(obs, m)
            filt.frame_done()
    if not pos_err:
        sys.exit(f"{a.scenario}: no odometry sample with a truth record before it")
    div = sum(1 for p, h in zip(pos_err, head_err) if p > 0.5 or h > 0.15) / len(pos_err)
    print(
        f"{a.filter}: position MAE {np.mean(pos_err):.3f} m, "
        f"heading MAE {math.degrees(np.mean(head_err)):.2f} deg, "
        f"diverged {100.0 * div:.2f} % ({len(pos_err)} samples)"
    )


if __name__ == "__main__":
    main()

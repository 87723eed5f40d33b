#!/usr/bin/env python3
"""peer_scenario: an independent scenario writer for claploc (format version 1).

Pure Python 3 standard library, written from docs/scenario-format.md
alone (none of the project's simulator code), so that claploc is checked on
files it did not write (tools/python/peer_check.sh, in CI). Its own physical
models: a humanoid walking along a rounded polyline with a two-foot gait
(0.38 m/s, 0.5 s steps), lateral sway (3 cm), bob, and torso yaw (+-1.5 deg),
roll (+-2 deg) and pitch (+-1 deg) swinging with the gait; a 500 Hz IMU
(gyro white noise 0.005 rad/s a sample, constant bias, accelerometer noise
0.05 m/s^2); 500 Hz leg kinematics (2 mm); a 30 Hz camera (110 deg, 7 m,
at most 7 detections, 0.03 m + 4 % of the range, about 10 % false ones)
detecting the RoboCup adult-size field features; 100 Hz ground truth.
--camera-errors: range x1.03, bearing +1 deg, stamps 40-50 ms after the
exposure, noise correlated over 0.3 s (2 % of the range), and the torso's
roll and pitch left in a monocular ground projection at a level camera
1.2 m up. --odometry-errors: feet sliding about 1 cm a step on the turf,
leg kinematics x1.02, gyro scale x1.01, a gyro bias random walk.

  python3 peer_scenario.py --walk {c,x,zigzag,tour,box} --seed N \
      --duration S --out FILE.jsonl [--camera-errors] [--odometry-errors]
"""
import argparse
import heapq
import json
import math
import random
import sys

G = 9.81  # m/s^2, gravity magnitude (world z up, gravity along -z)

# RoboCup humanoid adult-size dimensions (m), keys as in the config's [field].
ADULT = dict(length=14.0, width=9.0, goal_area_length=1.0, goal_area_width=4.0,
             penalty_area_length=3.0, penalty_area_width=6.0,
             penalty_mark_distance=2.1, centre_circle_diameter=3.0,
             goal_width=2.6, border=1.0)


# ----------------------------------------------------------------- field map
def landmark_map(f):
    """The 31 field features (label, x, y), field frame."""
    hl, hw = f["length"] / 2, f["width"] / 2
    gal, gaw = f["goal_area_length"], f["goal_area_width"] / 2
    pal, paw = f["penalty_area_length"], f["penalty_area_width"] / 2
    pm = hl - f["penalty_mark_distance"]
    cr = f["centre_circle_diameter"] / 2
    gw = f["goal_width"] / 2
    m = []
    for sx in (1, -1):
        for sy in (1, -1):
            m.append(("L", sx * hl, sy * hw))            # field corners
            m.append(("L", sx * (hl - gal), sy * gaw))   # goal-area corners
            m.append(("L", sx * (hl - pal), sy * paw))   # penalty-area corners
            m.append(("T", sx * hl, sy * gaw))           # goal-area line / goal line
            m.append(("T", sx * hl, sy * paw))           # penalty-area line / goal line
            m.append(("G", sx * hl, sy * gw))            # goal posts
    for sy in (1, -1):
        m.append(("T", 0.0, sy * hw))                    # halfway line / touchline
        m.append(("X", 0.0, sy * cr))                    # halfway line / centre circle
    m.append(("X", 0.0, 0.0))                            # centre mark
    m.append(("X", pm, 0.0))                             # penalty marks
    m.append(("X", -pm, 0.0))
    assert len(m) == 31
    return m


# ------------------------------------------------------------------- helpers
def wrap(a):
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi


def smooth(u):
    """0..1 cosine ramp, C1 at both ends."""
    if u <= 0:
        return 0.0
    if u >= 1:
        return 1.0
    return 0.5 * (1 - math.cos(math.pi * u))


def matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def mat_t_vec(A, v):  # A^T v
    return [A[0][i] * v[0] + A[1][i] * v[1] + A[2][i] * v[2] for i in range(3)]


def mat_vec(A, v):
    return [A[i][0] * v[0] + A[i][1] * v[1] + A[i][2] * v[2] for i in range(3)]


def rot_zyx(yaw, pitch, roll):
    """R = Rz(yaw) Ry(pitch) Rx(roll): body -> world. Positive pitch: nose down."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


def so3_log(R):
    c = max(-1.0, min(1.0, (R[0][0] + R[1][1] + R[2][2] - 1) / 2))
    th = math.acos(c)
    w = [(R[2][1] - R[1][2]) / 2, (R[0][2] - R[2][0]) / 2, (R[1][0] - R[0][1]) / 2]
    k = th / math.sin(th) if th > 1e-7 else 1.0
    return [k * x for x in w]


# ------------------------------------------------------------ speed profile
class Profile:
    """Distance L covered with cosine speed ramps (ramp time tr) and cruise vmax."""

    def __init__(self, L, vmax, tr):
        self.L = L
        if L < vmax * tr:          # too short to reach vmax
            vmax = L / tr
        self.v, self.tr = vmax, tr
        self.tc = (L - vmax * tr) / vmax if vmax > 0 else 0.0
        self.T = 2 * tr + self.tc

    def s(self, tau):
        v, tr, tc = self.v, self.tr, self.tc
        if tau <= 0:
            return 0.0
        if tau < tr:
            return 0.5 * v * (tau - tr / math.pi * math.sin(math.pi * tau / tr))
        if tau < tr + tc:
            return 0.5 * v * tr + v * (tau - tr)
        if tau < self.T:
            u = self.T - tau
            return self.L - 0.5 * v * (u - tr / math.pi * math.sin(math.pi * u / tr))
        return self.L


# --------------------------------------------------------------------- path
class Line:
    def __init__(self, p0, h, L):
        self.p0, self.h, self.L = p0, h, L

    def at(self, s):
        return (self.p0[0] + s * math.cos(self.h), self.p0[1] + s * math.sin(self.h), self.h)


def _gauss_legendre(n):
    xs, ws = [], []
    for i in range(1, n + 1):
        x = math.cos(math.pi * (i - 0.25) / (n + 0.5))
        for _ in range(100):
            p0, p1 = 1.0, x
            for k in range(2, n + 1):
                p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
            dp = n * (x * p1 - p0) / (x * x - 1)
            dx = p1 / dp
            x -= dx
            if abs(dx) < 1e-16:
                break
        xs.append(x)
        ws.append(2 / ((1 - x * x) * dp * dp))
    return xs, ws


GL_X, GL_W = _gauss_legendre(24)


class Corner:
    """A rounded corner with continuous curvature: heading
    psi(s) = h0 + turn (s/L - sin(2 pi s/L) / (2 pi)), curvature
    turn/L (1 - cos(2 pi s/L)): zero at both ends, peak 2 turn/L."""

    def __init__(self, p0, h0, turn, L):
        self.p0, self.h0, self.turn, self.L = p0, h0, turn, L

    def psi(self, s):
        u = s / self.L
        return self.h0 + self.turn * (u - math.sin(2 * math.pi * u) / (2 * math.pi))

    def at(self, s):
        if s <= 0:
            return (self.p0[0], self.p0[1], self.h0)
        hs = s / 2
        x = y = 0.0
        for xi, wi in zip(GL_X, GL_W):
            ps = self.psi(hs * (xi + 1))
            x += wi * math.cos(ps)
            y += wi * math.sin(ps)
        return (self.p0[0] + hs * x, self.p0[1] + hs * y, self.psi(s))

    @staticmethod
    def tangent_length(turn, L):
        c = Corner((0.0, 0.0), 0.0, turn, L)
        x, y, _ = c.at(L)
        tl = x / (1 + math.cos(turn))
        assert abs(y - tl * math.sin(turn)) < 1e-9 * max(1.0, L)
        return tl


class Run:
    """Walking along primitives from standstill to standstill."""

    def __init__(self, prims, speed, ramp):
        self.prims = [p for p in prims if p.L > 1e-12]
        self.cum = []
        acc = 0.0
        for p in self.prims:
            self.cum.append(acc)
            acc += p.L
        self.prof = Profile(acc, speed, ramp)
        self.T = self.prof.T

    def at(self, tau):
        s = self.prof.s(tau)
        i = len(self.prims) - 1
        while i > 0 and self.cum[i] > s:
            i -= 1
        p = self.prims[i]
        return p.at(min(max(s - self.cum[i], 0.0), p.L))


class Turn:
    def __init__(self, pos, h0, dh, rate, ramp):
        self.pos, self.h0, self.dh = pos, h0, dh
        self.prof = Profile(abs(dh), rate, ramp)
        self.T = self.prof.T

    def at(self, tau):
        return (self.pos[0], self.pos[1], self.h0 + math.copysign(self.prof.s(tau), self.dh))


class Stand:
    def __init__(self, pose, T):
        self.pose, self.T = pose, T

    def at(self, tau):
        return self.pose


def route_points(walk):
    """(points, closed) of one lap."""
    if walk == "c":
        return [(5.6, 2.0), (1.75, 2.0), (1.75, -2.0), (5.6, -2.0)], False
    if walk == "x":
        return [(1.5, 2.0), (5.8, -2.0), (5.8, 2.0), (1.5, -2.0)], True
    if walk == "zigzag":
        return [(0.8, -1.8), (2.4, 1.8), (4.0, -1.8), (5.6, 1.8)], False
    if walk == "tour":
        return [(0.0, -3.6), (5.6, -3.6), (5.6, 3.6), (-5.6, 3.6), (-5.6, -3.6)], True
    if walk == "box":
        return [(4.0, 0.0), (4.0, -3.0), (7.0, -3.0), (7.0, 3.0), (4.0, 3.0)], True
    raise ValueError(walk)


class Route:
    """The nominal planar pose (x, y, heading) of the walk as a function of time."""

    def __init__(self, walk, duration, speed, radius, turn_rate, stand_s,
                 ramp=1.0, turn_ramp=0.4, sharp_deg=135.0):
        pts, closed = route_points(walk)
        if closed:
            lap = pts[1:] + [pts[0]]
        else:
            lap = pts[-2::-1] + pts[1:]          # there and back
        lap_len = sum(math.dist(a, b) for a, b in zip([pts[-1] if closed else pts[0]] + lap, lap))
        n = int(duration * speed / max(lap_len, 1e-9)) + 3
        poly = [pts[0]] + (pts[1:] if not closed else pts[1:] + [pts[0]])
        if not closed:
            poly = list(pts)
        for _ in range(n):
            poly += lap
        # drop repeated points
        P = [poly[0]]
        for q in poly[1:]:
            if math.dist(q, P[-1]) > 1e-9:
                P.append(q)
        h_start = math.atan2(P[1][1] - P[0][1], P[1][0] - P[0][0])
        self.phases = [Stand((P[0][0], P[0][1], h_start), stand_s)]
        prims, cur = [], P[0]
        sharp = math.radians(sharp_deg)
        for i in range(1, len(P) - 1):
            a, b, c = P[i - 1], P[i], P[i + 1]
            hin = math.atan2(b[1] - a[1], b[0] - a[0])
            hout = math.atan2(c[1] - b[1], c[0] - b[0])
            turn = wrap(hout - hin)
            if abs(turn) < 1e-9:
                continue
            if abs(turn) <= sharp:
                Lc = 1.2 * radius * abs(turn)       # mean radius 1.2 r, least 0.6 r
                tl = Corner.tangent_length(turn, Lc)
                t1 = (b[0] - tl * math.cos(hin), b[1] - tl * math.sin(hin))
                assert math.dist(cur, b) >= tl - 1e-9, "corner too close for the curve"
                prims.append(Line(cur, hin, math.dist(cur, t1)))
                prims.append(Corner(t1, hin, turn, Lc))
                cur = (b[0] + tl * math.cos(hout), b[1] + tl * math.sin(hout))
                assert math.dist(cur, c) >= tl - 1e-9, "corner too close for the curve"
            else:
                prims.append(Line(cur, hin, math.dist(cur, b)))
                self.phases.append(Run(prims, speed, ramp))
                self.phases.append(Turn(b, hin, turn, turn_rate, turn_ramp))
                prims, cur = [], b
        a, b = P[-2], P[-1]
        prims.append(Line(cur, math.atan2(b[1] - a[1], b[0] - a[0]), math.dist(cur, b)))
        self.phases.append(Run(prims, speed, ramp))
        self.starts = []
        t = 0.0
        for ph in self.phases:
            self.starts.append(t)
            t += ph.T
        self.end = t
        assert self.end > duration + 2, "route too short"
        self._i = 0
        # continuous (unwrapped) heading across phases
        self.offsets = [0.0]
        for k in range(1, len(self.phases)):
            prev = self.phases[k - 1].at(self.phases[k - 1].T)[2] + self.offsets[k - 1]
            now = self.phases[k].at(0.0)[2]
            self.offsets.append(2 * math.pi * round((prev - now) / (2 * math.pi)))

    def at(self, t):
        i = self._i
        while i + 1 < len(self.starts) and t >= self.starts[i + 1]:
            i += 1
        while i > 0 and t < self.starts[i]:
            i -= 1
        self._i = i
        x, y, h = self.phases[i].at(t - self.starts[i])
        return x, y, h + self.offsets[i]


# --------------------------------------------------------------------- body
class Walker:
    """True 3-D body (torso/IMU) pose and the feet in the world."""

    def __init__(self, route, p, rng_slip, slip_std):
        self.route, self.p = route, p
        self.tg0 = p["stand_s"]          # gait starts
        Tc = p["stride"]                 # two steps
        T = Tc / 2
        ds = p["double_support"] * T     # double support per step
        self.Tc = Tc
        # foot 0 = left (+y), 1 = right (-y); the right foot steps first.
        x0, y0, h0 = route.at(0.0)
        w = p["foot_width"] / 2
        self.stances = {0: [], 1: []}    # (t_land, t_lift, x, y, slipx, slipy)
        for fid, side in ((0, 1.0), (1, -1.0)):
            self.stances[fid].append([-1e9, None, x0 - side * w * math.sin(h0), y0 + side * w * math.cos(h0), 0.0, 0.0])
        tend = route.end
        k = 0
        while True:
            base = self.tg0 + k * Tc
            if base > tend:
                break
            for fid, side, lift_off in ((1, -1.0, ds / 2), (0, 1.0, T + ds / 2)):
                t_lift = base + lift_off
                t_land = t_lift + T - ds
                self.stances[fid][-1][1] = t_lift
                xn, yn, hn = route.at(t_land + (T + ds) / 2)   # mid-stance
                sx = rng_slip.gauss(0, slip_std)
                sy = rng_slip.gauss(0, slip_std)
                self.stances[fid].append([t_land, None, xn - side * w * math.sin(hn), yn + side * w * math.cos(hn), sx, sy])
            k += 1
        for fid in (0, 1):
            self.stances[fid][-1][1] = 1e9
        self._idx = {0: 0, 1: 0}

    def envelope(self, t):
        return smooth((t - self.tg0) / self.p["gait_ramp_s"])

    def body(self, t):
        """(position [3], R body->world, nominal heading, bob)."""
        p = self.p
        x, y, hn = self.route.at(t)
        a = self.envelope(t)
        ph = t - self.tg0
        w1 = 2 * math.pi / self.Tc
        # lateral sway at stride frequency: over the left foot in its single support
        # (left single support centred on ph = Tc/4, right on 3 Tc/4)
        lat = a * p["sway"] * math.sin(w1 * ph)
        bob = a * p["bob"] * math.cos(2 * w1 * (ph - 0.25 * self.Tc))   # high at mid-stance
        yaw = hn + a * p["yaw_osc"] * math.sin(w1 * (ph - 0.25 * self.Tc))
        roll = a * p["roll_osc"] * math.sin(w1 * ph)
        pitch = a * p["pitch_osc"] * math.sin(2 * w1 * (ph - 0.25 * self.Tc))
        pos = [x - lat * math.sin(hn), y + lat * math.cos(hn), p["height"] + bob]
        return pos, rot_zyx(yaw, pitch, roll), yaw, (roll, pitch, bob)

    def contact(self, fid, t):
        st = self.stance_at(fid, t)
        return st is not None

    def stance_at(self, fid, t):
        lst = self.stances[fid]
        i = self._idx[fid]
        while i + 1 < len(lst) and t >= lst[i + 1][0]:
            i += 1
        while i > 0 and t < lst[i][0]:
            i -= 1
        self._idx[fid] = i
        return i

    def foot(self, fid, t):
        """(world position of the foot contact point, in contact?)."""
        lst = self.stances[fid]
        i = self.stance_at(fid, t)
        tl, tf, fx, fy, sx, sy = lst[i]
        if t < tf:   # stance (possibly slipping: the truth slides)
            u = smooth((t - max(tl, 0.0)) / (tf - max(tl, 0.0))) if tl > -1e8 else 0.0
            return [fx + u * sx, fy + u * sy, 0.0], True
        # swing towards the next stance
        nl, _, nx, ny, _, _ = lst[i + 1]
        u = (t - tf) / (nl - tf)
        s = smooth(u)
        x0, y0 = fx + sx, fy + sy
        return [x0 + s * (nx - x0), y0 + s * (ny - y0), self.p["lift"] * math.sin(math.pi * u)], False


# ------------------------------------------------------------------- writer
def fnum(v, nd=7):
    r = round(v, nd)
    if r == 0.0:
        r = 0.0
    return r


def dumps(obj):
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


def simulate(args):
    seed = args.seed
    rng_imu = random.Random(seed * 7919 + 1)
    rng_kin = random.Random(seed * 7919 + 2)
    rng_cam = random.Random(seed * 7919 + 3)
    rng_slip = random.Random(seed * 7919 + 4)
    rng_bias = random.Random(seed * 7919 + 5)
    cam_err, odo_err = args.camera_errors, args.odometry_errors
    noiseless = args.noiseless

    P = dict(stand_s=1.0, stride=2 * args.step_period, double_support=0.2, foot_width=0.20,
             height=0.78, sway=0.03, bob=0.005, yaw_osc=math.radians(1.5),
             roll_osc=math.radians(2.0), pitch_osc=math.radians(1.0), lift=0.04,
             gait_ramp_s=1.0)
    if noiseless and args.no_gait_osc:
        for k in ("sway", "bob", "yaw_osc", "roll_osc", "pitch_osc"):
            P[k] = 0.0
    route = Route(args.walk, args.duration, args.speed, 0.5, 0.5, P["stand_s"])
    slip_std = 0.007 if odo_err else 0.0   # per axis: ~1 cm per step
    walker = Walker(route, P, rng_slip, slip_std)
    lmap = landmark_map(ADULT)

    # --- sensor error parameters
    gyro_sigma = 0.0 if noiseless else 0.005
    acc_sigma = 0.0 if noiseless else 0.05
    kin_sigma = 0.0 if noiseless else 0.002
    gyro_bias = [0.0, 0.0, 0.0] if noiseless else [rng_bias.gauss(0, 0.001) for _ in range(3)]
    gyro_scale = 1.01 if odo_err else 1.0
    leg_scale = 1.02 if odo_err else 1.0
    # rate random walk on z: 0.3 deg/s per sqrt(hour)
    brw = math.radians(0.3) / 60.0 if odo_err else 0.0   # rad/s per sqrt(s)

    dt = 1.0 / 500
    nimu = int(round(args.duration * 500))
    h = 5e-4
    out = []   # (t, order, seq, line)
    seq = 0
    x0, y0, yaw0 = walker.body(0.0)[0][0], walker.body(0.0)[0][1], walker.body(0.0)[2]
    header = {"type": "header", "format": "claploc-scenario", "version": 1,
              "field": ({"preset": "adult-size", **ADULT} if args.field_object else "adult-size"),
              "initial_pose": {"x": fnum(x0, 9), "y": fnum(y0, 9), "theta": fnum(wrap(yaw0), 9)},
              "description": "peer_scenario walk=%s seed=%d duration=%g camera_errors=%s odometry_errors=%s%s"
                             % (args.walk, seed, args.duration, cam_err, odo_err,
                                " noiseless" if noiseless else "")}
    selftest = [] if args.selftest else None
    bz = 0.0
    for k in range(nimu + 1):
        t = k / 500
        pm, Rm, _, _ = walker.body(t - h)
        p0, R0, yaw, _ = walker.body(t)
        pp, Rp, _, _ = walker.body(t + h)
        acc_w = [(pp[i] - 2 * p0[i] + pm[i]) / (h * h) for i in range(3)]
        acc_w[2] += G
        f_b = mat_t_vec(R0, acc_w)
        w_b = [v / (2 * h) for v in so3_log(matmul([list(r) for r in zip(*Rm)], Rp))]
        if selftest is not None:
            selftest.append((t, p0, R0, w_b, f_b))
        if k > 0:
            bz += rng_bias.gauss(0, brw * math.sqrt(dt))
        gyro = [gyro_scale * w_b[i] + gyro_bias[i] + (bz if i == 2 else 0.0)
                + (rng_imu.gauss(0, gyro_sigma) if gyro_sigma else 0.0) for i in range(3)]
        accel = [f_b[i] + (rng_imu.gauss(0, acc_sigma) if acc_sigma else 0.0) for i in range(3)]
        out.append((t, 0, seq, dumps({"type": "imu", "t": t, "gyro": [fnum(v, 8) for v in gyro],
                                      "accel": [fnum(v, 7) for v in accel]})))
        seq += 1
        feet = []
        for fid in (0, 1):
            fw, con = walker.foot(fid, t)
            rel = mat_t_vec(R0, [fw[i] - p0[i] for i in range(3)])
            pos = [leg_scale * rel[i] + (rng_kin.gauss(0, kin_sigma) if kin_sigma else 0.0) for i in range(3)]
            d = {"id": fid, "contact": con, "pos": [fnum(v, 7) for v in pos]}
            if args.kin_cov:
                d["cov"] = [max(kin_sigma, 1e-4) ** 2] * 3
            feet.append(d)
        out.append((t, 1, seq, dumps({"type": "kinematics", "t": t, "feet": feet})))
        seq += 1
        if k % 5 == 0:
            out.append((t, 2, seq, dumps({"type": "truth", "t": t, "x": fnum(p0[0], 7),
                                          "y": fnum(p0[1], 7), "theta": fnum(wrap(yaw), 7)})))
            seq += 1

    # --- camera
    fov = math.radians(110.0) / 2
    rmax, rmin = 7.0, 0.3
    cam_h = 1.2
    gm_tau, gm_share = 0.3, 0.02
    gm_state = {}   # id -> (t_last, ex, ey) normalised
    nframes = int(args.duration * args.camera_hz)
    stamps = []
    for j in range(nframes + 1):
        te = j / args.camera_hz + (rng_cam.uniform(0.0, 0.001) if not noiseless else 0.0)
        if te > args.duration:
            break
        pb, Rb, yaw, (roll, pitch, bob) = walker.body(te)
        cy, sy = math.cos(yaw), math.sin(yaw)
        obs = []
        if cam_err:
            # true camera: on the tilted torso, 1.2 m nominal height; the vision
            # believes it level at exactly cam_h above the body's ground point.
            cam = [pb[i] + Rb[i][2] * (cam_h - P["height"]) for i in range(3)]
            Rc = Rb
        for lid, (lab, lx, ly) in enumerate(lmap):
            dx, dy = lx - pb[0], ly - pb[1]
            bx, by = cy * dx + sy * dy, -sy * dx + cy * dy   # true, body ground plane
            r = math.hypot(bx, by)
            if r < rmin or r > rmax or abs(math.atan2(by, bx)) > fov:
                continue
            if not noiseless and rng_cam.random() > 0.9:
                continue
            if cam_err:
                d = [lx - cam[0], ly - cam[1], -cam[2]]
                dc = mat_t_vec(Rc, d)                      # ray in the camera (torso) frame
                # believed level camera with the body's yaw: ray in yaw frame = dc
                if dc[2] >= -1e-6:
                    continue
                sc = cam_h / -dc[2]
                bx, by = dc[0] * sc, dc[1] * sc
                # correlated (Gauss-Markov) error per feature id
                tl_, ex, ey = gm_state.get(lid, (-1e9, rng_cam.gauss(0, 1), rng_cam.gauss(0, 1)))
                phi = math.exp(-(te - tl_) / gm_tau)
                q = math.sqrt(max(0.0, 1 - phi * phi))
                ex = phi * ex + q * rng_cam.gauss(0, 1)
                ey = phi * ey + q * rng_cam.gauss(0, 1)
                gm_state[lid] = (te, ex, ey)
                bx += gm_share * r * ex
                by += gm_share * r * ey
            if not noiseless:
                sg = 0.03 + 0.04 * r
                bx += rng_cam.gauss(0, sg)
                by += rng_cam.gauss(0, sg)
            obs.append([lab, bx, by, True])
        if not noiseless:
            nf = poisson(rng_cam, 0.11 * len(obs) + 0.03)
            for _ in range(nf):
                rr = rng_cam.uniform(0.5, rmax)
                bb = rng_cam.uniform(-fov, fov)
                lab = rng_cam.choices("LTXG", weights=(0.35, 0.25, 0.25, 0.15))[0]
                obs.append([lab, rr * math.cos(bb), rr * math.sin(bb), False])
        if cam_err:
            ca, sa = math.cos(math.radians(1.0)), math.sin(math.radians(1.0))
            for o in obs:
                x, y = 1.03 * o[1], 1.03 * o[2]
                o[1], o[2] = ca * x - sa * y, sa * x + ca * y
        obs.sort(key=lambda o: o[1] * o[1] + o[2] * o[2])
        obs = obs[:7]
        rng_cam.shuffle(obs)
        ol = []
        for lab, x, y, real in obs:
            d = {"label": lab, "x": fnum(x, 6), "y": fnum(y, 6)}
            if args.confidence:
                d["confidence"] = fnum(rng_cam.uniform(0.6, 1.0) if real else rng_cam.uniform(0.2, 0.8), 3)
            ol.append(d)
        ts = te + 0.040 + rng_cam.uniform(0.0, 0.010) if cam_err else te
        ts = round(ts, 6)
        if stamps and ts <= stamps[-1]:
            ts = stamps[-1] + 1e-6
        stamps.append(ts)
        out.append((ts, 3, seq, dumps({"type": "landmarks", "t": ts, "observations": ol})))
        seq += 1

    out.sort(key=lambda r: (r[0], r[1], r[2]))
    with open(args.out, "w") as fh:
        fh.write(dumps(header) + "\n")
        for r in out:
            fh.write(r[3] + "\n")
    if selftest is not None:
        run_selftest(selftest, walker)
    return len(out) + 1


def poisson(rng, lam):
    L, k, p = math.exp(-lam), 0, 1.0
    while True:
        p *= rng.random()
        if p <= L:
            return k
        k += 1


def expm_so3(w):
    th = math.sqrt(sum(x * x for x in w))
    K = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    K2 = matmul(K, K)
    if th < 1e-9:
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(th) / th, (1 - math.cos(th)) / (th * th)
    return [[(1.0 if i == j else 0.0) + a * K[i][j] + b * K2[i][j] for j in range(3)] for i in range(3)]


def run_selftest(samples, walker):
    """Integrate the noiseless IMU from the true state; compare with the truth.
    Also check that stance feet stay fixed in the world (no-slip case)."""
    t0, p, R, _, _ = samples[0]
    # initial velocity from the truth (zero: the robot stands at t = 0)
    v = [0.0, 0.0, 0.0]
    p = list(p)
    worst_p, worst_yaw = 0.0, 0.0
    for k in range(len(samples) - 1):
        t, _, _, w0, f0 = samples[k]
        t1, pt, Rt, w1, f1 = samples[k + 1]
        dt = t1 - t
        wm = [(w0[i] + w1[i]) / 2 for i in range(3)]
        Rmid = matmul(R, expm_so3([x * dt / 2 for x in wm]))
        R1 = matmul(R, expm_so3([x * dt for x in wm]))
        a0 = mat_vec(R, f0)
        a1 = mat_vec(R1, f1)
        a0[2] -= G
        a1[2] -= G
        for i in range(3):
            p[i] += v[i] * dt + (2 * a0[i] + a1[i]) / 6 * dt * dt
            v[i] += (a0[i] + a1[i]) / 2 * dt
        R = R1
        e = math.hypot(p[0] - pt[0], p[1] - pt[1])
        eyaw = abs(wrap(math.atan2(R[1][0], R[0][0]) - math.atan2(Rt[1][0], Rt[0][0])))
        worst_p, worst_yaw = max(worst_p, e), max(worst_yaw, eyaw)
        if k % 250 == 0 or k == len(samples) - 2:
            print("selftest t=%7.2f  dead-reckoning pos err %.2e m  yaw err %.2e rad" % (t1, e, eyaw),
                  file=sys.stderr)
    # stance feet fixed
    worst_f = 0.0
    for fid in (0, 1):
        prev = None
        for t, _, _, _, _ in samples[::5]:
            fw, con = walker.foot(fid, t)
            if con and prev is not None and prev[1]:
                worst_f = max(worst_f, math.dist(fw, prev[0]))
            prev = (fw, con)
    print("selftest worst pos err %.3e m, yaw err %.3e rad, stance foot motion per 10 ms %.3e m"
          % (worst_p, worst_yaw, worst_f), file=sys.stderr)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walk", choices=["c", "x", "zigzag", "tour", "box"], default="c")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--camera-errors", action="store_true")
    ap.add_argument("--odometry-errors", action="store_true")
    ap.add_argument("--speed", type=float, default=0.38, help="walking speed, m/s")
    ap.add_argument("--step-period", type=float, default=0.5, help="s per step")
    ap.add_argument("--camera-hz", type=float, default=30.0)
    ap.add_argument("--confidence", action="store_true", help="write detection confidences")
    ap.add_argument("--kin-cov", action="store_true", help="write foot position variances")
    ap.add_argument("--field-object", action="store_true",
                    help="write the field as an object: preset adult-size plus every dimension used here")
    ap.add_argument("--noiseless", action="store_true", help="no noise, bias, misses or false detections")
    ap.add_argument("--no-gait-osc", action="store_true", help="with --noiseless: no sway/bob/yaw/roll/pitch")
    ap.add_argument("--selftest", action="store_true", help="dead-reckon the noiseless IMU against the truth")
    a = ap.parse_args(argv)
    if a.duration <= 0:
        ap.error("--duration must be positive")
    n = simulate(a)
    print("%s: %d lines" % (a.out, n), file=sys.stderr)


if __name__ == "__main__":
    main()

//! The torso's tilt in a monocular ground projection: the body's tilt from
//! its orientation ([`tilt_of`]), the correction of a detection
//! ([`undo_tilt`]), and the tilt of the recent odometry samples at a
//! frame's exposure ([`TiltHistory`]).

/// Samples kept (1 s at 500 Hz): the longest a frame may arrive after its
/// exposure and still find its tilt.
const HISTORY: usize = 512;

/// Farthest an odometry sample may be from a frame's exposure for its tilt
/// to be taken, s (five samples at 500 Hz).
pub const TILT_MAX_GAP_S: f64 = 0.01;

/// The body's tilt from its orientation quaternion `(w, x, y, z)` (body
/// to odometry frame) and its heading `yaw` there: the horizontal part of
/// the body's up axis, in the body's heading frame (x forward, y left).
/// Leaning forward gives `+x`, leaning left `+y`; upright gives zero. A
/// quaternion that is not unit is normalised; one that is zero or not
/// finite (a source without attitude) gives zero, as does a yaw that is
/// not finite.
pub fn tilt_of(q: [f64; 4], yaw: f64) -> [f64; 2] {
    let [w, x, y, z] = q;
    let n2 = w * w + x * x + y * y + z * z;
    if !(n2.is_finite() && n2 > 1e-12 && yaw.is_finite()) {
        return [0.0; 2];
    }
    let k = 2.0 / n2;
    let up = [k * (x * z + w * y), k * (y * z - w * x)];
    let (s, c) = yaw.sin_cos();
    [c * up[0] + s * up[1], -s * up[0] + c * up[1]]
}

/// A detection `m` (body frame) with the torso's tilt taken out of its
/// ground projection: a monocular detector that puts the pixel's ray on
/// the ground as if the camera were level at height `1 / kappa` reads a
/// point at range `r` as `r' = r / (1 - kappa r t)` where `t` is the tilt
/// towards the point ([`tilt_of`] along `m`'s direction), so the point is
/// `m / (1 + kappa r' t)`, up to the `t / kappa` the whole frame moves by
/// (a translation the fix takes up) and the tilt across the point's
/// bearing: against the simulator's projection at 0.75 m, 2 degrees of
/// roll or pitch leave at most about a centimetre out to 7 m. `kappa = 0`
/// (stereo depth, or a detector that projects with the attitude) is the
/// identity. Rays that the correction would send past the horizon are
/// left as they are.
pub fn undo_tilt(m: [f64; 2], kappa: f64, tilt: [f64; 2]) -> [f64; 2] {
    let r = m[0].hypot(m[1]);
    if kappa == 0.0 || r == 0.0 {
        return m;
    }
    let t = (tilt[0] * m[0] + tilt[1] * m[1]) / r;
    let d = 1.0 + kappa * r * t;
    if !(d >= 0.5 && d.is_finite()) {
        return m;
    }
    [m[0] / d, m[1] / d]
}

/// The body's tilt ([`tilt_of`]) of the newest [`HISTORY`] odometry
/// samples (pushed in time order, as an odometry history accepts them),
/// for the frames' exposure times. It allocates only in [`Self::new`].
#[derive(Debug, Clone)]
pub struct TiltHistory {
    samples: Box<[(f64, [f64; 2]); HISTORY]>,
    next: usize,
    len: usize,
}

impl Default for TiltHistory {
    fn default() -> Self {
        Self::new()
    }
}

impl TiltHistory {
    /// Samples kept.
    pub const CAPACITY: usize = HISTORY;

    /// An empty history.
    pub fn new() -> Self {
        Self {
            samples: Box::new([(0.0, [0.0; 2]); HISTORY]),
            next: 0,
            len: 0,
        }
    }

    /// Appends the tilt at `t`, the odometry history's newest time (a
    /// sample at the newest time replaces it, as there).
    pub fn push(&mut self, t: f64, tilt: [f64; 2]) {
        if self.len > 0 && self.get(self.len - 1).0 == t {
            let last = (self.next + HISTORY - 1) % HISTORY;
            self.samples[last] = (t, tilt);
            return;
        }
        self.samples[self.next] = (t, tilt);
        self.next = (self.next + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
    }

    /// Forgets every sample (the odometry restarted its frame).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The sample `i`, oldest first.
    fn get(&self, i: usize) -> (f64, [f64; 2]) {
        self.samples[(self.next + HISTORY - self.len + i) % HISTORY]
    }

    /// The tilt of the sample nearest `t`; none without a sample within
    /// [`TILT_MAX_GAP_S`] of it (the odometry stopped, or the exposure is
    /// outside the history).
    pub fn at(&self, t: f64) -> [f64; 2] {
        if self.len == 0 {
            return [0.0; 2];
        }
        let (mut lo, mut hi) = (0, self.len - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.get(mid).0 < t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let (tb, b) = self.get(lo);
        let (tn, nearest) = match lo.checked_sub(1).map(|i| self.get(i)) {
            Some((ta, a)) if (t - ta).abs() < (tb - t).abs() => (ta, a),
            _ => (tb, b),
        };
        if (tn - t).abs() <= TILT_MAX_GAP_S {
            nearest
        } else {
            [0.0; 2]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tilt_is_the_nearest_sample_and_none_far_from_every_sample() {
        let mut h = TiltHistory::new();
        assert_eq!(h.at(1.0), [0.0; 2]);
        // more samples than the ring holds: the newest HISTORY stay
        for k in 0..(HISTORY + 100) {
            h.push(k as f64 * 0.002, [k as f64, 0.0]);
        }
        let last = (HISTORY + 99) as f64;
        assert_eq!(h.at(last * 0.002), [last, 0.0]);
        assert_eq!(h.at(last * 0.002 - 0.0011), [last - 1.0, 0.0]);
        // a sample at the newest time replaces it
        h.push(last * 0.002, [-1.0, 0.0]);
        assert_eq!(h.at(last * 0.002), [-1.0, 0.0]);
        // beyond the ends by more than TILT_MAX_GAP_S: none
        assert_eq!(h.at(last * 0.002 + 0.5), [0.0; 2]);
        assert_eq!(h.at(0.0), [0.0; 2]);
        assert_eq!(h.at(100.0 * 0.002), [100.0, 0.0]);
    }
}

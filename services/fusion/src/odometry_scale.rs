//! The odometry's distance scale and heading drift, learned online from the
//! local estimates.
//!
//! A walking robot's leg odometry over-reads or under-reads distance by a
//! few percent: the stance foot slides back on turf, the link lengths and
//! joint offsets of the kinematic model are off (docs/simulator-effects.md).
//! Its heading drifts with the gyro's yaw bias, which the IMU filter cannot
//! observe (gravity says nothing about yaw) and which wanders while the robot
//! walks, fastest after foot impacts. Between two fixes the particle filter
//! follows the odometry, so a scale error is a velocity error and a drift a
//! turn rate error that every fix has to pull back, and the pose lags behind
//! the truth by that rate times the filter's time constant.
//!
//! The local estimates see the robot's true motion: they are made from one
//! camera frame each, independently of the odometry. Every
//! `odometry_scale_window_s` the motion between the last two confirmed
//! estimates (in the body frame of the first) is compared with the raw
//! odometry's over the same span:
//!
//! * **Scale:** the least-squares `s = (d_fix . d_odo) / |d_odo|^2`. A
//!   scalar Kalman filter keeps the scale: prior 1 with std
//!   `odometry_scale_prior`, a random walk of `odometry_scale_walk` per
//!   sqrt(s) (the turf and the robot's gait change), and each observation's
//!   variance from the estimates' own position variance and the fusion's
//!   time diffusion (`noise_trans_per_sqrt_s`) over the span, divided by the
//!   distance squared. So it learns quickly from good fixes on a long walk
//!   and barely at all where the odometry's error is a random walk of its
//!   own (the paper's box simulation). The odometry's own diffusion adds to
//!   `|d_odo|^2` on average and would bias the scale low (errors in the
//!   variable); its expected share is taken off the denominator. A span
//!   counts only when it walked at least [`MIN_DISTANCE_M`] and twice that
//!   diffusion's std; the scale stays within [`MAX_DEVIATION`] of 1.
//! * **Drift:** every estimate's heading offset against the raw odometry
//!   (`theta_fix - theta_odo`) is averaged over the span; the change of
//!   that mean from the last span's, over the time between the two means,
//!   is a drift observation (rad/s; the odometry turns that much faster).
//!   A second scalar Kalman filter: prior 0 with std
//!   `odometry_drift_prior`, a random walk of `odometry_drift_walk` per
//!   sqrt(s) (the gyro's bias walk), each observation's variance from the
//!   two means' variances (each estimate's heading variance, floored at
//!   `meas_heading_floor`, over the count squared) and the fusion's heading
//!   diffusion (`noise_rot_per_sqrt_s`) between them, divided by the time
//!   squared. Averaging every estimate instead of differencing two makes an
//!   observation several times more precise (docs/algorithm.md). An estimate more
//!   than [`INNOVATION_GATE`] stds from where the last mean and the drift
//!   put it does not enter the mean; after a span of only such estimates
//!   (the odometry's heading jumped) the next span starts a new reference.
//!   Standing spans count (a gyro drifts
//!   standing too); the drift stays within [`MAX_DRIFT`].
//!
//! Both count only estimates with at least `support_reference`
//! hypotheses, and each observation only within [`INNOVATION_GATE`] stds of
//! the current value. The span restarts after every reset, fall and
//! odometry restart (the estimates before them are of another pose track),
//! so a wrong pose does not teach a wrong scale or drift.
//!
//! [`OdometryScale::correct`] integrates the raw odometry's increments with
//! their translation scaled and the drift times their duration taken off
//! their turn; the particle filter predicts with that. Pure and
//! deterministic; nothing allocates.

use crate::Measurement;
use claploc_geometry::frame::{FieldPose, Motion, OdometryPose};
use claploc_geometry::{Pose, angle_diff};
use rt_config::FusionConfig;

/// The shortest odometry distance (m) of a span that teaches the scale.
pub const MIN_DISTANCE_M: f64 = 0.2;
/// An observation farther than this many stds from the current scale
/// (current and observation variance) is not taken.
pub const INNOVATION_GATE: f64 = 3.0;
/// The learned scale stays within 1 +- this.
pub const MAX_DEVIATION: f64 = 0.2;
/// The learned heading drift stays within +- this, rad/s (3 deg/s: beyond
/// any MEMS gyro's bias after its start).
pub const MAX_DRIFT: f64 = 0.05;

/// The start of the current span: a confirmed estimate and the raw
/// odometry at it.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    t: f64,
    fix: FieldPose,
    odometry: OdometryPose,
}

/// The heading offset between the estimates and the raw odometry over one
/// span, for the drift: every estimate's `theta_fix - theta_odo` (unwrapped
/// around the span's first), its time and heading variance, summed.
#[derive(Debug, Clone, Copy, Default)]
struct HeadingWindow {
    first: f64,
    sum: f64,
    sum_t: f64,
    sum_var: f64,
    n: u32,
}

impl HeadingWindow {
    fn add(&mut self, t: f64, offset: f64, var: f64) {
        if self.n == 0 {
            self.first = offset;
        }
        self.sum += angle_diff(offset, self.first);
        self.sum_t += t;
        self.sum_var += var;
        self.n += 1;
    }

    /// The mean offset, the mean time, and the mean's variance.
    fn mean(&self) -> Option<(f64, f64, f64)> {
        (self.n > 0).then(|| {
            let n = f64::from(self.n);
            (
                self.first + self.sum / n,
                self.sum_t / n,
                self.sum_var / (n * n),
            )
        })
    }
}

/// One learned quantity: a scalar Kalman filter with a random walk.
#[derive(Debug, Clone, Copy)]
struct Learned {
    enabled: bool,
    value: f64,
    var: f64,
    /// Its random walk, per sqrt(s).
    walk: f64,
    /// Where it stays.
    bounds: (f64, f64),
    learned: u64,
    rejected: u64,
}

impl Learned {
    fn new(enabled: bool, value: f64, prior: f64, walk: f64, bounds: (f64, f64)) -> Self {
        Self {
            enabled,
            value,
            var: prior * prior,
            walk,
            bounds,
            learned: 0,
            rejected: 0,
        }
    }

    /// An observation of variance `r` after a span of `dt` s.
    fn observe(&mut self, observed: f64, r: f64, dt: f64) {
        // it walks between two spans
        self.var += self.walk * self.walk * dt;
        let innovation = observed - self.value;
        let s = self.var + r;
        if !innovation.is_finite()
            || !s.is_finite()
            || innovation * innovation > INNOVATION_GATE * INNOVATION_GATE * s
        {
            self.rejected += 1;
            return;
        }
        let k = self.var / s;
        self.value = (self.value + k * innovation).clamp(self.bounds.0, self.bounds.1);
        self.var *= 1.0 - k;
        self.learned += 1;
    }
}

/// The learned distance scale and heading drift, and the corrected odometry.
#[derive(Debug, Clone)]
pub struct OdometryScale {
    window_s: f64,
    diffusion: f64,
    rot_diffusion: f64,
    pos_floor: f64,
    heading_floor: f64,
    support_reference: f64,
    scale: Learned,
    drift: Learned,
    anchor: Option<Anchor>,
    /// The drift's estimates of the current span and the mean of the last.
    window: HeadingWindow,
    last_window: Option<(f64, f64, f64)>,
    /// Estimates kept out of a span's mean by the gate of [`Self::fix`].
    refused_headings: u64,
    /// The time and raw odometry pose of the last sample and the corrected
    /// pose at it.
    last: Option<(f64, OdometryPose, OdometryPose)>,
}

impl OdometryScale {
    /// Scale 1, drift 0, nothing learned yet.
    pub fn new(cfg: &FusionConfig) -> Self {
        Self {
            window_s: cfg.odometry_scale_window_s,
            diffusion: cfg.noise_trans_per_sqrt_s,
            rot_diffusion: cfg.noise_rot_per_sqrt_s,
            pos_floor: cfg.meas_pos_floor,
            heading_floor: cfg.meas_heading_floor,
            support_reference: cfg.support_reference,
            scale: Learned::new(
                cfg.odometry_scale_learning,
                1.0,
                cfg.odometry_scale_prior,
                cfg.odometry_scale_walk,
                (1.0 - MAX_DEVIATION, 1.0 + MAX_DEVIATION),
            ),
            drift: Learned::new(
                cfg.odometry_drift_learning,
                0.0,
                cfg.odometry_drift_prior,
                cfg.odometry_drift_walk,
                (-MAX_DRIFT, MAX_DRIFT),
            ),
            anchor: None,
            window: HeadingWindow::default(),
            last_window: None,
            refused_headings: 0,
            last: None,
        }
    }

    /// The scale applied to the odometry's translation now.
    pub fn scale(&self) -> f64 {
        self.scale.value
    }

    /// Its std.
    pub fn std(&self) -> f64 {
        self.scale.var.sqrt()
    }

    /// Spans the scale learned from and spans rejected (by the innovation gate).
    pub fn counts(&self) -> (u64, u64) {
        (self.scale.learned, self.scale.rejected)
    }

    /// The heading drift taken off the odometry's turn now, rad/s (the
    /// odometry turns this much faster than the robot).
    pub fn drift(&self) -> f64 {
        self.drift.value
    }

    /// Its std, rad/s.
    pub fn drift_std(&self) -> f64 {
        self.drift.var.sqrt()
    }

    /// Spans the drift learned from and spans rejected (by the innovation
    /// gate).
    pub fn drift_counts(&self) -> (u64, u64) {
        (self.drift.learned, self.drift.rejected)
    }

    /// Estimates kept out of the drift's span means (farther than
    /// [`INNOVATION_GATE`] stds from where the last mean and the drift put
    /// them).
    pub fn refused_headings(&self) -> u64 {
        self.refused_headings
    }

    /// The corrected odometry pose of the last [`Self::correct`], if any.
    pub fn last_corrected(&self) -> Option<OdometryPose> {
        self.last.map(|(_, _, corrected)| corrected)
    }

    /// The corrected odometry pose for the raw one at `t` (s): the raw
    /// increment since the last sample with its translation scaled and the
    /// drift over its duration taken off its turn, applied to the last
    /// corrected pose. A sample going back in time turns by its raw turn.
    pub fn correct(&mut self, t: f64, raw: &OdometryPose) -> OdometryPose {
        let corrected = match self.last {
            None => *raw,
            Some((t0, last_raw, last_corrected)) => {
                let d = last_raw.between(raw).pose();
                let dt = t - t0;
                let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
                let s = self.scale.value;
                last_corrected * Motion::new(d.x * s, d.y * s, d.theta - self.drift.value * dt)
            }
        };
        self.last = Some((t, *raw, corrected));
        corrected
    }

    /// Forgets the current span (a reset, a fall, an odometry restart): the
    /// next confirmed estimate starts a new one. The scale and the drift are
    /// kept.
    pub fn restart_span(&mut self) {
        self.anchor = None;
        self.window = HeadingWindow::default();
        self.last_window = None;
    }

    /// A confirmed local estimate `m` at `t`, made at the raw odometry pose
    /// `odometry`.
    pub fn fix(&mut self, t: f64, m: &Measurement, odometry: &OdometryPose) {
        if !(self.scale.enabled || self.drift.enabled)
            || f64::from(m.support) < self.support_reference
        {
            return;
        }
        let here = Anchor {
            t,
            fix: FieldPose::from_pose(m.pose),
            odometry: *odometry,
        };
        let Some(a) = self.anchor else {
            self.anchor = Some(here);
            self.add_heading(t, m, odometry);
            return;
        };
        let dt = t - a.t;
        if dt < self.window_s || !dt.is_finite() {
            if dt < 0.0 {
                self.restart_span();
                self.anchor = Some(here);
            }
            self.add_heading(t, m, odometry);
            return;
        }
        self.anchor = Some(here);
        if self.scale.enabled {
            let d_odo = a.odometry.between(odometry).pose();
            let d_fix = a.fix.between(&here.fix).pose();
            self.learn_scale(dt, &d_odo, &d_fix, m);
        }
        // the span's mean heading offset against the last span's: the
        // drift over the time between their means
        if let Some((offset, t_mean, var)) = self.window.mean() {
            if let Some((last_offset, last_t, last_var)) = self.last_window {
                let span = t_mean - last_t;
                if span > 0.0 {
                    let observed = -angle_diff(offset, last_offset) / span;
                    let r = (var + last_var + self.rot_diffusion * self.rot_diffusion * span)
                        / (span * span);
                    self.drift.observe(observed, r, span);
                }
            }
            self.last_window = Some((offset, t_mean, var));
        } else {
            // a whole span of estimates refused: the offset itself moved
            // (an odometry heading jump that no restart announced); the
            // next span starts a new reference instead of refusing forever
            self.last_window = None;
        }
        self.window = HeadingWindow::default();
        self.add_heading(t, m, odometry);
    }

    /// Adds an estimate's heading offset to the span's, unless it is more
    /// than [`INNOVATION_GATE`] stds from where the last span's mean and the
    /// drift put it (or from the span's own mean before there is a last
    /// span): one wrong pile must not turn the mean.
    fn add_heading(&mut self, t: f64, m: &Measurement, odometry: &OdometryPose) {
        if !self.drift.enabled {
            return;
        }
        let offset = angle_diff(m.pose.theta, odometry.pose().theta);
        let var = m.cov[8].max(0.0) + self.heading_floor * self.heading_floor;
        let expected = match (self.last_window, self.window.mean()) {
            (Some((last, last_t, last_var)), _) => {
                let span = (t - last_t).max(0.0);
                Some((
                    last - self.drift.value * span,
                    last_var
                        + self.drift.var * span * span
                        + self.rot_diffusion * self.rot_diffusion * span,
                ))
            }
            (None, Some((mean, _, mean_var))) => Some((mean, mean_var)),
            (None, None) => None,
        };
        if let Some((e, e_var)) = expected {
            let d = angle_diff(offset, e);
            let within = d * d <= INNOVATION_GATE * INNOVATION_GATE * (var + e_var);
            if !within {
                self.refused_headings += 1;
                return;
            }
        }
        self.window.add(t, offset, var);
    }

    fn learn_scale(&mut self, dt: f64, d_odo: &Pose, d_fix: &Pose, m: &Measurement) {
        let dist2 = d_odo.x * d_odo.x + d_odo.y * d_odo.y;
        // the odometry's own diffusion over the span (both axes) adds to
        // |d_odo|^2 on average: the least-squares scale of a noisy
        // displacement is biased low by |d|^2 / (|d|^2 + that), so it is
        // taken off the denominator, and spans where it would be more than a
        // quarter of the distance squared teach nothing
        let odo_noise2 = 2.0 * self.diffusion * self.diffusion * dt;
        if dist2 < MIN_DISTANCE_M * MIN_DISTANCE_M || dist2 < 4.0 * odo_noise2 {
            return;
        }
        let observed = (d_fix.x * d_odo.x + d_fix.y * d_odo.y) / (dist2 - odo_noise2);
        let fix_var = 0.5 * (m.cov[0] + m.cov[4]).max(0.0) + self.pos_floor * self.pos_floor;
        let r = (2.0 * fix_var + self.diffusion * self.diffusion * dt) / dist2;
        self.scale.observe(observed, r, dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> FusionConfig {
        FusionConfig::default()
    }

    fn fix(pose: Pose) -> Measurement {
        Measurement {
            pose,
            cov: [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-5],
            support: 10,
        }
    }

    /// A straight walk at 0.3 m/s whose odometry reads `k` times the
    /// distance, a fix every 25 ms with a deterministic error of `err` m
    /// (alternating sign); returns the learned scale.
    fn walk(k: f64, err: f64, seconds: f64, c: &FusionConfig) -> OdometryScale {
        let mut s = OdometryScale::new(c);
        let n = (seconds * 40.0) as usize;
        for i in 0..=n {
            let t = i as f64 * 0.025;
            let x = 0.3 * t;
            let raw = OdometryPose::new(k * x, 0.0, 0.0);
            s.correct(t, &raw);
            let e = if i % 2 == 0 { err } else { -err };
            s.fix(t, &fix(Pose::new(1.0 + x + e, 2.0 - e, 0.0)), &raw);
        }
        s
    }

    #[test]
    fn learns_an_over_reading_odometry() {
        // 5 % over-read (slip and leg scale), 1 cm fix errors: within 1 %
        // after a minute
        let s = walk(1.05, 0.01, 60.0, &cfg());
        assert!((s.scale() - 1.0 / 1.05).abs() < 0.01, "{}", s.scale());
        assert!(s.counts().0 > 20);
    }

    #[test]
    fn an_exact_odometry_stays_at_one() {
        let s = walk(1.0, 0.01, 60.0, &cfg());
        assert!((s.scale() - 1.0).abs() < 0.005, "{}", s.scale());
    }

    #[test]
    fn a_random_walk_odometry_does_not_bias_the_scale() {
        // exact distance, but the paper's odometry noise (0.115 m per
        // sqrt(s) on each axis) on top: the least-squares scale of each
        // span alone is 13 % low on average; the learned one stays at 1
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let c = FusionConfig {
            noise_trans_per_sqrt_s: 0.115,
            ..cfg()
        };
        for seed in 1..=5 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut s = OdometryScale::new(&c);
            let step = 0.115 * 0.025f64.sqrt();
            let (mut nx, mut ny) = (0.0, 0.0);
            for i in 0..=(300 * 40) {
                let t = i as f64 * 0.025;
                let x = 0.3 * t;
                let n: f64 = StandardNormal.sample(&mut rng);
                let m: f64 = StandardNormal.sample(&mut rng);
                nx += step * n;
                ny += step * m;
                let raw = OdometryPose::new(x + nx, ny, 0.0);
                s.correct(t, &raw);
                s.fix(t, &fix(Pose::new(1.0 + x, 2.0, 0.0)), &raw);
            }
            assert!(
                (s.scale() - 1.0).abs() < 2.5 * s.std().max(0.01),
                "seed {seed}: {} +- {}",
                s.scale(),
                s.std()
            );
        }
    }

    /// A walk at `speed` m/s straight along +x (true heading 0) whose
    /// odometry turns at `rate` rad/s (a gyro's yaw bias) and integrates
    /// its distance along its own heading; a fix every 25 ms with a
    /// deterministic heading error of `err` rad (alternating sign). Returns
    /// the learner and the corrected odometry's heading at 10 s before the
    /// end and at the end.
    fn drifting(
        rate: f64,
        speed: f64,
        err: f64,
        seconds: f64,
        c: &FusionConfig,
    ) -> (OdometryScale, f64, f64) {
        let mut s = OdometryScale::new(c);
        let n = (seconds * 40.0) as usize;
        let (mut xo, mut yo) = (0.0, 0.0);
        let mut before_end = 0.0;
        let mut end = 0.0;
        for i in 0..=n {
            let t = i as f64 * 0.025;
            let heading = rate * t;
            if i > 0 {
                xo += speed * 0.025 * heading.cos();
                yo += speed * 0.025 * heading.sin();
            }
            let raw = OdometryPose::new(xo, yo, heading);
            let corrected = s.correct(t, &raw).pose().theta;
            if i + 400 == n {
                before_end = corrected;
            }
            end = corrected;
            let e = if i % 2 == 0 { err } else { -err };
            s.fix(t, &fix(Pose::new(1.0 + speed * t, 2.0, e)), &raw);
        }
        (s, before_end, end)
    }

    #[test]
    fn learns_a_gyro_drift_walking_and_standing() {
        // 1 deg/s of yaw bias, 0.2 deg fix errors: within 0.05 deg/s after
        // a minute, walking or standing; the corrected odometry then turns
        // less than 0.1 deg in 10 s where the raw one turns 10 deg
        for speed in [0.3, 0.0] {
            let rate = 1f64.to_radians();
            let (s, before_end, end) = drifting(rate, speed, 0.0035, 60.0, &cfg());
            assert!(
                (s.drift() - rate).abs() < 0.05f64.to_radians(),
                "speed {speed}: {} deg/s",
                s.drift().to_degrees()
            );
            assert!(s.drift_counts().0 > 20 && s.drift_counts().1 == 0);
            assert_eq!(s.refused_headings(), 0);
            let turned = angle_diff(end, before_end).abs();
            assert!(turned < 0.1f64.to_radians(), "speed {speed}: {turned}");
            // the scale is not disturbed by the drift: the odometry's distance is exact
            assert!((s.scale() - 1.0).abs() < 0.005, "{}", s.scale());
            if speed == 0.0 {
                assert_eq!(s.counts(), (0, 0));
            }
        }
    }

    #[test]
    fn an_exact_gyro_learns_no_drift() {
        let (s, _, _) = drifting(0.0, 0.3, 0.0035, 60.0, &cfg());
        assert!(s.drift().abs() < 0.01f64.to_radians(), "{}", s.drift());
    }

    #[test]
    fn a_wrong_heading_is_gated() {
        // a fix 30 deg off (a wrong pile confirmed) two seconds after the
        // walk is refused: the drift is what the same walk with a right fix
        // there learns
        let after = |heading: f64| {
            let (mut s, _, _) = drifting(0.01, 0.3, 0.0, 30.0, &cfg());
            let rejected = s.refused_headings();
            let raw = s.last.unwrap().1 * Motion::new(0.6, 0.0, 0.02);
            s.correct(32.0, &raw);
            s.fix(32.0, &fix(Pose::new(1.0 + 0.3 * 32.0, 2.0, heading)), &raw);
            (s.drift(), s.refused_headings() - rejected)
        };
        let (right, right_rejected) = after(0.0);
        let (wrong, wrong_rejected) = after(0.5);
        assert_eq!((right_rejected, wrong_rejected), (0, 1));
        assert_eq!(wrong, right);
    }

    #[test]
    fn a_heading_jump_of_the_odometry_is_refused_then_relearned() {
        // the raw odometry's heading jumps by 10 deg (a glitch no restart
        // announced): the estimates after it are refused for a span, then
        // a new reference is taken and the drift is learned again
        let rate = 0.5f64.to_radians();
        let (mut s, _, _) = drifting(rate, 0.3, 0.0035, 30.0, &cfg());
        let (learned, _) = s.drift_counts();
        let rejected = s.refused_headings();
        let jump = 10f64.to_radians();
        for i in 1..=(20 * 40) {
            let t = 30.0 + i as f64 * 0.025;
            let raw = OdometryPose::new(0.0, 0.0, rate * t + jump);
            s.correct(t, &raw);
            let e = if i % 2 == 0 { 0.0035 } else { -0.0035 };
            s.fix(t, &fix(Pose::new(1.0, 2.0, e)), &raw);
        }
        let (learned_after, _) = s.drift_counts();
        let rejected_after = s.refused_headings();
        assert!(
            rejected_after > rejected + 40,
            "{rejected} -> {rejected_after}"
        );
        assert!(learned_after > learned + 4, "{learned} -> {learned_after}");
        assert!(
            (s.drift() - rate).abs() < 0.05f64.to_radians(),
            "{} deg/s",
            s.drift().to_degrees()
        );
    }

    #[test]
    fn off_learns_nothing_and_corrects_nothing() {
        let c = FusionConfig {
            odometry_scale_learning: false,
            odometry_drift_learning: false,
            ..cfg()
        };
        let mut s = walk(1.05, 0.0, 30.0, &c);
        assert_eq!(s.scale(), 1.0);
        let (d, _, _) = drifting(0.01, 0.3, 0.0, 30.0, &c);
        assert_eq!((d.drift(), d.drift_counts()), (0.0, (0, 0)));
        // at scale 1 and drift 0 the corrected odometry is the raw one
        for (t, raw) in [
            (31.0, Pose::new(2.0, 1.0, 0.5)),
            (32.0, Pose::new(3.0, 1.0, -0.5)),
        ] {
            let c = s.correct(t, &OdometryPose::from_pose(raw)).pose();
            assert!(c.distance(&raw) < 1e-9 && c.heading_error(&raw) < 1e-12);
        }
    }

    #[test]
    fn standing_and_small_piles_teach_nothing() {
        let mut s = OdometryScale::new(&cfg());
        let raw = OdometryPose::new(0.0, 0.0, 0.0);
        for i in 0..400 {
            s.fix(i as f64 * 0.025, &fix(Pose::new(1.0, 1.0, 0.0)), &raw);
        }
        let mut small = fix(Pose::new(1.0, 1.0, 0.0));
        small.support = 1;
        for i in 0..400 {
            let t = 10.0 + i as f64 * 0.025;
            let raw = OdometryPose::new(0.3 * t, 0.0, 0.0);
            small.pose = Pose::new(0.5 * t, 0.0, 0.0);
            s.fix(t, &small, &raw);
        }
        assert_eq!(s.counts(), (0, 0));
        assert_eq!(s.scale(), 1.0);
    }

    #[test]
    fn a_wrong_span_is_gated_and_a_restart_drops_it() {
        let mut s = walk(1.05, 0.005, 30.0, &cfg());
        let learned = s.scale();
        let (_, rejected) = s.counts();
        // a fix 1 m off (a wrong pile confirmed) two seconds later
        let raw = OdometryPose::new(1.05 * 0.3 * 32.0, 0.0, 0.0);
        s.fix(
            32.0,
            &fix(Pose::new(1.0 + 0.3 * 32.0 + 1.0, 2.0, 0.0)),
            &raw,
        );
        assert_eq!(s.counts().1, rejected + 1);
        assert_eq!(s.scale(), learned);
        s.restart_span();
        let raw = OdometryPose::new(50.0, 0.0, 0.0);
        s.fix(40.0, &fix(Pose::new(-3.0, 0.0, 0.0)), &raw);
        assert_eq!(s.scale(), learned);
    }
}

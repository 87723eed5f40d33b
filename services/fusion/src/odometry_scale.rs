//! The odometry's distance scale, learned online from the local estimates.
//!
//! A walking robot's leg odometry over-reads or under-reads distance by a
//! few percent: the stance foot slides back on turf, the link lengths and
//! joint offsets of the kinematic model are off (docs/simulator-effects.md).
//! Between two fixes the particle filter follows the odometry, so a scale
//! error is a velocity error that every fix has to pull back, and the pose
//! lags behind the truth by that velocity times the filter's time constant.
//!
//! The local estimates see the robot's true displacement: they are made
//! from one camera frame each, independently of the odometry. Every
//! `odometry_scale_window_s` the displacement between the last two
//! confirmed estimates (in the body frame of the first) is compared with the
//! odometry's over the same span, a least-squares scale
//! `s = (d_fix . d_odo) / |d_odo|^2`. A scalar Kalman filter keeps the scale:
//! prior 1 with std `odometry_scale_prior`, a random walk of
//! `odometry_scale_walk` per sqrt(s) (the turf and the robot's gait
//! change), and each observation's variance from the estimates' own
//! position variance and the fusion's time diffusion
//! (`noise_trans_per_sqrt_s`) over the span, divided by the distance
//! squared. So it learns quickly from good fixes on a long walk and barely
//! at all where the odometry's error is a random walk of its own (the
//! paper's box simulation).
//!
//! The odometry's own diffusion adds to `|d_odo|^2` on average and would
//! bias the scale low (errors in the variable); its expected share is taken
//! off the denominator. An observation counts only when the span walked at
//! least [`MIN_DISTANCE_M`] and twice that diffusion's std, both estimates have at least `support_reference`
//! hypotheses, and the scale it gives lies within [`INNOVATION_GATE`] stds
//! of the current one; the scale stays within [`MAX_DEVIATION`] of 1. The
//! span restarts after every reset, fall and odometry restart (the estimates
//! before them are of another pose track), so a wrong pose does not teach a
//! wrong scale. The heading is not corrected: a gyro's drift of 0.1 deg/s
//! moves the heading by 0.003 deg between two 40 Hz frames.
//!
//! [`OdometryScale::correct`] integrates the raw odometry's increments with
//! their translation scaled; the particle filter predicts with that. Pure
//! and deterministic; nothing allocates.

use crate::Measurement;
use claploc_geometry::frame::{FieldPose, Motion, OdometryPose};
use rt_config::FusionConfig;

/// The shortest odometry distance (m) of a span that teaches the scale.
pub const MIN_DISTANCE_M: f64 = 0.2;
/// An observation farther than this many stds from the current scale
/// (current and observation variance) is not taken.
pub const INNOVATION_GATE: f64 = 3.0;
/// The learned scale stays within 1 +- this.
pub const MAX_DEVIATION: f64 = 0.2;

/// The start of the current span: a confirmed estimate and the raw
/// odometry at it.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    t: f64,
    fix: FieldPose,
    odometry: OdometryPose,
}

/// The learned distance scale and the corrected odometry.
#[derive(Debug, Clone)]
pub struct OdometryScale {
    enabled: bool,
    window_s: f64,
    walk: f64,
    diffusion: f64,
    pos_floor: f64,
    support_reference: f64,
    scale: f64,
    var: f64,
    anchor: Option<Anchor>,
    /// The last raw odometry pose and the corrected pose at it.
    last: Option<(OdometryPose, OdometryPose)>,
    learned: u64,
    rejected: u64,
}

impl OdometryScale {
    /// Scale 1, nothing learned yet.
    pub fn new(cfg: &FusionConfig) -> Self {
        Self {
            enabled: cfg.odometry_scale_learning,
            window_s: cfg.odometry_scale_window_s,
            walk: cfg.odometry_scale_walk,
            diffusion: cfg.noise_trans_per_sqrt_s,
            pos_floor: cfg.meas_pos_floor,
            support_reference: cfg.support_reference,
            scale: 1.0,
            var: cfg.odometry_scale_prior * cfg.odometry_scale_prior,
            anchor: None,
            last: None,
            learned: 0,
            rejected: 0,
        }
    }

    /// The scale applied to the odometry's translation now.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Its std.
    pub fn std(&self) -> f64 {
        self.var.sqrt()
    }

    /// Spans learned from and spans rejected (by the innovation gate).
    pub fn counts(&self) -> (u64, u64) {
        (self.learned, self.rejected)
    }

    /// The corrected odometry pose of the last [`Self::correct`], if any.
    pub fn last_corrected(&self) -> Option<OdometryPose> {
        self.last.map(|(_, corrected)| corrected)
    }

    /// The corrected odometry pose for the raw one: the raw increment since
    /// the last sample with its translation scaled, applied to the last
    /// corrected pose.
    pub fn correct(&mut self, raw: &OdometryPose) -> OdometryPose {
        let corrected = match self.last {
            None => *raw,
            Some((last_raw, last_corrected)) => {
                let d = last_raw.between(raw).pose();
                last_corrected * Motion::new(d.x * self.scale, d.y * self.scale, d.theta)
            }
        };
        self.last = Some((*raw, corrected));
        corrected
    }

    /// Forgets the current span (a reset, a fall, an odometry restart): the
    /// next confirmed estimate starts a new one. The scale is kept.
    pub fn restart_span(&mut self) {
        self.anchor = None;
    }

    /// A confirmed local estimate `m` at `t`, made at the raw odometry pose
    /// `odometry`.
    pub fn fix(&mut self, t: f64, m: &Measurement, odometry: &OdometryPose) {
        if !self.enabled || f64::from(m.support) < self.support_reference {
            return;
        }
        let here = Anchor {
            t,
            fix: FieldPose::from_pose(m.pose),
            odometry: *odometry,
        };
        let Some(a) = self.anchor else {
            self.anchor = Some(here);
            return;
        };
        let dt = t - a.t;
        if dt < self.window_s || !dt.is_finite() {
            if dt < 0.0 {
                self.anchor = Some(here);
            }
            return;
        }
        self.anchor = Some(here);
        let d_odo = a.odometry.between(odometry).pose();
        let d_fix = a.fix.between(&here.fix).pose();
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
        // the scale walks between two spans
        self.var += self.walk * self.walk * dt;
        let innovation = observed - self.scale;
        let s = self.var + r;
        if !innovation.is_finite()
            || innovation * innovation > INNOVATION_GATE * INNOVATION_GATE * s
        {
            self.rejected += 1;
            return;
        }
        let k = self.var / s;
        self.scale = (self.scale + k * innovation).clamp(1.0 - MAX_DEVIATION, 1.0 + MAX_DEVIATION);
        self.var *= 1.0 - k;
        self.learned += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use claploc_geometry::Pose;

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
            s.correct(&raw);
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
                s.correct(&raw);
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

    #[test]
    fn off_learns_nothing_and_corrects_nothing() {
        let c = FusionConfig {
            odometry_scale_learning: false,
            ..cfg()
        };
        let mut s = walk(1.05, 0.0, 30.0, &c);
        assert_eq!(s.scale(), 1.0);
        // at scale 1 the corrected odometry is the raw one
        for raw in [Pose::new(2.0, 1.0, 0.5), Pose::new(3.0, 1.0, -0.5)] {
            let c = s.correct(&OdometryPose::from_pose(raw)).pose();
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

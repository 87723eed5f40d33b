//! `[fusion]`: the particle filter that fuses odometry with the CLAP
//! estimates, and its resets.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[fusion]`: particle filter parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FusionConfig {
    /// Number of particles. Default 100 (`claploc experiment particles`
    /// measures the suite's error against the count; docs/results.md).
    pub particles: usize,
    /// RNG seed (ChaCha8). Default 1.
    pub seed: u64,
    /// Motion noise: translation std per metre translated. Default 0.05.
    pub noise_trans_per_m: f64,
    /// Motion noise: translation std per radian turned, m/rad. Default 0.01.
    pub noise_trans_per_rad: f64,
    /// Motion noise: rotation std per radian turned. Default 0.05.
    pub noise_rot_per_rad: f64,
    /// Motion noise: rotation std per metre translated, rad/m. Default 0.02.
    pub noise_rot_per_m: f64,
    /// Position diffusion over time (also while standing: slip the odometry
    /// does not see), m/sqrt(s). Default 0.01.
    pub noise_trans_per_sqrt_s: f64,
    /// Heading diffusion over time, rad/sqrt(s). Default 0.004.
    pub noise_rot_per_sqrt_s: f64,
    /// Smallest position std of a local estimate's likelihood, m. Default 0.03.
    pub meas_pos_floor: f64,
    /// Smallest heading std of a local estimate's likelihood, rad. Default 0.01.
    pub meas_heading_floor: f64,
    /// The estimate's covariance is inflated by this factor (correlated errors
    /// between frames). Default 2.
    pub meas_inflation: f64,
    /// Support at which the likelihood has the estimate's own spread; a
    /// smaller support widens it by sqrt(reference / support). Default 3
    /// (a refined estimate's covariance counts its observations, but a
    /// pile of two or three hypotheses is often a false one).
    pub support_reference: f64,
    /// Outlier share of the likelihood mixture (a wrong estimate cannot wipe
    /// out the particles). Default 0.05.
    pub outlier_weight: f64,
    /// Resample when the effective sample size drops below this share of the particles. Default 0.5.
    pub resample_share: f64,
    /// Roughening after resampling: each copy is jittered by this share of
    /// the likelihood's std (at least by Gordon et al.'s bandwidth of the
    /// set). Default 0: the bandwidth alone (a share of the likelihood's std
    /// at every resampling is motion noise that grows with the frame rate).
    pub roughening: f64,
    /// Position std of a reset around the global centroid, m. Default 0.15.
    pub reset_pos_std: f64,
    /// Heading std of a reset, rad. Default 0.05.
    pub reset_heading_std: f64,
    /// Heading std added to every particle when a fall is seen or reported, rad. Default 0.6.
    pub fall_heading_std: f64,
    /// Sensor resetting (Lenser and Veloso 2000): a local estimate "does not
    /// fit" when its likelihood, averaged over the weighted particles, is
    /// below this value (the Gaussian part, 1 at the estimate itself;
    /// 0.011 = the whole set beyond about 3 of the likelihood's stds). A
    /// wrong odometry (a slipping foot, a wandering gyro bias) carries a
    /// tight set away from the truth, and the robust likelihood then takes
    /// every correct estimate for an outlier. Default 0.011.
    pub sensor_reset_fit: f64,
    /// Estimates in a row that do not fit, each offset from the set's mean
    /// like the one before (within `sensor_reset_consistency` of the
    /// likelihood's stds), before a share of the particles is redrawn from
    /// the estimate (0: never). Only estimates with at least
    /// `support_reference` hypotheses count. Default 3.
    pub sensor_reset_after: u32,
    /// ... and the run must also span at least this long, s (from its first
    /// estimate's odometry time to its last): errors in the gait's rhythm
    /// (a torso pitching with every step, seen through a monocular ground
    /// projection, moves every fix the same way for up to half a step)
    /// repeat alike for a few frames and then turn, while an odometry error
    /// that carried the set away stays. Default 0.5 (one step of a typical
    /// gait; 0: the count alone, whatever the frame rate).
    pub sensor_reset_min_s: f64,
    /// Share of the particles redrawn from the estimate's likelihood (the
    /// lowest-weighted ones). Default 0.5.
    pub sensor_reset_share: f64,
    /// How alike the offsets of the estimates in a row must be, in the
    /// likelihood's stds (a wrong pile flickers; an odometry error drifts
    /// slowly). Default 3.
    pub sensor_reset_consistency: f64,
    /// Output smoothing: a correction by a local estimate is shown
    /// gradually, decaying with this time constant, s (0: at once; resets
    /// always at once). Default 0.05.
    pub smoothing_s: f64,
    /// Position corrections larger than this are shown at once, m. Default
    /// 0.5 (a smoothed 0.5 m correction moves the output at most 20 mm per
    /// 2 ms sample).
    pub smoothing_max_m: f64,
    /// Heading corrections larger than this are shown at once, rad. Default 0.2.
    pub smoothing_max_rad: f64,
    /// A subsample of the particles (at most `MAX_PARTICLE_SAMPLES`) is
    /// published on `claploc/particles` this often, Hz of odometry time,
    /// for viewers (0: never). Default 10.
    pub particles_hz: f64,
    /// Learn the odometry's distance scale from the local estimates and
    /// predict with the corrected odometry (`services/fusion/src/odometry_scale.rs`).
    /// Default true.
    pub odometry_scale_learning: bool,
    /// Span between the two estimates whose displacement is compared with
    /// the odometry's, s. Default 2.
    pub odometry_scale_window_s: f64,
    /// Std of the scale before anything is learned (a humanoid's leg
    /// odometry: a few percent). Default 0.05.
    pub odometry_scale_prior: f64,
    /// Random walk of the scale (turf, gait), per sqrt(s). Default 0.002.
    pub odometry_scale_walk: f64,
    /// Learn the odometry's heading drift (the gyro's yaw bias, which no
    /// IMU filter can observe) from the same spans and predict with the
    /// drift taken off (`services/fusion/src/odometry_scale.rs`). Default true.
    pub odometry_drift_learning: bool,
    /// Std of the drift before anything is learned, rad/s (a MEMS gyro's
    /// yaw bias left after the start: 0.5 deg/s). Default 0.01.
    pub odometry_drift_prior: f64,
    /// Random walk of the drift, rad/s per sqrt(s) (the gyro's bias walk
    /// while walking, with margin). Default 0.0005.
    pub odometry_drift_walk: f64,
    /// Motion noise adaptation: the time constant, s, over which the local
    /// estimates' innovations are averaged to test whether the particles
    /// lag them (the odometry is worse than the motion noise says); 0 turns
    /// the adaptation off. Default 2.
    pub motion_adapt_s: f64,
    /// The largest factor the motion noise's stds are multiplied by. Default 4.
    pub motion_adapt_max: f64,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            particles: 100,
            seed: 1,
            noise_trans_per_m: 0.05,
            noise_trans_per_rad: 0.01,
            noise_rot_per_rad: 0.05,
            noise_rot_per_m: 0.02,
            noise_trans_per_sqrt_s: 0.01,
            noise_rot_per_sqrt_s: 0.004,
            meas_pos_floor: 0.03,
            meas_heading_floor: 0.01,
            meas_inflation: 2.0,
            support_reference: 3.0,
            outlier_weight: 0.05,
            resample_share: 0.5,
            roughening: 0.0,
            reset_pos_std: 0.15,
            reset_heading_std: 0.05,
            fall_heading_std: 0.6,
            sensor_reset_fit: 0.011,
            sensor_reset_after: 3,
            sensor_reset_min_s: 0.5,
            sensor_reset_share: 0.5,
            sensor_reset_consistency: 3.0,
            smoothing_s: 0.05,
            smoothing_max_m: 0.5,
            smoothing_max_rad: 0.2,
            particles_hz: 10.0,
            odometry_scale_learning: true,
            odometry_scale_window_s: 2.0,
            odometry_scale_prior: 0.05,
            odometry_scale_walk: 0.002,
            odometry_drift_learning: true,
            odometry_drift_prior: 0.01,
            odometry_drift_walk: 0.0005,
            motion_adapt_s: 2.0,
            motion_adapt_max: 4.0,
        }
    }
}

impl FusionConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range("fusion.particles", self.particles, 1, 1_000_000);
        for (k, x) in [
            ("fusion.noise_trans_per_m", self.noise_trans_per_m),
            ("fusion.noise_trans_per_rad", self.noise_trans_per_rad),
            ("fusion.noise_rot_per_rad", self.noise_rot_per_rad),
            ("fusion.noise_rot_per_m", self.noise_rot_per_m),
            ("fusion.noise_trans_per_sqrt_s", self.noise_trans_per_sqrt_s),
            ("fusion.noise_rot_per_sqrt_s", self.noise_rot_per_sqrt_s),
            ("fusion.fall_heading_std", self.fall_heading_std),
            ("fusion.smoothing_s", self.smoothing_s),
            ("fusion.smoothing_max_m", self.smoothing_max_m),
            ("fusion.smoothing_max_rad", self.smoothing_max_rad),
            ("fusion.odometry_scale_walk", self.odometry_scale_walk),
            ("fusion.odometry_drift_walk", self.odometry_drift_walk),
            ("fusion.motion_adapt_s", self.motion_adapt_s),
        ] {
            v.non_negative(k, x);
        }
        for (k, x) in [
            ("fusion.meas_pos_floor", self.meas_pos_floor),
            ("fusion.meas_heading_floor", self.meas_heading_floor),
            ("fusion.support_reference", self.support_reference),
            ("fusion.reset_pos_std", self.reset_pos_std),
            ("fusion.reset_heading_std", self.reset_heading_std),
            (
                "fusion.odometry_scale_window_s",
                self.odometry_scale_window_s,
            ),
            ("fusion.odometry_scale_prior", self.odometry_scale_prior),
            ("fusion.odometry_drift_prior", self.odometry_drift_prior),
        ] {
            v.positive(k, x);
        }
        v.in_range("fusion.meas_inflation", self.meas_inflation, 1.0, 100.0);
        v.in_range("fusion.motion_adapt_max", self.motion_adapt_max, 1.0, 100.0);
        v.in_range("fusion.outlier_weight", self.outlier_weight, 0.0, 0.99);
        v.in_range("fusion.resample_share", self.resample_share, 0.0, 1.0);
        v.in_range("fusion.roughening", self.roughening, 0.0, 2.0);
        v.in_range("fusion.particles_hz", self.particles_hz, 0.0, 100.0);
        v.in_range("fusion.sensor_reset_fit", self.sensor_reset_fit, 0.0, 1.0);
        v.in_range(
            "fusion.sensor_reset_share",
            self.sensor_reset_share,
            0.0,
            1.0,
        );
        v.non_negative("fusion.sensor_reset_min_s", self.sensor_reset_min_s);
        v.positive(
            "fusion.sensor_reset_consistency",
            self.sensor_reset_consistency,
        );
    }
}

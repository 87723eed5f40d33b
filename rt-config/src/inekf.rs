//! `[inekf]`: the contact-aided invariant EKF.
//!
//! Continuous-time noise densities are given as standard deviations per
//! square root of a hertz: the filter turns them into the discrete process
//! noise of an interval `dt` as `sigma^2 * dt` (the reference
//! implementation's discretisation). Standard deviations of measurements and
//! of the initial state are plain standard deviations; the filter squares
//! them.

use crate::error::Validator;
use crate::valid::Section;
use serde::{Deserialize, Serialize};

/// `[inekf]`: noise model, initial uncertainty and guards of the InEKF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InekfConfig {
    /// Gyroscope white noise density, rad/s/sqrt(Hz), per body axis. Default 0.0002.
    pub gyro_noise: f64,
    /// Accelerometer white noise density, m/s^2/sqrt(Hz), per body axis. Default 0.002.
    pub accel_noise: f64,
    /// Gyroscope bias random walk, rad/s^2/sqrt(Hz) (rad/s per sqrt(s)).
    /// Default 0.0002 (0.69 deg/s/sqrt(h)): a MEMS gyro on a walking robot,
    /// whose bias wanders with impacts and temperature far faster than a data
    /// sheet's in-run instability at rest. The engineering estimate of
    /// docs/simulator-effects.md, 0.3 deg/s/sqrt(h) and five times that for
    /// 0.1 s after each foot strike, averages to 0.3 * sqrt(1 + 0.2 * 24) =
    /// 0.72 deg/s/sqrt(h) over a gait of a strike every 0.5 s.
    pub gyro_bias_walk: f64,
    /// Gyroscope bias random walk of the roll and pitch axes (body x and y)
    /// for the first `gyro_warmup_s` after the filter starts (its first IMU
    /// sample, or the first after a reset), rad/s^2/sqrt(Hz): a MEMS gyro's
    /// bias wanders fastest while the IMU warms up after power-on, a wrong
    /// roll or pitch bias tilts the odometry, and a restarted filter learns
    /// the bias again from zero. The yaw axis keeps `gyro_bias_walk` (its
    /// bias is unobservable here; more noise only loosens the yaw). At
    /// least `gyro_bias_walk` is used. Default 0.0003
    /// (1 deg/s/sqrt(h)), measured on the simulator's walks: between the
    /// walking gyro's model and the simulated warm-up (five times
    /// 0.3 deg/s/sqrt(h) for the first 60 s, 0.0004-0.001 with the
    /// impacts); more costs the walks whose gyro does not warm up
    /// (docs/algorithm.md, "InEKF odometry").
    pub gyro_bias_walk_warmup: f64,
    /// How long `gyro_bias_walk_warmup` holds after the filter starts, s
    /// (0: never). Default 60.
    pub gyro_warmup_s: f64,
    /// Accelerometer bias random walk, m/s^3/sqrt(Hz) (m/s^2 per sqrt(s)). Default 0.0001.
    pub accel_bias_walk: f64,
    /// Random walk of a contact point in the world frame while the foot
    /// holds, m/s/sqrt(Hz), per axis. A stance foot on turf slides a
    /// centimetre or so per step (1-1.5 cm over a 0.6 s stance is
    /// 0.013-0.019) and a sole's contact point rolls from heel to toe.
    /// Default 0.02; a hard floor with a point foot, 0.002 (the slip
    /// detector then finds a 2 cm slide).
    pub contact_noise: f64,
    /// Random walk of a contact point in the world frame once the foot is
    /// detected slipping (for the rest of its stance), m/s/sqrt(Hz), per
    /// axis: a slide of standard deviation `s` over a stance of `T` seconds
    /// is `s / sqrt(T)`. Default 0.05 (a slide of 4 cm, 1 sigma, over a 0.6 s stance: a
    /// detected slip is one of the larger ones).
    pub slip_contact_noise: f64,
    /// Slip detector threshold: a foot in contact is slipping when its
    /// averaged innovation, normalised by its covariance, exceeds this
    /// chi-square value (3 degrees of freedom). Default 16.27 (p = 0.001 of a
    /// foot that holds).
    pub slip_gate: f64,
    /// Time constant of the slip detector's exponential average of a foot's
    /// innovation, s. Default 0.05.
    pub slip_window_s: f64,
    /// Standard deviation of a kinematic foot position, m, per body axis, used
    /// when a foot measurement carries no covariance of its own. Default 0.005.
    pub kinematics_std: f64,
    /// Initial orientation standard deviation, rad, per axis. Default 0.01.
    pub initial_orientation_std: f64,
    /// Initial velocity standard deviation, m/s, per axis (the filter starts at rest). Default 0.01.
    pub initial_velocity_std: f64,
    /// Initial position standard deviation, m, per axis. Default 0.01.
    pub initial_position_std: f64,
    /// Initial gyroscope bias standard deviation, rad/s, per axis. Default 0.003.
    pub initial_gyro_bias_std: f64,
    /// Initial accelerometer bias standard deviation, m/s^2, per axis. Default 0.05.
    pub initial_accel_bias_std: f64,
    /// Longest accepted interval between IMU samples, s; a longer gap is
    /// rejected (counted) and the integration restarts at the new sample. Default 0.05.
    pub max_dt_s: f64,
    /// Maximum number of feet in contact tracked at once (state columns). Default 2.
    pub max_feet: usize,
    /// Tilt of the body z axis from the world vertical beyond which the robot
    /// counts as fallen, rad. Default 0.8 (about 46 degrees).
    pub fall_tilt: f64,
    /// Largest standard deviation kept along the world yaw, rad, which IMU
    /// and legs cannot observe: once 20 % over it, a zero-innovation update
    /// along that direction brings it back, the state unchanged (0:
    /// unbounded).
    /// Default 0.1. Unbounded, the yaw's variance grows like `t^3` with the
    /// gyro's bias walk and the legs' corrections of the yaw grow with it
    /// (docs/algorithm.md, "InEKF odometry").
    pub unobservable_yaw_std: f64,
    /// Largest standard deviation kept along a translation of the whole
    /// state (body and contact points together), m, per world axis (0:
    /// unbounded). Default 1.0.
    pub unobservable_position_std: f64,
}

impl Default for InekfConfig {
    fn default() -> Self {
        Self {
            gyro_noise: 0.0002,
            accel_noise: 0.002,
            gyro_bias_walk: 0.0002,
            gyro_bias_walk_warmup: 0.0003,
            gyro_warmup_s: 60.0,
            accel_bias_walk: 0.0001,
            contact_noise: 0.02,
            slip_contact_noise: 0.05,
            slip_gate: 16.27,
            slip_window_s: 0.05,
            kinematics_std: 0.005,
            initial_orientation_std: 0.01,
            initial_velocity_std: 0.01,
            initial_position_std: 0.01,
            initial_gyro_bias_std: 0.003,
            initial_accel_bias_std: 0.05,
            max_dt_s: 0.05,
            max_feet: 2,
            fall_tilt: 0.8,
            unobservable_yaw_std: 0.1,
            unobservable_position_std: 1.0,
        }
    }
}

impl Section for InekfConfig {
    fn validate(&self, v: &mut Validator) {
        v.non_negative("inekf.gyro_noise", self.gyro_noise);
        v.non_negative("inekf.accel_noise", self.accel_noise);
        v.non_negative("inekf.gyro_bias_walk", self.gyro_bias_walk);
        v.non_negative("inekf.gyro_bias_walk_warmup", self.gyro_bias_walk_warmup);
        v.non_negative("inekf.gyro_warmup_s", self.gyro_warmup_s);
        v.non_negative("inekf.accel_bias_walk", self.accel_bias_walk);
        v.non_negative("inekf.contact_noise", self.contact_noise);
        v.non_negative("inekf.slip_contact_noise", self.slip_contact_noise);
        v.check(
            self.slip_contact_noise >= self.contact_noise,
            "inekf.slip_contact_noise",
            &format!(
                "must be at least inekf.contact_noise ({}, got {}): a slipping foot is not held tighter than one that holds",
                self.contact_noise, self.slip_contact_noise
            ),
        );
        v.positive("inekf.slip_gate", self.slip_gate);
        v.positive("inekf.slip_window_s", self.slip_window_s);
        // A zero measurement noise makes the innovation covariance singular
        // as soon as the state is certain.
        v.positive("inekf.kinematics_std", self.kinematics_std);
        v.positive(
            "inekf.initial_orientation_std",
            self.initial_orientation_std,
        );
        v.positive("inekf.initial_velocity_std", self.initial_velocity_std);
        v.positive("inekf.initial_position_std", self.initial_position_std);
        v.non_negative("inekf.initial_gyro_bias_std", self.initial_gyro_bias_std);
        v.non_negative("inekf.initial_accel_bias_std", self.initial_accel_bias_std);
        v.positive("inekf.max_dt_s", self.max_dt_s);
        v.check(
            self.max_dt_s <= 1.0,
            "inekf.max_dt_s",
            &format!(
                "must not exceed 1 s (got {}): longer IMU gaps cannot be integrated",
                self.max_dt_s
            ),
        );
        v.count_in_range("inekf.max_feet", self.max_feet, 1, shared_types::MAX_FEET);
        v.in_range("inekf.fall_tilt", self.fall_tilt, 0.0, std::f64::consts::PI);
        v.non_negative("inekf.unobservable_yaw_std", self.unobservable_yaw_std);
        v.non_negative(
            "inekf.unobservable_position_std",
            self.unobservable_position_std,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Valid;

    fn key_of(cfg: InekfConfig) -> String {
        Valid::new(cfg).unwrap_err().key
    }

    #[test]
    fn the_defaults_are_valid() {
        assert!(Valid::new(InekfConfig::default()).is_ok());
    }

    #[test]
    fn errors_name_the_key() {
        let d = InekfConfig::default;
        let cases = [
            (InekfConfig { max_feet: 0, ..d() }, "inekf.max_feet"),
            (
                InekfConfig {
                    max_feet: shared_types::MAX_FEET + 1,
                    ..d()
                },
                "inekf.max_feet",
            ),
            (
                InekfConfig {
                    kinematics_std: 0.0,
                    ..d()
                },
                "inekf.kinematics_std",
            ),
            (
                InekfConfig {
                    gyro_noise: -1e-3,
                    ..d()
                },
                "inekf.gyro_noise",
            ),
            (
                InekfConfig {
                    accel_noise: f64::NAN,
                    ..d()
                },
                "inekf.accel_noise",
            ),
            (
                InekfConfig {
                    max_dt_s: 1.5,
                    ..d()
                },
                "inekf.max_dt_s",
            ),
            (
                InekfConfig {
                    slip_contact_noise: 0.001,
                    ..d()
                },
                "inekf.slip_contact_noise",
            ),
            (
                InekfConfig {
                    slip_gate: 0.0,
                    ..d()
                },
                "inekf.slip_gate",
            ),
            (
                InekfConfig {
                    slip_window_s: f64::NAN,
                    ..d()
                },
                "inekf.slip_window_s",
            ),
            (
                InekfConfig {
                    fall_tilt: 4.0,
                    ..d()
                },
                "inekf.fall_tilt",
            ),
            (
                InekfConfig {
                    initial_accel_bias_std: f64::INFINITY,
                    ..d()
                },
                "inekf.initial_accel_bias_std",
            ),
        ];
        for (cfg, key) in cases {
            assert_eq!(key_of(cfg), key);
        }
    }
}

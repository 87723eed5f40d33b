//! The filter's noise model and guards, taken from a validated `[inekf]`
//! section (its bounds are rt-config's, checked once there).

use rt_config::{InekfConfig, Valid};

/// Variances and guards as the steps use them.
#[derive(Debug, Clone, Copy)]
pub(super) struct NoiseModel {
    pub(super) gyro_var: f64,
    pub(super) accel_var: f64,
    pub(super) gyro_bias_var: f64,
    /// Its variance density while the gyro warms up, and for how long, s.
    pub(super) gyro_bias_warmup_var: f64,
    pub(super) gyro_warmup: f64,
    pub(super) accel_bias_var: f64,
    pub(super) contact_var: f64,
    /// Contact random walk variance density of a slipping foot.
    pub(super) slip_var: f64,
    pub(super) slip_gate: f64,
    pub(super) slip_window: f64,
    pub(super) kinematics_var: f64,
    /// Orientation, velocity, position, gyro bias, accelerometer bias.
    pub(super) initial_var: [f64; 5],
    pub(super) max_dt: f64,
    pub(super) max_feet: usize,
    pub(super) cos_fall_tilt: f64,
    /// Bounds on the unobservable directions' variance (0: none).
    pub(super) unobservable_yaw_var: f64,
    pub(super) unobservable_position_var: f64,
}

impl NoiseModel {
    /// The standard deviations of `cfg` squared.
    pub(super) fn new(cfg: &Valid<InekfConfig>) -> Self {
        let sq = |x: f64| x * x;
        Self {
            gyro_var: sq(cfg.gyro_noise),
            accel_var: sq(cfg.accel_noise),
            gyro_bias_var: sq(cfg.gyro_bias_walk),
            gyro_bias_warmup_var: sq(cfg.gyro_bias_walk_warmup.max(cfg.gyro_bias_walk)),
            gyro_warmup: cfg.gyro_warmup_s,
            accel_bias_var: sq(cfg.accel_bias_walk),
            contact_var: sq(cfg.contact_noise),
            slip_var: sq(cfg.slip_contact_noise),
            slip_gate: cfg.slip_gate,
            slip_window: cfg.slip_window_s,
            kinematics_var: sq(cfg.kinematics_std),
            initial_var: [
                sq(cfg.initial_orientation_std),
                sq(cfg.initial_velocity_std),
                sq(cfg.initial_position_std),
                sq(cfg.initial_gyro_bias_std),
                sq(cfg.initial_accel_bias_std),
            ],
            max_dt: cfg.max_dt_s,
            max_feet: cfg.max_feet,
            cos_fall_tilt: cfg.fall_tilt.cos(),
            unobservable_yaw_var: sq(cfg.unobservable_yaw_std),
            unobservable_position_var: sq(cfg.unobservable_position_std),
        }
    }
}

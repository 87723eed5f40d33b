//! The checks of every option, and the error that names the option.

use super::{GyroScale, IMU_HZ, SimOptions, TrajectoryKind, VisionNoise};
use shared_types::MAX_LANDMARKS;
use std::fmt;

/// An invalid option: which one (its field name in [`SimOptions`]) and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// The option, as its [`SimOptions`] field name.
    pub option: String,
    /// What is wrong.
    pub message: String,
}

impl SimError {
    pub(crate) fn new(option: &str, message: impl Into<String>) -> Self {
        Self {
            option: option.to_string(),
            message: message.into(),
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "simulator option `{}`: {}", self.option, self.message)
    }
}

impl std::error::Error for SimError {}

impl SimOptions {
    /// Checks every option; the first problem wins.
    pub fn validate(&self) -> Result<(), SimError> {
        self.field_dimensions()?;
        let finite = |name: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(SimError::new(name, format!("must be finite, got {x}")))
            }
        };
        let positive = |name: &str, x: f64| {
            finite(name, x)?;
            if x > 0.0 {
                Ok(())
            } else {
                Err(SimError::new(name, format!("must be positive, got {x}")))
            }
        };
        let within = |name: &str, x: f64, lo: f64, hi: f64| {
            finite(name, x)?;
            if (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(SimError::new(
                    name,
                    format!("must be within [{lo}, {hi}], got {x}"),
                ))
            }
        };
        if self.laps == 0 {
            return Err(SimError::new("laps", "must be at least 1"));
        }
        within("speed", self.speed, 0.01, 2.0)?;
        if let Some(d) = self.duration {
            within("duration", d, 0.01, 1e6)?;
        }
        positive("corner_radius", self.corner_radius)?;
        within("accel_time", self.accel_time, 0.05, 10.0)?;
        within("turn_rate", self.turn_rate, 0.05, 10.0)?;
        within("body_height", self.body_height, 0.1, 3.0)?;
        within("bob_amplitude", self.bob_amplitude, 0.0, 0.1)?;
        within("step_period", self.step_period, 0.1, 5.0)?;
        within("double_support", self.double_support, 0.0, 0.9)?;
        within("foot_spacing", self.foot_spacing, 0.0, 1.0)?;
        within("step_height", self.step_height, 0.0, 0.5)?;
        if let Some(t) = self.kidnap_at {
            within("kidnap_at", t, 0.0, 1e6)?;
            if self.trajectory != TrajectoryKind::Kidnap {
                return Err(SimError::new(
                    "kidnap_at",
                    "only applies to the kidnap trajectory",
                ));
            }
        }
        if let Some(t) = self.fall_at {
            within("fall_at", t, 0.0, 1e6)?;
            if let Some(d) = self.duration
                && t >= d
            {
                return Err(SimError::new(
                    "fall_at",
                    format!("{t} s is not before the end of the scenario ({d} s)"),
                ));
            }
        }
        within(
            "fall_heading_change",
            self.fall_heading_change,
            -std::f64::consts::PI,
            std::f64::consts::PI,
        )?;
        within("lie_duration", self.lie_duration, 0.1, 60.0)?;
        within("vision_hz", self.vision_hz, 0.1, f64::from(IMU_HZ))?;
        within("fov", self.fov, 0.01, std::f64::consts::TAU)?;
        positive("max_range", self.max_range)?;
        within("miss_prob", self.miss_prob, 0.0, 1.0)?;
        if self.max_landmarks == 0 {
            return Err(SimError::new("max_landmarks", "must be at least 1"));
        }
        within(
            "head_pan_amplitude",
            self.head_pan_amplitude,
            0.0,
            std::f64::consts::PI,
        )?;
        positive("head_pan_period", self.head_pan_period)?;
        within("look_down_every", self.look_down_every, 0.0, 1e6)?;
        within("look_down_duration", self.look_down_duration, 0.0, 1e6)?;
        if self.look_down_every > 0.0 && self.look_down_duration >= self.look_down_every {
            return Err(SimError::new(
                "look_down_duration",
                "must be shorter than look_down_every (the camera would never look up)",
            ));
        }
        if let VisionNoise::Uniform { amp } = self.noise {
            within("noise_amp", amp, 0.0, 10.0)?;
        }
        within("outlier_ratio", self.outlier_ratio, 0.0, 5.0)?;
        // the appended false detections must all reach the localizer: a
        // frame with them must fit a landmark frame (without them a larger
        // cap is allowed; the live feed keeps the closest MAX_LANDMARKS)
        let most = self.max_frame_detections();
        if self.outlier_ratio > 0.0 && most > MAX_LANDMARKS {
            return Err(SimError::new(
                "outlier_ratio",
                format!(
                    "{} kept plus {} appended false detections make frames of up to {most}, \
                     more than a landmark frame holds ({MAX_LANDMARKS}); lower the ratio or max_landmarks",
                    self.max_landmarks,
                    most - self.max_landmarks
                ),
            ));
        }
        if self.bystanders > 1000 {
            return Err(SimError::new("bystanders", "at most 1000"));
        }
        for (name, x) in [
            ("gyro_noise", self.gyro_noise),
            ("accel_noise", self.accel_noise),
            ("gyro_bias", self.gyro_bias),
            ("accel_bias", self.accel_bias),
            ("kinematics_noise", self.kinematics_noise),
            ("odom_yaw_drift", self.odom_yaw_drift.abs()),
            ("odom_step_noise_xy", self.odom_step_noise_xy),
            ("odom_step_noise_theta", self.odom_step_noise_theta),
        ] {
            within(name, x, 0.0, 10.0)?;
        }
        within("odom_scale_error", self.odom_scale_error, -0.5, 0.5)?;
        within("slip_random", self.slip_random, 0.0, 0.2)?;
        within("slip_backward", self.slip_backward, -0.5, 0.5)?;
        within(
            "kinematics_scale_error",
            self.kinematics_scale_error,
            -0.5,
            0.5,
        )?;
        match self.gyro_scale_error {
            GyroScale::Typical(s) => within("gyro_scale_error", s, -0.5, 0.5)?,
            GyroScale::PerAxis(v) => {
                for s in v {
                    within("gyro_scale_error", s, -0.5, 0.5)?;
                }
            }
        }
        within("gyro_bias_walk", self.gyro_bias_walk, 0.0, 0.1)?;
        within(
            "gyro_bias_walk_boost",
            self.gyro_bias_walk_boost,
            1.0,
            100.0,
        )?;
        within(
            "gyro_bias_walk_boost_time",
            self.gyro_bias_walk_boost_time,
            0.0,
            60.0,
        )?;
        within("imu_warmup", self.imu_warmup, 0.0, 1e6)?;
        within("frame_latency", self.frame_latency, 0.0, 1.0)?;
        within("frame_latency_jitter", self.frame_latency_jitter, 0.0, 1.0)?;
        if self.frame_latency_jitter > 0.0 && self.frame_latency_jitter >= 1.0 / self.vision_hz {
            return Err(SimError::new(
                "frame_latency_jitter",
                format!(
                    "{} s is not shorter than the frame period ({} s): frames would arrive out of order",
                    self.frame_latency_jitter,
                    1.0 / self.vision_hz
                ),
            ));
        }
        within("range_scale_error", self.range_scale_error, -0.5, 0.5)?;
        within("bearing_offset", self.bearing_offset, -0.5, 0.5)?;
        within("correlated_noise", self.correlated_noise, 0.0, 0.5)?;
        within(
            "correlated_noise_tau",
            self.correlated_noise_tau,
            0.001,
            1e4,
        )?;
        within("sway_roll", self.sway_roll, 0.0, 0.3)?;
        within("sway_pitch", self.sway_pitch, 0.0, 0.3)?;
        within("sway_yaw", self.sway_yaw, 0.0, 0.3)?;
        within("walk_yaw", self.walk_yaw, 0.0, std::f64::consts::FRAC_PI_2)?;
        within("walk_yaw_period", self.walk_yaw_period, 2.0, 1e4)?;
        if self.other_robots > 20 {
            return Err(SimError::new("other_robots", "at most 20"));
        }
        within(
            "robot_false_detection",
            self.robot_false_detection,
            0.0,
            1.0,
        )?;
        for (name, hz) in [
            ("odometry_hz", self.odometry_hz),
            ("truth_hz", self.truth_hz),
        ] {
            if hz == 0 || !IMU_HZ.is_multiple_of(hz) {
                return Err(SimError::new(
                    name,
                    format!("must divide {IMU_HZ} Hz, got {hz}"),
                ));
            }
        }
        Ok(())
    }
}

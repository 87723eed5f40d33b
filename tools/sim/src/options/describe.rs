//! The one-line summary of the options for the scenario header.

use super::{
    CameraProjection, GyroScale, KidnapTarget, OdometryNoise, SimOptions, TrajectoryKind,
    VisionNoise,
};

impl SimOptions {
    /// A one-line summary of the options for the scenario header.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "claploc sim: seed {}, field {}, trajectory {}",
            self.seed,
            self.field,
            self.trajectory.name()
        );
        match self.duration {
            Some(d) => s.push_str(&format!(", duration {d} s")),
            None => s.push_str(&format!(", {} laps", self.laps)),
        }
        s.push_str(&format!(", speed {} m/s", self.speed));
        if self.trajectory == TrajectoryKind::Kidnap {
            let at = match (self.kidnap_at, self.duration) {
                (Some(t), _) => format!("at {t} s"),
                (None, Some(d)) => format!("at {} s (half the duration)", d / 2.0),
                (None, None) => format!("1 s after the {} box laps", self.laps),
            };
            let to = match self.kidnap_target {
                KidnapTarget::SameHalf => "same half",
                KidnapTarget::OtherHalf => "other half",
            };
            s.push_str(&format!(", kidnap {at} to the {to}"));
        }
        if self.resets {
            s.push_str(", with the reset records it implies");
        }
        if let Some(t) = self.fall_at {
            s.push_str(&format!(
                ", fall at {t} s with heading change {} rad",
                self.fall_heading_change
            ));
        }
        s.push_str(&format!(
            "; camera {} Hz, fov {:.1} deg, range {} m, miss {}, cap {}",
            self.vision_hz,
            self.fov.to_degrees(),
            self.max_range,
            self.miss_prob,
            self.max_landmarks
        ));
        match self.noise {
            VisionNoise::None => s.push_str(", noise none"),
            VisionNoise::Uniform { amp } => s.push_str(&format!(", noise uniform +-{amp} m")),
            VisionNoise::PaperReal => s.push_str(", noise paper-real"),
        }
        if self.outlier_ratio > 0.0 {
            s.push_str(&format!(", outlier ratio {}", self.outlier_ratio));
        }
        if self.neighbour_field {
            s.push_str(", neighbour field");
        }
        if self.bystanders > 0 {
            s.push_str(&format!(", {} bystanders", self.bystanders));
        }
        match self.odom_noise {
            OdometryNoise::Paper => s.push_str("; odometry paper noise"),
            OdometryNoise::Drift => s.push_str(&format!(
                "; odometry scale error {} +-50 % random sign, yaw drift {} rad/s",
                self.odom_scale_error, self.odom_yaw_drift
            )),
        }
        let mut effects: Vec<String> = Vec::new();
        if self.slip_random > 0.0 || self.slip_backward != 0.0 {
            effects.push(format!(
                "foot slip {} m random, {} backward",
                self.slip_random, self.slip_backward
            ));
        }
        if self.kinematics_scale_error != 0.0 {
            effects.push(format!("leg scale error {}", self.kinematics_scale_error));
        }
        match self.gyro_scale_error {
            GyroScale::Typical(0.0) => {}
            GyroScale::Typical(x) => effects.push(format!("gyro scale error {x} drawn per axis")),
            GyroScale::PerAxis(v) => effects.push(format!("gyro scale error {v:?}")),
        }
        if self.gyro_bias_walk > 0.0 {
            effects.push(format!(
                "gyro bias walk {} rad/s/sqrt(s), x{} for {} s after impacts and {} s warm-up",
                self.gyro_bias_walk,
                self.gyro_bias_walk_boost,
                self.gyro_bias_walk_boost_time,
                self.imu_warmup
            ));
        }
        if self.frame_latency > 0.0 || self.frame_latency_jitter > 0.0 {
            effects.push(format!(
                "frame latency {} s + [0, {}] s",
                self.frame_latency, self.frame_latency_jitter
            ));
        }
        if self.range_scale_error != 0.0 {
            effects.push(format!("range scale error {}", self.range_scale_error));
        }
        if self.bearing_offset != 0.0 {
            effects.push(format!("bearing offset {} rad", self.bearing_offset));
        }
        if self.correlated_noise > 0.0 {
            effects.push(format!(
                "correlated noise {} of range, tau {} s",
                self.correlated_noise, self.correlated_noise_tau
            ));
        }
        if self.sway_roll > 0.0 || self.sway_pitch > 0.0 {
            effects.push(format!(
                "sway roll {} pitch {} rad",
                self.sway_roll, self.sway_pitch
            ));
        }
        if self.sway_yaw > 0.0 {
            effects.push(format!("sway yaw {} rad", self.sway_yaw));
        }
        if self.walk_yaw > 0.0 {
            effects.push(format!(
                "omnidirectional walking: torso yaw {} rad off the walking direction, period {} s",
                self.walk_yaw, self.walk_yaw_period
            ));
        }
        if self.camera_projection == CameraProjection::Ground {
            effects.push("ground-plane projection".into());
        }
        if self.other_robots > 0 {
            effects.push(format!(
                "{} other robots (false detection {})",
                self.other_robots, self.robot_false_detection
            ));
        }
        if !effects.is_empty() {
            s.push_str("; effects: ");
            s.push_str(&effects.join(", "));
        }
        if !self.raw_imu {
            s.push_str("; no raw imu");
        }
        s
    }
}

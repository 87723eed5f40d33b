//! The simulator options that `claploc sim`'s arguments ask for.

use super::values::{KidnapArg, NoiseArg, OdomNoiseArg, ProjectionArg, TrajectoryArg};
use super::{Args, defaults};
use claploc_sim::{
    CameraProjection, KidnapTarget, OdometryNoise, SimOptions, TrajectoryKind, VisionNoise,
};

impl Args {
    /// The simulator options these arguments ask for.
    pub fn options(&self) -> SimOptions {
        let trajectory = match self.trajectory {
            TrajectoryArg::Box => TrajectoryKind::Box,
            TrajectoryArg::C => TrajectoryKind::C,
            TrajectoryArg::X => TrajectoryKind::X,
            TrajectoryArg::Zigzag => TrajectoryKind::Zigzag,
            TrajectoryArg::Tour => TrajectoryKind::Tour,
            TrajectoryArg::Spin => TrajectoryKind::Spin,
            TrajectoryArg::Kidnap => TrajectoryKind::Kidnap,
            TrajectoryArg::Game => TrajectoryKind::Game,
        };
        let opts = SimOptions {
            seed: self.seed,
            field: self.field.clone(),
            trajectory,
            laps: self.laps,
            speed: self.speed,
            duration: self.duration,
            corner_radius: self.corner_radius,
            turn_rate: self.turn_rate,
            kidnap_at: self.kidnap_at,
            kidnap_target: match self.kidnap_to {
                KidnapArg::SameHalf => KidnapTarget::SameHalf,
                KidnapArg::OtherHalf => KidnapTarget::OtherHalf,
            },
            resets: self.resets,
            fall_at: self.fall_at,
            fall_heading_change: self.fall_heading_change,
            lie_duration: self.lie_duration,
            vision_hz: self.vision_hz,
            fov: self.fov_deg.to_radians(),
            max_range: self.max_range,
            miss_prob: self.miss_prob,
            max_landmarks: self.max_landmarks,
            head_pan_amplitude: self.head_pan_deg.to_radians(),
            head_pan_period: self.head_pan_period,
            look_down_every: self.look_down_every,
            look_down_duration: self.look_down_duration,
            noise: VisionNoise::Uniform {
                amp: self.noise_amp,
            },
            outlier_ratio: self.outlier_ratio,
            neighbour_field: self.neighbour_field,
            bystanders: self.bystanders,
            raw_imu: !self.no_raw_imu,
            gyro_noise: self.gyro_noise,
            accel_noise: self.accel_noise,
            gyro_bias: self.gyro_bias,
            accel_bias: self.accel_bias,
            kinematics_noise: self.kinematics_noise,
            odom_noise: match self.odom_noise {
                OdomNoiseArg::Drift => OdometryNoise::Drift,
                OdomNoiseArg::Paper => OdometryNoise::Paper,
            },
            odom_step_noise_xy: self.odom_step_noise_xy,
            odom_step_noise_theta: self.odom_step_noise_theta,
            odometry_hz: self.odometry_hz,
            truth_hz: self.truth_hz,
            body_height: self.body_height,
            bob_amplitude: self.bob_amplitude,
            step_period: self.step_period,
            initial_pose: !self.no_initial_pose,
            ..defaults()
        };
        let opts = self.effects(opts);
        if self.noiseless {
            let keep_outliers = (opts.outlier_ratio, opts.neighbour_field, opts.bystanders);
            let mut o = opts.noiseless();
            // --noiseless removes sensor noise; false detections asked for stay
            (o.outlier_ratio, o.neighbour_field, o.bystanders) = keep_outliers;
            o
        } else {
            opts
        }
    }
}

impl Args {
    /// The realistic presets asked for, then every option given explicitly.
    fn effects(&self, mut o: SimOptions) -> SimOptions {
        if self.realistic || self.realistic_odometry {
            o = o.realistic_odometry();
        }
        if self.realistic || self.realistic_camera {
            o = o.realistic_camera();
        }
        fn set<T: Copy>(dst: &mut T, v: Option<T>) {
            if let Some(v) = v {
                *dst = v;
            }
        }
        if let Some(n) = self.noise {
            o.noise = match n {
                NoiseArg::None => VisionNoise::None,
                NoiseArg::Uniform => VisionNoise::Uniform {
                    amp: self.noise_amp,
                },
                NoiseArg::PaperReal => VisionNoise::PaperReal,
            };
        }
        set(&mut o.odom_scale_error, self.odom_scale_error);
        set(&mut o.odom_yaw_drift, self.odom_yaw_drift);
        set(&mut o.slip_random, self.slip_random);
        set(&mut o.slip_backward, self.slip_backward);
        set(&mut o.kinematics_scale_error, self.kinematics_scale_error);
        set(&mut o.gyro_scale_error, self.gyro_scale_error);
        set(
            &mut o.gyro_bias_walk,
            self.gyro_bias_walk.map(deg_per_s_sqrt_h),
        );
        set(&mut o.gyro_bias_walk_boost, self.gyro_bias_walk_boost);
        set(
            &mut o.gyro_bias_walk_boost_time,
            self.gyro_bias_walk_boost_time,
        );
        set(&mut o.imu_warmup, self.imu_warmup);
        set(&mut o.frame_latency, self.frame_latency);
        set(&mut o.frame_latency_jitter, self.frame_latency_jitter);
        set(&mut o.range_scale_error, self.range_scale_error);
        set(
            &mut o.bearing_offset,
            self.bearing_offset_deg.map(f64::to_radians),
        );
        set(&mut o.correlated_noise, self.correlated_noise);
        set(&mut o.correlated_noise_tau, self.correlated_noise_tau);
        set(&mut o.sway_roll, self.sway_roll_deg.map(f64::to_radians));
        set(&mut o.sway_pitch, self.sway_pitch_deg.map(f64::to_radians));
        set(&mut o.sway_yaw, self.sway_yaw_deg.map(f64::to_radians));
        set(&mut o.walk_yaw, self.walk_yaw_deg.map(f64::to_radians));
        set(&mut o.walk_yaw_period, self.walk_yaw_period);
        if let Some(p) = self.camera_projection {
            o.camera_projection = match p {
                ProjectionArg::Stereo => CameraProjection::Stereo,
                ProjectionArg::Ground => CameraProjection::Ground,
            };
        }
        set(&mut o.other_robots, self.other_robots);
        set(&mut o.robot_false_detection, self.robot_false_detection);
        o
    }
}

/// deg/s/sqrt(h) in rad/s/sqrt(s).
fn deg_per_s_sqrt_h(x: f64) -> f64 {
    x.to_radians() / 60.0
}

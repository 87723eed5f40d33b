//! Everything a simulated scenario is made of, with documented defaults:
//! the option kinds (`kinds.rs`), the options and their presets (here), their
//! checks (`validate.rs`) and their one-line summary (`describe.rs`).

mod describe;
mod kinds;
mod validate;

pub use kinds::{
    CameraProjection, GyroScale, IMU_HZ, KidnapTarget, OdometryNoise, REALISTIC_GYRO_BIAS_WALK,
    ROBOT_RADIUS, ROBOT_SPEED, TrajectoryKind, VisionNoise,
};
pub use validate::SimError;

use rt_config::{FieldDimensions, VisionConfig};

/// Arc length over which the omnidirectional walking's yaw fades in at the
/// start of a walk and out at its end, m ([`SimOptions::walk_yaw`]).
pub const WALK_YAW_FADE_M: f64 = 1.5;

/// A scenario's parameters. [`SimOptions::default`] is the paper-like box:
/// 3 laps at 0.3 m/s on the adult-size field, 40 Hz camera with a 110 degree
/// view, uniform +-0.5 m landmark noise, no false detections, raw IMU.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Seed of every random choice. Default 1.
    pub seed: u64,
    /// Field preset name (`adult-size`, `kid-size`, `spl`). Default `adult-size`.
    pub field: String,
    /// The route. Default [`TrajectoryKind::Box`].
    pub trajectory: TrajectoryKind,
    /// Laps of the route (ignored when `duration` is given: the route then
    /// repeats until the end). Default 3.
    pub laps: u32,
    /// Walking speed, m/s. Default 0.3 (the paper).
    pub speed: f64,
    /// Scenario length, s; `None`: the route's laps plus 1 s standing. Default `None`.
    pub duration: Option<f64>,
    /// Radius of the rounded path corners, m (shrunk where the legs are short):
    /// the path leaves a corner's point aside, by `r (1 / sin(a / 2) - 1)` for
    /// a corner of interior angle `a` (0.207 m at 90 degrees: the box passes
    /// that far inside each penalty-area corner). Corners turning more than
    /// 135 degrees are a stop and a turn in place instead. Default 0.5.
    pub corner_radius: f64,
    /// Time to accelerate from rest to `speed` and back, s (cosine ramp, peak
    /// acceleration `pi/2 * speed / ramp`). Default 1.0.
    pub accel_time: f64,
    /// Peak yaw rate of a turn in place, rad/s. Default 1.0.
    pub turn_rate: f64,
    /// Height of the body (IMU) origin above the ground, m. Default 0.75.
    pub body_height: f64,
    /// Vertical bob of the body while walking, m peak (0: none). Default 0.01.
    pub bob_amplitude: f64,
    /// Duration of one step (one foot's swing plus double support), s. Default 0.5.
    pub step_period: f64,
    /// Share of each step with both feet on the ground. Default 0.2.
    pub double_support: f64,
    /// Lateral distance between the feet, m. Default 0.2.
    pub foot_spacing: f64,
    /// Swing foot apex height, m. Default 0.05.
    pub step_height: f64,
    /// Kidnap: when the robot is picked up, s (the truth jumps at the first
    /// tick at or after it). The box walk is cut early enough for the robot
    /// to stop and stand at least 1 s before; before 1 s it is picked up at
    /// 1 s (it stands from the start), and a fall before it delays it by the
    /// fall. `None`: half of `duration` if given, else 1 s after `laps` box
    /// laps. Default `None`.
    pub kidnap_at: Option<f64>,
    /// Kidnap: where it is put down. Default [`KidnapTarget::OtherHalf`].
    pub kidnap_target: KidnapTarget,
    /// Write the `reset` records the simulated situation implies, at the
    /// first tick at or after it: the kidnap's put-down pose as a referee
    /// placement (`SET_POSE`), and the game's resets
    /// ([`TrajectoryKind::Game`]: `OWN_HALF` in INITIAL, `SET_POSE` to the
    /// kickoff pose in SET, `SET_POSE` to both sideline poses when the
    /// penalty ends, `OWN_HALF` after half time). Default false (an
    /// unannounced kidnap).
    pub resets: bool,
    /// Time of a fall, s (`None`: no fall). The robot stumbles to a stop, falls
    /// forward (tilt 80 degrees), lies `lie_duration` seeing nothing, gets up,
    /// and turns back onto its route. Default `None`.
    pub fall_at: Option<f64>,
    /// Heading change while lying, rad: the robot slips; the truth shows it,
    /// IMU, kinematics and odometry do not. Default 0.
    pub fall_heading_change: f64,
    /// Time spent lying, s. Default 2.0.
    pub lie_duration: f64,
    /// Camera frame rate, Hz (frames are put on the 500 Hz grid). Default 40.
    pub vision_hz: f64,
    /// Horizontal field of view, rad. Default 110 degrees (ZED 2i).
    pub fov: f64,
    /// Farthest detection, m. Default 8 (the end of the paper's error bands;
    /// stereo depth of a head-height camera is poor beyond).
    pub max_range: f64,
    /// Probability that a visible feature is not detected in a frame. Default 0.05.
    pub miss_prob: f64,
    /// Detections kept per frame, closest first (the paper's YOLO node: 7).
    /// The cap is on what the camera really sees: our field's landmarks, the
    /// neighbouring field's and the bystanders compete for it; the random
    /// false detections of [`SimOptions::outlier_ratio`] are appended after
    /// it. Default 7.
    pub max_landmarks: usize,
    /// Head pan amplitude, rad (camera yaw relative to the body is
    /// `amp * sin(2 pi t / period)`; observations stay in the body frame). Default 30 degrees.
    pub head_pan_amplitude: f64,
    /// Head pan period, s. Default 6.
    pub head_pan_period: f64,
    /// A look-down period (kicking) starts every this many s (0: never). Default 20.
    pub look_down_every: f64,
    /// Length of each look-down period, s; frames then hold no landmarks. Default 1.
    pub look_down_duration: f64,
    /// Landmark position error. Default uniform +-0.5 m.
    pub noise: VisionNoise,
    /// The vision error bands used by [`VisionNoise::PaperReal`]. Default the config's.
    pub vision: VisionConfig,
    /// False detections per real detection of a frame (0 to 5; the paper
    /// tests 0.2 to 1.2), at random places in the view with random labels,
    /// appended after the cap as in the paper's robustness test (5 real
    /// detections at 1.0: 5 false ones added). A frame with `n` of our
    /// field's landmarks gets `ratio * n` of them, stochastically rounded
    /// (the long-run mean is exact). Neighbour-field and bystander
    /// detections are not counted in `n`. A frame then holds up to
    /// [`SimOptions::max_frame_detections`]. Default 0.
    pub outlier_ratio: f64,
    /// A neighbouring field's landmarks beside ours (shifted along +y by the
    /// field width plus two borders). Default false.
    pub neighbour_field: bool,
    /// Persistent false features fixed in the world (people, robots, ads),
    /// random places in the playing area, random labels. Default 0.
    pub bystanders: usize,
    /// Write raw IMU and kinematics records. Default true.
    pub raw_imu: bool,
    /// Gyro white noise, rad/s per sample (1 sigma; the density is this / sqrt(500 Hz)). Default 0.002.
    pub gyro_noise: f64,
    /// Accelerometer white noise, m/s^2 per sample (1 sigma; density this / sqrt(500 Hz)). Default 0.02.
    pub accel_noise: f64,
    /// Gyro bias bound, rad/s: each axis' constant bias is uniform in +-this. Default 0.002.
    pub gyro_bias: f64,
    /// Accelerometer bias bound, m/s^2, per axis as above. Default 0.05.
    pub accel_bias: f64,
    /// Foot position noise, m per axis (1 sigma; also written as `cov`). Default 0.003.
    pub kinematics_noise: f64,
    /// Odometry error preset. Default [`OdometryNoise::Drift`].
    pub odom_noise: OdometryNoise,
    /// Odometry scale error, typical magnitude: each run draws its own from
    /// the seed, magnitude uniform within +-50 % of `|this|`, sign random
    /// (0.03: the odometry reports 1.015 to 1.045 or 0.955 to 0.985 times
    /// the distance walked; [`crate::Simulator::odometry_scale_error`] and
    /// the header say which). 0: none. Default 0.03.
    pub odom_scale_error: f64,
    /// Odometry yaw drift, rad/s. Default 0.002.
    pub odom_yaw_drift: f64,
    /// Uniform +-noise added to each odometry increment's x and y, m (one
    /// increment per odometry record). Default 0.
    pub odom_step_noise_xy: f64,
    /// Uniform +-noise added to each odometry increment's heading, rad. Default 0.
    pub odom_step_noise_theta: f64,
    /// Odometry record rate, Hz (a divisor of 500). Default 100.
    pub odometry_hz: u32,
    /// Truth record rate, Hz (a divisor of 500). Default 100.
    pub truth_hz: u32,
    /// Write the true pose at t = 0 into the header. Default true.
    pub initial_pose: bool,

    // ---- proprioception effects (docs/simulator-effects.md); all off by default ----
    /// Random stance-foot slip, m, 1 sigma per horizontal axis per stance: each
    /// stance foot slides by a random world-frame vector during its stance
    /// (the truth and the IMU do not move; the kinematics report the sliding
    /// foot in contact). Default 0.
    pub slip_random: f64,
    /// Systematic backward slide of a stance foot as a share of the body's
    /// travel while the foot is on the ground: leg odometry over-reads the
    /// distance walked by this share. Default 0.
    pub slip_backward: f64,
    /// Leg kinematics scale error `e`: every reported foot position is
    /// `(1 + e)` times the true one (link lengths, joint offsets). Default 0.
    pub kinematics_scale_error: f64,
    /// Gyro scale factor error. Default none.
    pub gyro_scale_error: GyroScale,
    /// Gyro bias random walk, rad/s/sqrt(s) (0.3 deg/s/sqrt(h) is
    /// 8.73e-5). Default 0.
    pub gyro_bias_walk: f64,
    /// Multiplier of the bias random walk's rate after impacts (foot strikes,
    /// falls) and while the IMU warms up (>= 1). Default 1.
    pub gyro_bias_walk_boost: f64,
    /// How long after each impact the boost lasts, s. Default 0.1.
    pub gyro_bias_walk_boost_time: f64,
    /// The IMU warms up for this long from the start, s, with the boosted
    /// bias walk. Default 0.
    pub imu_warmup: f64,
    // ---- camera effects ----
    /// Fixed frame latency, s: a frame is stamped this long after its
    /// exposure (its detections are those of the exposure time). Default 0.
    pub frame_latency: f64,
    /// Frame latency jitter, s: uniform extra delay in [0, this] per frame
    /// (shorter than the frame period, so frames stay in order). Default 0.
    pub frame_latency_jitter: f64,
    /// Range scale error `k` of the detections: points are `(1 + k)` times
    /// as far as they are. Default 0.
    pub range_scale_error: f64,
    /// Camera yaw calibration error, rad: detections rotated by this about
    /// the camera (positive: to the left). Default 0.
    pub bearing_offset: f64,
    /// Correlated detection noise, 1 sigma per axis as a share of the range:
    /// a first-order Gauss-Markov process per feature. Default 0.
    pub correlated_noise: f64,
    /// Time constant of the correlated noise, s. Default 0.3.
    pub correlated_noise_tau: f64,
    /// Torso roll sway amplitude while walking, rad (toward the stance
    /// foot, one cycle per two steps). Default 0.
    pub sway_roll: f64,
    /// Torso pitch sway amplitude while walking, rad (one cycle per step). Default 0.
    pub sway_pitch: f64,
    /// Torso yaw sway amplitude while walking, rad (one cycle per two
    /// steps, a quarter cycle behind the roll, so its rate peaks with the
    /// roll). Not part of `--realistic`. Default 0.
    pub sway_yaw: f64,
    /// Omnidirectional walking: the torso faces `walk_yaw` times
    /// `sin(2 pi t / walk_yaw_period)` off the direction of walking, rad
    /// (a humanoid that sidesteps and walks diagonally while it faces the
    /// ball or a goal), faded in over the first and out over the last
    /// [`WALK_YAW_FADE_M`] of each walk, so it stands and turns in place
    /// facing along the route. Not part of `--realistic`. Default 0.
    pub walk_yaw: f64,
    /// Period of the omnidirectional walking's yaw, s. Default 20.
    pub walk_yaw_period: f64,
    /// How detections are put on the ground. Default [`CameraProjection::Stereo`].
    pub camera_projection: CameraProjection,
    /// Other robots walking on the field: they hide the features behind
    /// them and their feet give false X and T detections. Default 0.
    pub other_robots: usize,
    /// Probability that a visible other robot's feet give a false detection
    /// in a frame. Default 0.3.
    pub robot_false_detection: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            field: "adult-size".to_string(),
            trajectory: TrajectoryKind::Box,
            laps: 3,
            speed: 0.3,
            duration: None,
            corner_radius: 0.5,
            accel_time: 1.0,
            turn_rate: 1.0,
            body_height: 0.75,
            bob_amplitude: 0.01,
            step_period: 0.5,
            double_support: 0.2,
            foot_spacing: 0.2,
            step_height: 0.05,
            kidnap_at: None,
            kidnap_target: KidnapTarget::OtherHalf,
            resets: false,
            fall_at: None,
            fall_heading_change: 0.0,
            lie_duration: 2.0,
            vision_hz: 40.0,
            fov: 110f64.to_radians(),
            max_range: 8.0,
            miss_prob: 0.05,
            max_landmarks: 7,
            head_pan_amplitude: 30f64.to_radians(),
            head_pan_period: 6.0,
            look_down_every: 20.0,
            look_down_duration: 1.0,
            noise: VisionNoise::Uniform { amp: 0.5 },
            vision: VisionConfig::default(),
            outlier_ratio: 0.0,
            neighbour_field: false,
            bystanders: 0,
            raw_imu: true,
            gyro_noise: 0.002,
            accel_noise: 0.02,
            gyro_bias: 0.002,
            accel_bias: 0.05,
            kinematics_noise: 0.003,
            odom_noise: OdometryNoise::Drift,
            odom_scale_error: 0.03,
            odom_yaw_drift: 0.002,
            odom_step_noise_xy: 0.0,
            odom_step_noise_theta: 0.0,
            odometry_hz: 100,
            truth_hz: 100,
            initial_pose: true,
            slip_random: 0.0,
            slip_backward: 0.0,
            kinematics_scale_error: 0.0,
            gyro_scale_error: GyroScale::Typical(0.0),
            gyro_bias_walk: 0.0,
            gyro_bias_walk_boost: 1.0,
            gyro_bias_walk_boost_time: 0.1,
            imu_warmup: 0.0,
            frame_latency: 0.0,
            frame_latency_jitter: 0.0,
            range_scale_error: 0.0,
            bearing_offset: 0.0,
            correlated_noise: 0.0,
            correlated_noise_tau: 0.3,
            sway_roll: 0.0,
            sway_pitch: 0.0,
            sway_yaw: 0.0,
            walk_yaw: 0.0,
            walk_yaw_period: 20.0,
            camera_projection: CameraProjection::Stereo,
            other_robots: 0,
            robot_false_detection: 0.3,
        }
    }
}

impl SimOptions {
    /// Every option set to make exact data: no sensor noise, bias, drift,
    /// misses, or false detections (the route and camera geometry unchanged).
    pub fn noiseless(mut self) -> Self {
        self.noise = VisionNoise::None;
        self.miss_prob = 0.0;
        self.outlier_ratio = 0.0;
        self.neighbour_field = false;
        self.bystanders = 0;
        self.gyro_noise = 0.0;
        self.accel_noise = 0.0;
        self.gyro_bias = 0.0;
        self.accel_bias = 0.0;
        self.kinematics_noise = 0.0;
        self.odom_noise = OdometryNoise::Drift;
        self.odom_scale_error = 0.0;
        self.odom_yaw_drift = 0.0;
        self.odom_step_noise_xy = 0.0;
        self.odom_step_noise_theta = 0.0;
        self.slip_random = 0.0;
        self.slip_backward = 0.0;
        self.kinematics_scale_error = 0.0;
        self.gyro_scale_error = GyroScale::Typical(0.0);
        self.gyro_bias_walk = 0.0;
        self.range_scale_error = 0.0;
        self.bearing_offset = 0.0;
        self.correlated_noise = 0.0;
        self.other_robots = 0;
        self
    }

    /// The proprioception effects of a real humanoid on artificial turf, at
    /// the magnitudes of docs/simulator-effects.md: foot slip, leg scale
    /// error, gyro scale error and bias walk (boosted after impacts and
    /// while warming up). The abstract odometry scale error and yaw drift
    /// are set to 0: the physical effects replace them.
    pub fn realistic_odometry(mut self) -> Self {
        self.slip_random = 0.01;
        self.slip_backward = 0.03;
        self.kinematics_scale_error = 0.02;
        self.gyro_scale_error = GyroScale::Typical(0.01);
        self.gyro_bias_walk = REALISTIC_GYRO_BIAS_WALK;
        self.gyro_bias_walk_boost = 5.0;
        self.gyro_bias_walk_boost_time = 0.1;
        self.imu_warmup = 60.0;
        self.odom_scale_error = 0.0;
        self.odom_yaw_drift = 0.0;
        self
    }

    /// The camera effects of a real stereo camera and detector on a humanoid,
    /// at the magnitudes of docs/simulator-effects.md: latency, range scale,
    /// yaw offset, correlated noise, body sway, three other robots, and the
    /// paper's measured range-dependent error bands as the white noise.
    pub fn realistic_camera(mut self) -> Self {
        self.frame_latency = 0.04;
        self.frame_latency_jitter = 0.01;
        self.range_scale_error = 0.03;
        self.bearing_offset = 1f64.to_radians();
        self.correlated_noise = 0.02;
        self.correlated_noise_tau = 0.3;
        self.sway_roll = 2f64.to_radians();
        self.sway_pitch = 1f64.to_radians();
        self.camera_projection = CameraProjection::Stereo;
        self.other_robots = 3;
        self.robot_false_detection = 0.3;
        self.noise = VisionNoise::PaperReal;
        self
    }

    /// Both [`SimOptions::realistic_odometry`] and [`SimOptions::realistic_camera`].
    pub fn realistic(self) -> Self {
        self.realistic_odometry().realistic_camera()
    }

    /// True when any proprioception effect changes what the legs or the
    /// gyro report (slip, leg scale, gyro scale, bias walk).
    pub fn walking_errors(&self) -> bool {
        self.slip_random > 0.0
            || self.slip_backward != 0.0
            || self.kinematics_scale_error != 0.0
            || !self.gyro_scale_error.is_none()
            || self.gyro_bias_walk > 0.0
    }

    /// The field's dimensions.
    pub fn field_dimensions(&self) -> Result<FieldDimensions, SimError> {
        FieldDimensions::preset(&self.field).ok_or_else(|| {
            SimError::new(
                "field",
                format!(
                    "unknown field {:?} (expected one of {})",
                    self.field,
                    FieldDimensions::PRESET_NAMES.join(", ")
                ),
            )
        })
    }

    /// The most detections a camera frame can hold: the cap's
    /// `max_landmarks` real ones plus the false detections appended for them
    /// (`ceil(outlier_ratio * max_landmarks)`, the stochastic rounding's
    /// upper end). With false detections, [`SimOptions::validate`] keeps it
    /// within a landmark frame's capacity
    /// ([`MAX_LANDMARKS`](shared_types::MAX_LANDMARKS)); a localizer that
    /// should see every appended false detection needs a cap
    /// (`clap.max_landmarks`) of at least this.
    pub fn max_frame_detections(&self) -> usize {
        let extra = (self.outlier_ratio * self.max_landmarks as f64 - 1e-9).ceil();
        self.max_landmarks
            .saturating_add(if extra > 0.0 { extra as usize } else { 0 })
    }
}

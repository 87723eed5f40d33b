//! The kinds of option: routes, noise models, and the fixed rates and sizes.

/// The IMU and kinematics rate, Hz. Fixed: the motion is defined on this grid.
pub const IMU_HZ: u32 = 500;

/// The `--realistic` gyro bias random walk: 0.3 deg/s/sqrt(h) in rad/s/sqrt(s).
pub const REALISTIC_GYRO_BIAS_WALK: f64 = 0.3 * std::f64::consts::PI / 180.0 / 60.0;

/// The route the robot walks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrajectoryKind {
    /// The rectangle through the right penalty area's corners (the paper's simulation).
    Box,
    /// A C shape in the right half, walked there and back (paper trajectory 1).
    C,
    /// A bow tie (two diagonals joined by two sides) in the right half (paper trajectory 2).
    X,
    /// A zigzag across the right half, walked there and back (paper trajectory 3).
    Zigzag,
    /// A loop over the whole field, through both halves and past the centre.
    Tour,
    /// A square in the right half with a full turn in place at every corner.
    Spin,
    /// Box laps, then the robot is picked up and put down elsewhere (truth
    /// jumps; odometry, IMU and kinematics do not see it) and walks a
    /// rectangle there.
    Kidnap,
    /// A scripted match, as the GameController runs it: the robot stands
    /// at its own half's sideline (INITIAL), walks to its kickoff pose
    /// (READY), stands (SET), walks through both halves (PLAYING), is
    /// penalized (picked up and put on the sideline beside the own penalty
    /// mark, on the nearer side), walks back in when the penalty ends, and
    /// after half time starts again from the other sideline of its own
    /// half and walks to the kickoff pose. With `resets` the scenario
    /// carries the resets the GameController listener sends for it.
    Game,
}

impl TrajectoryKind {
    /// Every kind with its command-line name.
    pub const ALL: [(TrajectoryKind, &'static str); 8] = [
        (TrajectoryKind::Box, "box"),
        (TrajectoryKind::C, "c"),
        (TrajectoryKind::X, "x"),
        (TrajectoryKind::Zigzag, "zigzag"),
        (TrajectoryKind::Tour, "tour"),
        (TrajectoryKind::Spin, "spin"),
        (TrajectoryKind::Kidnap, "kidnap"),
        (TrajectoryKind::Game, "game"),
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(k, _)| *k == self)
            .map(|(_, n)| *n)
            .unwrap_or("box")
    }

    /// The kind of a command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(k, _)| *k)
    }
}

/// Where a kidnapped robot is put down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KidnapTarget {
    /// In the right half, between the centre circle and the penalty area.
    SameHalf,
    /// In the left half (not the mirror pose of where it was picked up, which
    /// no landmark-based method could tell apart).
    OtherHalf,
}

/// The landmark position error model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VisionNoise {
    /// Exact observations.
    None,
    /// Uniform +-`amp` m on each body axis (the paper's simulation: 0.5).
    Uniform {
        /// Half width, m.
        amp: f64,
    },
    /// The paper's range-dependent error (the bands of
    /// [`rt_config::VisionConfig`]): uniform +-`share(range) * range` on each axis.
    PaperReal,
}

/// Odometry error presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryNoise {
    /// Scale error and yaw drift from
    /// [`SimOptions::odom_scale_error`](super::SimOptions::odom_scale_error)
    /// and [`SimOptions::odom_yaw_drift`](super::SimOptions::odom_yaw_drift),
    /// per-step noise from the step options.
    Drift,
    /// The paper's simulation: uniform +-0.02 m per axis and +-0.02 rad added
    /// to the odometry every 10 ms, no scale error or drift.
    Paper,
}

/// Gyro scale factor error: `gyro = (1 + s_i) w_i + ...` on each axis `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GyroScale {
    /// Each axis draws its own from the seed: magnitude uniform within
    /// +-50 % of `|this|`, sign random (as the odometry scale error). 0: none.
    Typical(f64),
    /// These three (x, y, z), exactly.
    PerAxis([f64; 3]),
}

impl GyroScale {
    /// True when no axis has a scale error.
    pub fn is_none(&self) -> bool {
        match *self {
            GyroScale::Typical(s) => s == 0.0,
            GyroScale::PerAxis(v) => v == [0.0; 3],
        }
    }
}

/// How the detector turns a camera measurement into a point on the ground
/// (what the torso's roll, pitch and height do to it; docs/simulator-effects.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraProjection {
    /// Stereo depth: the measured 3-D point in the camera frame is rotated
    /// with the nominal (level) attitude and its height dropped. A tilt
    /// `beta` moves a point by about `h * beta`; the height does not enter.
    Stereo,
    /// Monocular ground plane: the pixel's ray, rotated with the nominal
    /// (level) attitude, is intersected with the ground at the nominal
    /// camera height. A tilt moves a point at range `r` by about
    /// `r^2 / h * beta`, a height error `dh` by `r * dh / h`.
    Ground,
}

/// Radius of another robot as an obstacle to the view, m (an adult-size
/// humanoid's torso is about 0.5 m wide; engineering estimate).
pub const ROBOT_RADIUS: f64 = 0.25;
/// Walking speed of the other robots, m/s (engineering estimate).
pub const ROBOT_SPEED: f64 = 0.2;

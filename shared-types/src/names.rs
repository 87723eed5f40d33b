//! Service names. Every process opens services by these names only, so a
//! typo is a compile error, not a silently unconnected port.
//!
//! Each data service `X` is paired with an event service `X/notify` that the
//! publisher notifies after sending, so readers can wait on a WaitSet.

/// Raw IMU samples (robot, simulator or replay).
pub const IMU: &str = "claploc/imu";
/// Raw leg kinematics with contact.
pub const KINEMATICS: &str = "claploc/kinematics";
/// Landmark frames published directly by a vision process (validated by intake).
pub const DETECTIONS: &str = "claploc/detections";
/// Validated landmark frames from intake.
pub const LANDMARKS: &str = "claploc/landmarks";
/// InEKF odometry.
pub const ODOMETRY: &str = "claploc/odometry";
/// Per-frame pair hypotheses from clap-local.
pub const HYPOTHESES: &str = "claploc/hypotheses";
/// Local cluster estimates from clap-local.
pub const LOCAL_ESTIMATE: &str = "claploc/local-estimate";
/// Global verifier estimates.
pub const GLOBAL_ESTIMATE: &str = "claploc/global-estimate";
/// Fused pose for planners.
pub const POSE: &str = "claploc/pose";
/// A subsample of fusion's particles, for viewers.
pub const PARTICLES: &str = "claploc/particles";
/// Reset requests from outside.
pub const RESET: &str = "claploc/reset";
/// Health reports of every service.
pub const HEALTH: &str = "claploc/health";
/// The camera's online calibration from clap-local.
pub const CALIBRATION: &str = "claploc/calibration";
/// Ground truth (simulator only; never read by the localizer).
pub const TRUTH: &str = "claploc/truth";

/// Progress reports of the services in a lockstep replay
/// (`runtime.lockstep`).
pub const PROGRESS: &str = "claploc/progress";

/// The services a [`Progress`](crate::Progress) report counts, in the order
/// of its arrays: the pipeline's own topics, inputs to outputs.
pub const COUNTED: [&str; 10] = [
    IMU,
    KINEMATICS,
    DETECTIONS,
    LANDMARKS,
    ODOMETRY,
    HYPOTHESES,
    LOCAL_ESTIMATE,
    GLOBAL_ESTIMATE,
    POSE,
    RESET,
];

/// The position of service `name` in [`COUNTED`].
pub fn counted_index(name: &str) -> Option<usize> {
    COUNTED.iter().position(|n| *n == name)
}

/// Suffix of the event service paired with each data service.
pub const NOTIFY_SUFFIX: &str = "/notify";

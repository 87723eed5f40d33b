//! A simulated humanoid on a RoboCup field, writing scenario files
//! (`docs/scenario-format.md`) or stepping in real time for the live demo.
//!
//! # Motion model (exact in the discrete sense)
//!
//! The robot's motion is planned in closed form ([`SimOptions::trajectory`]:
//! lines and tangent arcs walked with cosine speed ramps, turns in place,
//! falls pivoting about the feet) and sampled on the 500 Hz grid
//! `t_k = k / 500`. The true state `(R_k, p_k, v_k)` and the IMU sample `k`
//! (gyro `w_k`, specific force `a_k`, body frame, written at `t_k`) are
//! defined together so that the exact integration of the sample held
//! constant over `[t_k, t_{k+1}]` (zero-order hold, what the InEKF and the
//! reference implementation integrate) reproduces the true states to
//! rounding, with `dt = 0.002 s`, `g = (0, 0, -9.81)` and `phi_k = w_k dt`:
//!
//! ```text
//! R_{k+1} = R_k Exp(phi_k)
//! v_{k+1} = v_k + (R_k Gamma_1(phi_k) a_k + g) dt
//! p_{k+1} = p_k + v_k dt + (R_k Gamma_2(phi_k) a_k + g / 2) dt^2
//! ```
//!
//! (`Gamma_m(phi) = sum_n [phi]x^n / (n + m)!`: `Gamma_1` is the integral
//! of the rotation over the step, `Gamma_2` its double integral.) To get
//! there, the planned attitude and velocity are sampled at `t_{k+1}` and the
//! IMU is backed out of consecutive states: `w_k = Log(R_k^T R_{k+1}) / dt`,
//! `a_k = Gamma_1(phi_k)^-1 R_k^T ((v_{k+1} - v_k) / dt - g)`; the position
//! is the double integral above (so it differs from the planned path by
//! micrometres, never the other way round). Truth records (100 Hz) are the
//! planar part of `(R_k, p_k)`: the body origin on the ground plane and the
//! heading of the body x axis.
//!
//! Leg kinematics (500 Hz, the IMU's timestamps): two feet alternate stance
//! with double support; a stance foot is fixed at a world point `d` and
//! reported as `R_k^T (d - p_k)`, exactly (unless it slips, below). A swing
//! foot has `contact: false`.
//!
//! Unfelt motion (a kidnap, a slip while lying after a fall) is a world
//! transform applied between two ticks while the robot is at rest: IMU,
//! kinematics and odometry see nothing, the truth jumps.
//!
//! # Camera
//!
//! Frames at [`SimOptions::vision_hz`] (put on the 500 Hz grid), landmarks
//! visible within [`SimOptions::max_range`] and the field of view around the
//! scanning head, each missed with [`SimOptions::miss_prob`], with the chosen
//! [`VisionNoise`]. The cap ([`SimOptions::max_landmarks`], closest first,
//! the detector node's limit) applies to what the camera really sees: our
//! field's landmarks, a neighbouring field's, bystanders. The random false
//! detections of [`SimOptions::outlier_ratio`] are appended after it, as in
//! the paper's robustness test: the ratio times the frame's kept detections
//! of our field (stochastically rounded, so the long-run mean is exact).
//!
//! # Real-robot effects
//!
//! Off by default, each its own option (docs/simulator-effects.md has the
//! models, their equations and where the `--realistic` magnitudes come
//! from): stance-foot slip ([`SimOptions::slip_random`],
//! [`SimOptions::slip_backward`]: the foot slides in the world, the truth and
//! the IMU do not move), leg scale ([`SimOptions::kinematics_scale_error`]),
//! gyro scale ([`SimOptions::gyro_scale_error`]) and bias random walk
//! boosted after impacts and while warming up ([`SimOptions::gyro_bias_walk`]);
//! the odometry records carry the same walking errors. Camera: frame latency
//! ([`SimOptions::frame_latency`]: detections of the exposure, stamped on
//! arrival), range scale and yaw offset, per-feature Gauss-Markov noise,
//! torso sway in the attitude with the detector's level ground projection
//! ([`SimOptions::camera_projection`]), and other robots that hide features
//! and give false X and T detections ([`SimOptions::other_robots`]).
//! [`SimOptions::realistic`] turns them all on.
//!
//! # Use
//!
//! A file: `write_scenario(Simulator::new(opts)?, BufWriter::new(file))`. In
//! real time, call [`Simulator::advance_to`] with the elapsed time; it emits
//! every record up to then, identical to the file's:
//!
//! ```
//! use claploc_sim::{SimOptions, Simulator};
//! use scenario::Record;
//!
//! let opts = SimOptions { duration: Some(2.0), ..SimOptions::default() };
//! let mut sim = Simulator::new(opts).unwrap();
//! let (mut imu, mut frames) = (0, 0);
//! sim.advance_to(0.5, &mut |r| match r {
//!     Record::Imu { .. } => imu += 1,
//!     Record::Landmarks { .. } => frames += 1,
//!     _ => {}
//! });
//! assert_eq!(imu, 251); // t = 0, 0.002, ..., 0.5
//! assert_eq!(frames, 21); // 40 Hz, from t = 0
//! assert!(!sim.finished());
//! ```
#![warn(missing_docs)]

mod camera;
mod gait;
mod options;
mod path;
mod route;
mod simulator;
pub mod so3;
mod timeline;

pub use camera::DetectionStats;
pub use options::{
    CameraProjection, GyroScale, IMU_HZ, KidnapTarget, OdometryNoise, REALISTIC_GYRO_BIAS_WALK,
    ROBOT_RADIUS, ROBOT_SPEED, SimError, SimOptions, TrajectoryKind, VisionNoise,
};
pub use simulator::{GRAVITY, ODOMETRY_SCALE_SPREAD, Simulator, TrueState};

use scenario::{Scenario, ScenarioWriter};
use std::io::{self, Write};

/// Runs a scenario to the end and collects it in memory.
pub fn generate(opts: &SimOptions) -> Result<Scenario, SimError> {
    let mut sim = Simulator::new(opts.clone())?;
    let mut s = Scenario::new(sim.header());
    sim.run_to_end(&mut |r| s.push(r.clone()));
    Ok(s)
}

/// Streams a whole scenario (header, then every record) to `out`, one line
/// at a time; give it a `BufWriter`. Returns the writer, flushed.
pub fn write_scenario<W: Write>(mut sim: Simulator, out: W) -> io::Result<W> {
    let mut w = ScenarioWriter::new(out, &sim.header())?;
    let mut result = Ok(());
    sim.run_to_end(&mut |r| {
        if result.is_ok() {
            result = w.write(r);
        }
    });
    result?;
    w.finish()
}

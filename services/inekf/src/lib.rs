//! claploc's contact-aided invariant EKF: the 500 Hz odometry that carries
//! the pose between camera frames.
//!
//! A right-invariant EKF on SE_{2+K}(3) after Hartley, Ghaffari, Eustice and
//! Grizzle, "Contact-aided invariant extended Kalman filtering for robot state
//! estimation", IJRR 2020, with IMU biases in the augmented ("imperfect IMU")
//! form of the paper and of its reference C++ implementation. See
//! [`filter`] for the state, the error ordering and the steps.
//!
//! The library is transport free: [`Inekf::imu`] and [`Inekf::kinematics`]
//! take plain values with explicit times and return what they did or why they
//! rejected the input ([`RejectReason`], counted in [`RejectCounters`]); no
//! clock, no I/O, no allocation after [`Inekf::new`]. [`offline`] runs it over
//! a scenario file.
//!
//! Yaw and horizontal position are unobservable from IMU and leg kinematics:
//! they drift, which is what CLAP corrects. The planar odometry is `(x, y,
//! yaw)` of the filter's pose in its own frame.
#![warn(missing_docs)]

pub mod filter;
pub mod offline;
mod reject;
/// SO(3), shared with the simulator: [`claploc_geometry::so3`].
pub use claploc_geometry::so3;

pub use filter::{
    CAPACITY, DIM, FootMeasurement, GRAVITY, ImuHold, ImuStep, Inekf, KinematicsStep,
    OdometryEstimate,
};
pub use offline::{RunSummary, odometry_from_scenario, run_scenario};
pub use reject::{RejectCounters, RejectReason};

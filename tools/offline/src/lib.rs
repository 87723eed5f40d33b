//! The offline runner: feeds a scenario's odometry and landmark frames, in
//! time order, to a [`Localizer`] and collects one pose row per odometry
//! sample, plus rows on the `localize.output_hz` grid where samples lie
//! farther apart ([`Runner`]). Every method of `claploc localize` is a
//! [`Localizer`]; the runner is the same for all of them, so their outputs
//! are comparable row for row.
#![warn(missing_docs)]

mod calibrated;
mod clap;
mod fixed;
mod odometry;
mod runner;
mod writer;

pub use calibrated::Calibrated;
pub use clap::ClapLocalizer;
pub use odometry::{
    DeadReckoning, OdometryChoice, OdometrySample, OdometrySource, RunError, choose_source,
    odometry_stream, run_scenario_with,
};
pub use runner::{PoseOutput, Row, Runner, run, run_rows, status_name};
pub use writer::{FusedWriter, PoseWriter};

use claploc_geometry::Pose;
use rt_config::{Config, FieldConfig};
use scenario::{Header, Observation};

/// The config a run on a scenario uses: `config` with the field taken from
/// the scenario's header (the recording's field is the truth about where it
/// was made).
pub fn config_for(config: &Config, header: &Header) -> Config {
    let mut c = config.clone();
    c.field = FieldConfig::from_dimensions(&header.field);
    c
}

/// A localization method as the offline runner drives it.
///
/// Calls come in time order. Before each landmark frame the runner calls
/// [`Localizer::odometry`] with the odometry pose interpolated at the frame's
/// time, so the prior of the frame is the pose at the frame's time.
pub trait Localizer {
    /// The odometry-frame pose at time `t` (s); only increments are meaningful.
    fn odometry(&mut self, t: f64, odometry: &Pose);
    /// The odometry interpolated to a landmark frame's time `t`, given just
    /// before that frame (not a sample of the source). The default takes it
    /// as a sample.
    fn odometry_at_frame(&mut self, t: f64, odometry: &Pose) {
        self.odometry(t, odometry);
    }
    /// The body's orientation in the odometry frame (unit quaternion `(w,
    /// x, y, z)`) of the odometry sample that follows (the InEKF's; upright
    /// from odometry records): what the live odometry message carries
    /// beside the planar pose. The default ignores it.
    fn attitude(&mut self, _orientation: [f64; 4]) {}
    /// One camera frame of observations (body frame) at time `t`.
    fn landmarks(&mut self, t: f64, observations: &[Observation]);
    /// The odometry source's fall flag changed at `t` (s) to `fallen`
    /// (called before that sample's [`Localizer::odometry`]). The default ignores it.
    fn fall(&mut self, _t: f64, _fallen: bool) {}
    /// A reset record of the scenario at `t` (s): what `claploc/reset`
    /// carries (`request.header.stamp_ns` is `t`'s stamp), given before the
    /// frames and the odometry sample of its time and after the earlier
    /// ones. The default ignores it (the baselines and dead reckoning take
    /// no resets).
    fn reset_request(&mut self, _t: f64, _request: &shared_types::ResetRequest) {}
    /// The current output (at the last odometry time).
    fn output(&self) -> PoseOutput;
    /// The newest fused-pose message, for a method that makes them as the
    /// live fusion process does (CLAP). The default: none.
    fn fused(&self) -> Option<shared_types::FusedPose> {
        None
    }
    /// What the method learned over the run, one line for the user (CLAP:
    /// the odometry's distance scale). The default: nothing.
    fn summary(&self) -> Option<String> {
        None
    }
}

//! `[localize]`: the start of localization (prior, bootstrapping).

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// Which half of the field the robot is assumed to start on when no initial
/// pose is given (RoboCup robots walk on from their own half).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartPrior {
    /// Own half: x < 0 in the field frame.
    OwnHalf,
    /// No prior: the symmetric tie stays unresolved until a pose is set.
    None,
}

/// `[localize]`: how localization starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalizeConfig {
    /// Prior used without an initial pose. Default `own-half`.
    pub start_prior: StartPrior,
    /// Least output rate of the offline runner (`claploc localize`, every
    /// method), Hz; at least 100 (the poses CSV contract: at least 100 rows
    /// per second of input). Every odometry sample gives a row; where two
    /// samples lie more than `1 / output_hz` apart (odometry records slower
    /// than this, or a gap in them), rows on the grid `k / output_hz` fill
    /// the gap, each the output after the earlier sample carried forward by
    /// the velocity of the odometry interval before it (causal: no later
    /// sample or landmark frame goes into them). Odometry at this rate or
    /// faster (the InEKF at 500 Hz, 100 Hz records) gets one row per sample.
    /// The grid rows add to the samples' rows: a rate whose grid misses the
    /// samples gives more rows than it says (250 Hz over 100 Hz records:
    /// 300 rows per second). Default 100.
    pub output_hz: f64,
    /// Without a local estimate for this long, the pose is flagged
    /// odometry-only, s. Default 0.5.
    pub odometry_only_after_s: f64,
    /// Fuse with the particle filter (the paper's framework); false: each
    /// local estimate replaces the pose (Alg. 1 alone). Default true.
    pub particle_filter: bool,
}

impl Default for LocalizeConfig {
    fn default() -> Self {
        Self {
            start_prior: StartPrior::OwnHalf,
            output_hz: 100.0,
            odometry_only_after_s: 0.5,
            particle_filter: true,
        }
    }
}

impl LocalizeConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.positive("localize.output_hz", self.output_hz);
        v.positive("localize.odometry_only_after_s", self.odometry_only_after_s);
        v.check(
            self.output_hz >= 100.0,
            "localize.output_hz",
            "must be at least 100 (the poses CSV contract)",
        );
    }
}

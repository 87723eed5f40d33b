//! `[clap]`, `[verifier]` and `[merge]`: the CLAP local path, the global
//! K-means verifier and the merge policy (paper Alg. 1).

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[clap]`: pair hypotheses and the naive local cluster.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClapConfig {
    /// Landmarks used per frame, closest first. Default 7 (the paper's cap).
    pub max_landmarks: usize,
    /// Hypotheses kept per frame (preallocated; more are counted and dropped). Default 4096.
    pub max_hypotheses: usize,
    /// Radius of the local cluster window around the prior, combined metric, m. Default 1.0.
    pub delta_t: f64,
    /// Metres one radian of heading difference counts as in the pose metric. Default 1.5.
    pub heading_scale: f64,
    /// Distance compatibility tolerance, in standard deviations of the observed
    /// pair distance (from the vision error model). Default 3.
    pub tolerance_sigmas: f64,
    /// Skip same-label pairs when at least this many unique-label pairs were
    /// seen in the frame (the paper's option); 0 never skips. Default 0.
    pub skip_same_label_min_unique_pairs: usize,
    /// Rounds of the re-centred local cluster: after the first mean inside
    /// `delta_t`, the window is re-centred on the mean and shrunk. Default 3.
    pub cluster_rounds: usize,
    /// Factor the window radius shrinks by per round. Default 0.5.
    pub cluster_shrink: f64,
    /// Smallest window radius, combined metric, m. Default 0.3.
    pub cluster_min_radius: f64,
    /// Refine the clustered pose by a weighted least-squares fit over the
    /// observations the winning hypotheses associate. Default true.
    pub refine: bool,
    /// Re-association gate of the refinement, in observation standard deviations. Default 3.
    pub refine_gate_sigmas: f64,
    /// Refinement rounds (re-associate, re-fit). Default 2.
    pub refine_rounds: usize,
    /// Keep foreign observations out of the verifier's pool: under a pose the
    /// frame's local cluster confirmed, an observation lying farther outside
    /// the field's outermost landmarks than `foreign_margin_m` plus
    /// `refine_gate_sigmas` of its error cannot be a landmark of this field
    /// (a neighbouring field, spectators), and its pair hypotheses are not
    /// pooled. Default true.
    pub foreign_gate: bool,
    /// Margin of the foreign gate beyond the outermost landmark lines, m. Default 0.5.
    pub foreign_margin_m: f64,
    /// Pair hypotheses placing the robot farther than this beyond the
    /// field's border (the carpet it walks on) are not generated: no robot
    /// stands there, but a neighbouring field's features matched to ours put
    /// it there, m. Default 0.5.
    pub area_margin_m: f64,
}

impl Default for ClapConfig {
    fn default() -> Self {
        Self {
            max_landmarks: 7,
            max_hypotheses: 4096,
            delta_t: 1.0,
            heading_scale: 1.5,
            tolerance_sigmas: 3.0,
            skip_same_label_min_unique_pairs: 0,
            cluster_rounds: 3,
            cluster_shrink: 0.5,
            cluster_min_radius: 0.3,
            refine: true,
            refine_gate_sigmas: 3.0,
            refine_rounds: 2,
            foreign_gate: true,
            foreign_margin_m: 0.5,
            area_margin_m: 0.5,
        }
    }
}

impl ClapConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range(
            "clap.max_landmarks",
            self.max_landmarks,
            2,
            shared_types::MAX_LANDMARKS,
        );
        v.count_in_range(
            "clap.max_hypotheses",
            self.max_hypotheses,
            1,
            shared_types::MAX_HYPOTHESES,
        );
        v.positive("clap.delta_t", self.delta_t);
        v.positive("clap.heading_scale", self.heading_scale);
        v.positive("clap.tolerance_sigmas", self.tolerance_sigmas);
        v.count_in_range("clap.cluster_rounds", self.cluster_rounds, 1, 20);
        v.in_range("clap.cluster_shrink", self.cluster_shrink, 0.05, 1.0);
        v.positive("clap.cluster_min_radius", self.cluster_min_radius);
        v.check(
            self.cluster_min_radius <= self.delta_t,
            "clap.cluster_min_radius",
            "must not exceed clap.delta_t",
        );
        v.positive("clap.refine_gate_sigmas", self.refine_gate_sigmas);
        v.count_in_range("clap.refine_rounds", self.refine_rounds, 1, 20);
        v.non_negative("clap.foreign_margin_m", self.foreign_margin_m);
        v.non_negative("clap.area_margin_m", self.area_margin_m);
    }
}

/// `[verifier]`: the global K-means verifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VerifierConfig {
    /// Rate of the verifier, Hz. Default 8: after a kidnap the answer then
    /// waits for the pool's turnover (`pool_frames` frames), not for the
    /// schedule (measured in the README: same-half kidnap recovery 1.0 s at
    /// 2 Hz, 0.6 s at 8 Hz).
    pub rate_hz: f64,
    /// Landmark frames pooled. Default 20.
    pub pool_frames: usize,
    /// K-means rounds. Default 8.
    pub iterations: usize,
    /// Share of the farthest points trimmed per round. Default 0.3.
    pub trim_share: f64,
    /// Fewer pooled hypotheses than this: no answer. Default 6.
    pub min_hypotheses: usize,
    /// Cell size of the density grid that seeds K-means, m. Default 0.5.
    pub grid_cell_m: f64,
    /// After this many frames in a row with hypotheses but no local estimate
    /// (the track lost its support: a kidnap, a wrong pose), the verifier
    /// answers on every frame until the local path finds support again; 0:
    /// never. Default 3.
    pub lost_after_frames: u32,
    /// Heading bins of the density grid. Default 12.
    pub grid_heading_bins: usize,
    /// The stale-pool check: while the newest this many frames barely fit
    /// the map at the current pose (`change_max_fit`), they alone are asked
    /// where they pile; when that pile is far from the current pose and
    /// clearly better supported (`change_min_support`, `change_ratio`), the
    /// older frames are dropped (a kidnap, a pose gone wrong). 0: never.
    /// Default 4 (0.1 s at 40 Hz).
    pub change_frames: usize,
    /// The newest frames' pile needs at least this many hypotheses within
    /// `clap.delta_t`. Default 32.
    pub change_min_support: usize,
    /// ... and more than this many times as many as lie within
    /// `clap.delta_t` of the current pose. Default 4.
    pub change_ratio: f64,
    /// The newest frames barely fit the map when at most this share of
    /// their landmarks lies near a map landmark of its class at the current
    /// pose (`LocalEstimate::fitting`). After a kidnap almost none do; where
    /// the pose is right, even at 120 % false detections or with a
    /// monocular camera's tilted ground projection, a median of 86-93 % of
    /// 4 frames' landmarks do (docs/algorithm.md, "A stale pool"). Default
    /// 0.1.
    pub change_max_fit: f64,
}

impl Default for VerifierConfig {
    fn default() -> Self {
        Self {
            rate_hz: 8.0,
            pool_frames: 20,
            iterations: 8,
            trim_share: 0.3,
            min_hypotheses: 6,
            grid_cell_m: 0.5,
            grid_heading_bins: 12,
            lost_after_frames: 3,
            change_frames: 4,
            change_min_support: 32,
            change_ratio: 4.0,
            change_max_fit: 0.1,
        }
    }
}

impl VerifierConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.positive("verifier.rate_hz", self.rate_hz);
        v.count_in_range("verifier.pool_frames", self.pool_frames, 1, 256);
        v.count_in_range("verifier.iterations", self.iterations, 1, 100);
        v.in_range("verifier.trim_share", self.trim_share, 0.0, 0.9);
        v.count_in_range(
            "verifier.min_hypotheses",
            self.min_hypotheses,
            2,
            usize::MAX,
        );
        v.check(
            self.change_frames < self.pool_frames,
            "verifier.change_frames",
            "must be less than verifier.pool_frames (0: off)",
        );
        v.count_in_range(
            "verifier.change_min_support",
            self.change_min_support,
            1,
            usize::MAX,
        );
        v.in_range("verifier.change_ratio", self.change_ratio, 1.0, 1000.0);
        v.in_range("verifier.change_max_fit", self.change_max_fit, 0.0, 1.0);
    }
}

/// `[merge]`: when the global estimate overrides the local one (Alg. 1 lines 14-18).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MergeConfig {
    /// Local and global differing by more than this (combined metric, m) is a disagreement. Default 0.5.
    pub delta_c: f64,
    /// A reset also needs the global centroid's support within `delta_t` to
    /// exceed the current estimate's by this factor. Default 2.
    pub support_ratio: f64,
    /// The factor while the local path is still supplying estimates (a
    /// working track is not given up for a modestly bigger pile). Default 4.
    pub support_ratio_tracking: f64,
    /// A reset (and bootstrapping) needs at least this many supporting
    /// hypotheses in the pool. Default 65 (measured, see the README).
    pub min_support: u32,
    /// A reset needs the same candidate to win this many verifier runs in a row. Default 2.
    pub confirmations: u32,
}

impl Default for MergeConfig {
    fn default() -> Self {
        Self {
            delta_c: 0.5,
            support_ratio: 2.0,
            support_ratio_tracking: 4.0,
            min_support: 65,
            confirmations: 2,
        }
    }
}

impl MergeConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.positive("merge.delta_c", self.delta_c);
        v.positive("merge.support_ratio", self.support_ratio);
        v.check(
            self.support_ratio_tracking >= self.support_ratio,
            "merge.support_ratio_tracking",
            "must not be less than merge.support_ratio",
        );
        v.check(
            (1..=20).contains(&self.confirmations),
            "merge.confirmations",
            "must be within [1, 20]",
        );
    }
}

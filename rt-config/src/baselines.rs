//! `[amcl]` and `[ilm]`: the baseline localizers CLAP is compared against
//! (the paper's "Results": augmented Monte Carlo localization and Iterative
//! Landmark Matching, with and without RANSAC).
//!
//! Every value names its source. "PR" is Thrun, Burgard, Fox, *Probabilistic
//! Robotics* (MIT Press 2005); "ROS amcl" is the `amcl` package of the ROS
//! navigation stack (its documented parameter defaults), the most used
//! implementation of PR's algorithm. Values marked "chosen here" have no
//! published source and were set on the synthetic tests of
//! `claploc-baselines`; they are documented so that they can be changed.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[amcl]`: augmented Monte Carlo localization (PR table 8.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmclConfig {
    /// Number of particles. Default 500 (ROS amcl adapts between 100 and
    /// 5000; `[fusion]` needs fewer: see `FusionConfig::particles`).
    pub particles: usize,
    /// RNG seed (ChaCha8). Default 1.
    pub seed: u64,
    /// Rotation noise from rotation, rad^2 per rad^2 (PR table 5.6 alpha1).
    /// Default 0.2 (ROS amcl `odom_alpha1`).
    pub alpha1: f64,
    /// Rotation noise from translation, rad^2 per m^2 (PR table 5.6 alpha2).
    /// Default 0.2 (ROS amcl `odom_alpha2`).
    pub alpha2: f64,
    /// Translation noise from translation, m^2 per m^2 (PR table 5.6 alpha3).
    /// Default 0.2 (ROS amcl `odom_alpha3`).
    pub alpha3: f64,
    /// Translation noise from rotation, m^2 per rad^2 (PR table 5.6 alpha4).
    /// Default 0.2 (ROS amcl `odom_alpha4`).
    pub alpha4: f64,
    /// Roughening: position noise added to every particle per landmark
    /// frame, standard deviation per axis, m. Against particle deprivation
    /// while the robot stands still (PR sec. 4.3.4). Default 0.01 (chosen here).
    pub jitter_xy: f64,
    /// Roughening of the heading per landmark frame, standard deviation, rad.
    /// Default 0.005 (chosen here).
    pub jitter_theta: f64,
    /// Weight of the Gaussian "hit" part of the per-observation likelihood
    /// (PR table 6.3, likelihood field model). Default 0.95 (ROS amcl `laser_z_hit`).
    pub z_hit: f64,
    /// Weight of the uniform "random" part (false detections, PR table 6.3),
    /// relative to the peak of the (unnormalised) Gaussian part: the
    /// likelihood floor of an observation that matches nothing. Default 0.05
    /// (ROS amcl `laser_z_rand`).
    pub z_rand: f64,
    /// The Gaussian's standard deviation is `sigma_scale` times the vision
    /// error model's `position_sigma(range)`. Default 2.0 (chosen here: a
    /// particle filter needs a likelihood wider than the sensor noise to
    /// cover the particle spacing, PR sec. 4.3.4).
    pub sigma_scale: f64,
    /// Lower bound of that standard deviation, m. Default 0.05 (chosen here).
    pub sigma_min: f64,
    /// Decay of the long-term likelihood average (PR table 8.3 alpha_slow,
    /// 0 <= alpha_slow << alpha_fast). Default 0.001 (ROS amcl
    /// `recovery_alpha_slow`, "0.001 may be a good value").
    pub alpha_slow: f64,
    /// Decay of the short-term likelihood average (PR table 8.3 alpha_fast).
    /// Default 0.1 (ROS amcl `recovery_alpha_fast`, "0.1 may be a good value").
    /// Both 0 disables random particle injection (plain MCL).
    pub alpha_fast: f64,
    /// Random particles are injected over the own half (x < 0, with the
    /// border) instead of the whole field. PR draws them from the whole map;
    /// the own half only makes sense while the robot stays there. Default false.
    pub inject_own_half: bool,
    /// Spread of the initial particles around a known initial pose, per
    /// axis, m. Default 0.1 (chosen here: a robot placed by hand).
    pub initial_sigma_xy: f64,
    /// Heading spread of the initial particles around a known initial pose,
    /// rad. Default 0.05 (chosen here).
    pub initial_sigma_theta: f64,
    /// The output says localized while the weighted position spread of the
    /// particles (root of the trace of the position covariance) is below
    /// this, m. Default 0.5 (the paper's divergence threshold).
    pub localized_spread: f64,
}

impl Default for AmclConfig {
    fn default() -> Self {
        Self {
            particles: 500,
            seed: 1,
            alpha1: 0.2,
            alpha2: 0.2,
            alpha3: 0.2,
            alpha4: 0.2,
            jitter_xy: 0.01,
            jitter_theta: 0.005,
            z_hit: 0.95,
            z_rand: 0.05,
            sigma_scale: 2.0,
            sigma_min: 0.05,
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            inject_own_half: false,
            initial_sigma_xy: 0.1,
            initial_sigma_theta: 0.05,
            localized_spread: 0.5,
        }
    }
}

impl AmclConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range("amcl.particles", self.particles, 1, 1_000_000);
        for (key, value) in [
            ("amcl.alpha1", self.alpha1),
            ("amcl.alpha2", self.alpha2),
            ("amcl.alpha3", self.alpha3),
            ("amcl.alpha4", self.alpha4),
            ("amcl.jitter_xy", self.jitter_xy),
            ("amcl.jitter_theta", self.jitter_theta),
            ("amcl.initial_sigma_xy", self.initial_sigma_xy),
            ("amcl.initial_sigma_theta", self.initial_sigma_theta),
        ] {
            v.non_negative(key, value);
        }
        v.in_range("amcl.z_hit", self.z_hit, 0.0, 1.0);
        v.in_range("amcl.z_rand", self.z_rand, 0.0, 1.0);
        v.check(
            self.z_hit > 0.0,
            "amcl.z_hit",
            "must be positive (observations would carry no information)",
        );
        v.check(
            self.z_rand > 0.0,
            "amcl.z_rand",
            "must be positive (one false detection would zero every weight)",
        );
        v.positive("amcl.sigma_scale", self.sigma_scale);
        v.positive("amcl.sigma_min", self.sigma_min);
        v.in_range("amcl.alpha_slow", self.alpha_slow, 0.0, 1.0);
        v.in_range("amcl.alpha_fast", self.alpha_fast, 0.0, 1.0);
        v.check(
            self.alpha_slow <= self.alpha_fast,
            "amcl.alpha_slow",
            "must not exceed alpha_fast (PR table 8.3: 0 <= alpha_slow << alpha_fast)",
        );
        v.positive("amcl.localized_spread", self.localized_spread);
    }
}

/// `[ilm]`: Iterative Landmark Matching (Hou et al. 2025, an ICP variant:
/// Besl and McKay 1992) and its RANSAC front end (Fischler and Bolles 1981).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IlmConfig {
    /// Association-and-solve rounds per frame at most. Default 20 (chosen
    /// here; on landmark sets of <= 16 points ICP converges in a few rounds).
    pub max_iterations: usize,
    /// Converged when one round moves the pose by less than this in position, m. Default 1e-4.
    pub tolerance_xy: f64,
    /// ... and by less than this in heading, rad. Default 1e-4.
    pub tolerance_theta: f64,
    /// Association gate: an observation (mapped to the field with the
    /// current pose) is paired with the nearest same-label map landmark only
    /// within this distance, m. Default 2.0 (chosen here: ICP's basin must
    /// cover a pose error of the order of a metre, and the vision error at
    /// 8 m is about 0.4 m). Measured on the synthetic test of
    /// `claploc-baselines` (5 real landmarks, 15 s): with 2.0 ILM is diverged
    /// 8-96 % of the time at 40 % false detections and ~97 % at 120 %, the
    /// paper's failure mode; with 1.0 only 1-18 % at 120 %, at the price of a
    /// basin half as wide.
    pub gate: f64,
    /// Gate while not yet localized (bootstrapping from a guessed pose), m.
    /// Default 3.0 (chosen here).
    pub bootstrap_gate: f64,
    /// Pairs needed to accept a frame's match (2 fixes position and heading). Default 2.
    pub min_pairs: usize,
    /// Pairs needed, in a converged match, to declare the first localization
    /// when started without an initial pose. Default 3 (chosen here).
    pub bootstrap_min_pairs: usize,
    /// Complementary filter between the odometry prediction and the matched
    /// pose: pose = prediction + gain * (match - prediction), per component,
    /// heading on the circle. 1 takes the match as is. Default 0.5 (chosen here).
    pub fusion_gain: f64,
    /// RANSAC hypotheses per frame (`ilm-ransac`). Default 100: with k =
    /// log(1 - p) / log(1 - w^2) (Fischler and Bolles), p = 0.99 and an
    /// inlier share w = 0.3 (120 % false detections, plus label ambiguity)
    /// k is about 49; twice that for the map-candidate choice.
    pub ransac_iterations: usize,
    /// Wide gate for the RANSAC candidates: an observation may pair with any
    /// same-label landmark within this distance of where the predicted pose
    /// maps it, m. Default 1.5 (chosen here by measurement, see
    /// `ransac_heading_gate`).
    pub ransac_gate: f64,
    /// A hypothesis is considered only when its heading is within this of the
    /// predicted heading, rad, and its position within `ransac_gate` of the
    /// predicted position (not applied while bootstrapping). Without it a
    /// hypothesis turned by 90 degrees can match as many lines' junctions as
    /// the true one. Default 0.3 (chosen here: on 60 s simulated zigzag walks
    /// with paper-real noise and 120 % false detections, seeds 3 and 4,
    /// gates 3.0 m / 0.5 rad left ILM-RANSAC diverged 2.4-6.8 % of the
    /// time, 1.5 m / 0.3 rad 0.2-0.4 %, 1.0 m / 0.2 rad 0.03-0.12 %; the
    /// middle one keeps a recovery basin of more than a metre).
    pub ransac_heading_gate: f64,
    /// An observation is an inlier of a hypothesis when it lands within this
    /// distance of the nearest same-label landmark, m. Default 0.3 (chosen
    /// here: about 3 sigma of the vision error at 6 m).
    pub ransac_inlier_threshold: f64,
    /// Inliers the best hypothesis needs to be used. Default 3 (two define
    /// every hypothesis, so two are always found).
    pub ransac_min_inliers: usize,
    /// RNG seed (ChaCha8) of the RANSAC sampling. Default 1.
    pub seed: u64,
}

impl Default for IlmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            tolerance_xy: 1e-4,
            tolerance_theta: 1e-4,
            gate: 2.0,
            bootstrap_gate: 3.0,
            min_pairs: 2,
            bootstrap_min_pairs: 3,
            fusion_gain: 0.5,
            ransac_iterations: 100,
            ransac_gate: 1.5,
            ransac_heading_gate: 0.3,
            ransac_inlier_threshold: 0.3,
            ransac_min_inliers: 3,
            seed: 1,
        }
    }
}

impl IlmConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range("ilm.max_iterations", self.max_iterations, 1, 1000);
        v.positive("ilm.tolerance_xy", self.tolerance_xy);
        v.positive("ilm.tolerance_theta", self.tolerance_theta);
        v.positive("ilm.gate", self.gate);
        v.positive("ilm.bootstrap_gate", self.bootstrap_gate);
        v.count_in_range(
            "ilm.min_pairs",
            self.min_pairs,
            1,
            shared_types::MAX_LANDMARKS,
        );
        v.count_in_range(
            "ilm.bootstrap_min_pairs",
            self.bootstrap_min_pairs,
            1,
            shared_types::MAX_LANDMARKS,
        );
        v.in_range("ilm.fusion_gain", self.fusion_gain, 0.0, 1.0);
        v.check(
            self.fusion_gain > 0.0,
            "ilm.fusion_gain",
            "must be positive (0 would ignore every landmark)",
        );
        v.count_in_range("ilm.ransac_iterations", self.ransac_iterations, 1, 100_000);
        v.positive("ilm.ransac_gate", self.ransac_gate);
        v.positive("ilm.ransac_heading_gate", self.ransac_heading_gate);
        v.positive("ilm.ransac_inlier_threshold", self.ransac_inlier_threshold);
        v.count_in_range(
            "ilm.ransac_min_inliers",
            self.ransac_min_inliers,
            2,
            shared_types::MAX_LANDMARKS,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_error(f: impl FnOnce(&mut Validator)) -> Option<String> {
        let mut v = Validator::new();
        f(&mut v);
        v.finish().err().map(|e| e.to_string())
    }

    #[test]
    fn defaults_are_valid() {
        assert_eq!(first_error(|v| AmclConfig::default().validate(v)), None);
        assert_eq!(first_error(|v| IlmConfig::default().validate(v)), None);
    }

    #[test]
    fn bad_values_name_their_key() {
        let c = AmclConfig {
            alpha_slow: 0.5,
            alpha_fast: 0.1,
            ..AmclConfig::default()
        };
        let e = first_error(|v| c.validate(v)).unwrap();
        assert!(e.contains("amcl.alpha_slow"), "{e}");
        let c = AmclConfig {
            z_rand: 0.0,
            ..AmclConfig::default()
        };
        let e = first_error(|v| c.validate(v)).unwrap();
        assert!(e.contains("amcl.z_rand"), "{e}");
        let c = AmclConfig {
            alpha3: f64::NAN,
            ..AmclConfig::default()
        };
        let e = first_error(|v| c.validate(v)).unwrap();
        assert!(e.contains("amcl.alpha3") && e.contains("finite"), "{e}");
        let c = IlmConfig {
            ransac_min_inliers: 1,
            ..IlmConfig::default()
        };
        let e = first_error(|v| c.validate(v)).unwrap();
        assert!(e.contains("ilm.ransac_min_inliers"), "{e}");
        let c = IlmConfig {
            fusion_gain: 0.0,
            ..IlmConfig::default()
        };
        let e = first_error(|v| c.validate(v)).unwrap();
        assert!(e.contains("ilm.fusion_gain"), "{e}");
    }
}

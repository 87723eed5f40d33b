//! The merge policy (Alg. 1 lines 15-18, made a stated rule).
//!
//! The paper resets to the global estimate whenever local and global differ
//! by more than `delta_c`. Taken literally that is harmful: near-coincident
//! landmark constellations form well-supported *wrong* piles, and a reset to
//! one throws away a correct track. A reset therefore needs all of:
//!
//! 1. **disagreement**: the chosen centroid is farther than `merge.delta_c`
//!    (pose metric) from the current estimate;
//! 2. **support**: the chosen centroid has at least `merge.min_support`
//!    pooled hypotheses within `delta_t`;
//! 3. **clearly better**: that support exceeds `merge.support_ratio` times the
//!    support of the current estimate, counted on the same pooled hypotheses
//!    carried to the same time.
//!
//! Otherwise the local estimate stands.

use crate::GlobalResult;
use claploc_geometry::{Pose, PoseMetric};
use rt_config::MergeConfig;

/// The outcome of comparing the current estimate with the verifier's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// Within `delta_c`: keep the local path.
    Agree,
    /// Farther than `delta_c`, but the global centroid is not supported enough
    /// (fewer than `min_support`).
    WeakGlobal,
    /// Farther than `delta_c`, but not `support_ratio` times better supported
    /// than the current estimate.
    NotClearlyBetter,
    /// Reset to this pose (the chosen centroid).
    Reset(Pose),
}

/// Applies the policy. `current_support` is the verifier's
/// [`crate::KMeansVerifier::support_near`] of the current estimate.
pub fn decide(
    cfg: &MergeConfig,
    metric: &PoseMetric,
    current: &Pose,
    current_support: u32,
    global: &GlobalResult,
) -> Decision {
    let chosen = global.chosen_pose();
    if metric.distance(current, &chosen) <= cfg.delta_c {
        return Decision::Agree;
    }
    let support = global.chosen_support();
    if support < cfg.min_support {
        return Decision::WeakGlobal;
    }
    if (support as f64) <= cfg.support_ratio * current_support as f64 {
        return Decision::NotClearlyBetter;
    }
    Decision::Reset(chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn global(pose: Pose, support: u32) -> GlobalResult {
        GlobalResult {
            centroids: [pose, pose.mirrored()],
            support: [support, support],
            chosen: 0,
            pooled: 1000,
        }
    }

    #[test]
    fn the_policy_table() {
        let cfg = MergeConfig::default();
        let m = PoseMetric { heading_scale: 1.5 };
        let here = Pose::new(3.0, 1.0, 0.2);
        let near = Pose::new(3.2, 1.1, 0.25);
        let far = Pose::new(5.0, -1.0, 0.2);
        // agree within delta_c, whatever the supports
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(near, 500)),
            Decision::Agree
        );
        // far but weakly supported
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(far, cfg.min_support - 1)),
            Decision::WeakGlobal
        );
        // far, supported, but the current estimate is as well supported (a wrong pile)
        assert_eq!(
            decide(&cfg, &m, &here, 60, &global(far, 100)),
            Decision::NotClearlyBetter
        );
        assert_eq!(
            decide(&cfg, &m, &here, 50, &global(far, 100)),
            Decision::NotClearlyBetter
        );
        // far, supported, more than twice better: reset to it
        assert_eq!(
            decide(&cfg, &m, &here, 49, &global(far, 100)),
            Decision::Reset(far)
        );
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(far, 100)),
            Decision::Reset(far)
        );
        // a heading-only disagreement counts through the metric
        let turned = Pose::new(3.0, 1.0, 0.2 + 0.5);
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(turned, 100)),
            Decision::Reset(turned)
        );
    }
}

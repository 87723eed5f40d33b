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
//!    support of the current estimate (`merge.support_ratio_tracking` times
//!    while the local path is still supplying estimates: ambiguous
//!    constellations seen with few landmarks make consistent wrong piles, and a
//!    working track should not be thrown away for a modestly bigger one),
//!    support of the current estimate, counted on the same pooled hypotheses
//!    carried to the same time.
//!
//! 4. **persistence**: the same candidate (within `merge.delta_c`, after
//!    carrying the previous one with odometry) wins `merge.confirmations`
//!    verifier runs in a row ([`MergePolicy`]).
//!
//! Otherwise the local estimate stands.

use claploc_geometry::frame::{FieldPose, OdometryPose};
use claploc_geometry::{Pose, PoseMetric};
use global_verifier::GlobalResult;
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
    /// [`decide`] says reset, but the candidate is not yet confirmed by
    /// `merge.confirmations` runs in a row ([`MergePolicy`] only).
    Pending(Pose),
}

/// Applies the policy. `current_support` is the verifier's
/// [`crate::KMeansVerifier::support_near`] of the current estimate;
/// `tracking` says the local path is currently supplying estimates (then
/// the stricter `merge.support_ratio_tracking` applies).
pub fn decide(
    cfg: &MergeConfig,
    metric: &PoseMetric,
    current: &Pose,
    current_support: u32,
    global: &GlobalResult,
    tracking: bool,
) -> Decision {
    let chosen = global.chosen_pose();
    if metric.distance(current, &chosen) <= cfg.delta_c {
        return Decision::Agree;
    }
    let support = global.chosen_support();
    if support < cfg.min_support {
        return Decision::WeakGlobal;
    }
    let ratio = if tracking {
        cfg.support_ratio_tracking
    } else {
        cfg.support_ratio
    };
    if (support as f64) <= ratio * current_support as f64 {
        return Decision::NotClearlyBetter;
    }
    Decision::Reset(chosen)
}

/// The stateful merge policy: [`decide`] plus the persistence rule.
#[derive(Debug, Clone)]
pub struct MergePolicy {
    cfg: MergeConfig,
    metric: PoseMetric,
    /// The last candidate, its odometry pose, and how many runs in a row it won.
    candidate: Option<(Pose, OdometryPose, u32)>,
}

impl MergePolicy {
    /// A policy with no pending candidate.
    pub fn new(cfg: &MergeConfig, metric: PoseMetric) -> Self {
        Self {
            cfg: cfg.clone(),
            metric,
            candidate: None,
        }
    }

    /// Forgets a pending candidate (after any reset).
    pub fn clear(&mut self) {
        self.candidate = None;
    }

    /// One verifier answer: `Reset` only when [`decide`] says so for the same
    /// candidate `merge.confirmations` times in a row. `odometry` is the
    /// odometry pose at the answer's time.
    pub fn step(
        &mut self,
        current: &Pose,
        current_support: u32,
        global: &GlobalResult,
        odometry: &OdometryPose,
        tracking: bool,
    ) -> Decision {
        let d = decide(
            &self.cfg,
            &self.metric,
            current,
            current_support,
            global,
            tracking,
        );
        let Decision::Reset(q) = d else {
            self.candidate = None;
            return d;
        };
        let streak = match self.candidate {
            Some((prev, prev_odom, n)) => {
                let carried = (FieldPose::from_pose(prev) * prev_odom.between(odometry)).pose();
                if self.metric.distance(&carried, &q) <= self.cfg.delta_c {
                    n + 1
                } else {
                    1
                }
            }
            None => 1,
        };
        if streak >= self.cfg.confirmations {
            self.candidate = None;
            Decision::Reset(q)
        } else {
            self.candidate = Some((q, *odometry, streak));
            Decision::Pending(q)
        }
    }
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
            decide(&cfg, &m, &here, 0, &global(near, 500), false),
            Decision::Agree
        );
        // far but weakly supported
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(far, cfg.min_support - 1), false),
            Decision::WeakGlobal
        );
        // far, supported, but the current estimate is as well supported (a wrong pile)
        assert_eq!(
            decide(&cfg, &m, &here, 60, &global(far, 100), false),
            Decision::NotClearlyBetter
        );
        assert_eq!(
            decide(&cfg, &m, &here, 50, &global(far, 100), false),
            Decision::NotClearlyBetter
        );
        // far, supported, more than twice better: reset to it
        assert_eq!(
            decide(&cfg, &m, &here, 49, &global(far, 100), false),
            Decision::Reset(far)
        );
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(far, 100), false),
            Decision::Reset(far)
        );
        // a heading-only disagreement counts through the metric
        let turned = Pose::new(3.0, 1.0, 0.2 + 0.5);
        assert_eq!(
            decide(&cfg, &m, &here, 0, &global(turned, 100), false),
            Decision::Reset(turned)
        );
    }

    #[test]
    fn a_working_track_needs_a_clearly_bigger_pile() {
        let cfg = MergeConfig::default();
        let m = PoseMetric { heading_scale: 1.5 };
        let here = Pose::new(3.0, 1.0, 0.2);
        let far = Pose::new(5.0, -1.0, 0.2);
        let ratio = cfg.support_ratio_tracking;
        let support = (ratio * 20.0) as u32;
        assert_eq!(
            decide(&cfg, &m, &here, 20, &global(far, support), true),
            Decision::NotClearlyBetter
        );
        assert_eq!(
            decide(&cfg, &m, &here, 20, &global(far, support + 1), true),
            Decision::Reset(far)
        );
        assert_eq!(
            decide(&cfg, &m, &here, 20, &global(far, 81), false),
            Decision::Reset(far)
        );
    }

    #[test]
    fn a_reset_needs_consecutive_confirmations() {
        let cfg = MergeConfig {
            confirmations: 2,
            ..MergeConfig::default()
        };
        let m = PoseMetric { heading_scale: 1.5 };
        let mut policy = MergePolicy::new(&cfg, m);
        let here = Pose::new(3.0, 1.0, 0.2);
        let far = Pose::new(5.0, -1.0, 0.2);
        let odo0 = OdometryPose::origin();
        assert_eq!(
            policy.step(&here, 0, &global(far, 100), &odo0, false),
            Decision::Pending(far)
        );
        // the robot walked 0.15 m forward; the candidate moved with it: confirmed
        let odo1 = OdometryPose::new(0.15, 0.0, 0.0);
        let far1 = far.compose(&Pose::new(0.15, 0.0, 0.0));
        assert_eq!(
            policy.step(&here, 0, &global(far1, 100), &odo1, false),
            Decision::Reset(far1)
        );
        // a candidate elsewhere restarts the count; an agreement clears it
        assert_eq!(
            policy.step(&here, 0, &global(far, 100), &odo1, false),
            Decision::Pending(far)
        );
        let other = Pose::new(-5.0, 2.0, 1.0);
        assert_eq!(
            policy.step(&here, 0, &global(other, 100), &odo1, false),
            Decision::Pending(other)
        );
        assert_eq!(
            policy.step(&here, 0, &global(here, 100), &odo1, false),
            Decision::Agree
        );
        assert_eq!(
            policy.step(&here, 0, &global(other, 100), &odo1, false),
            Decision::Pending(other)
        );
    }
}

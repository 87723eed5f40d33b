//! The odometry input of both baselines: the motion between accepted
//! odometry samples.

use crate::InputCounters;
use claploc_geometry::Pose;

/// The increments between consecutive accepted odometry poses; a pose that
/// is not finite is counted in [`InputCounters::rejected_odometry`] and
/// skipped (the next increment spans it).
#[derive(Debug, Clone, Default)]
pub(crate) struct OdometryIncrements {
    last: Option<Pose>,
}

impl OdometryIncrements {
    /// The motion from the previous accepted pose to `odometry` (in the
    /// previous pose's frame); `None` for the first pose and for a rejected one.
    pub(crate) fn next(&mut self, odometry: &Pose, counters: &mut InputCounters) -> Option<Pose> {
        if !odometry.is_finite() {
            counters.rejected_odometry += 1;
            return None;
        }
        let increment = self.last.map(|prev| prev.between(odometry));
        self.last = Some(*odometry);
        increment
    }
}

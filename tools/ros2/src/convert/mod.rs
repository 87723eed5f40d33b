//! The conversions between claploc's messages and ROS 2's: pure functions,
//! the clock an argument.

mod diagnostics;
mod inputs;
mod poses;
#[cfg(test)]
mod tests;
mod tf;
mod vision;

pub use diagnostics::*;
pub use inputs::*;
pub use poses::*;
pub use tf::*;
pub use vision::*;

use crate::msgs::{Header, Time};
use rt_config::Ros2Stamps;

/// The mapping between the services' stamps and ROS time: ROS ns =
/// stamp ns + `offset_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// ROS time minus the services' time, ns.
    pub offset_ns: i64,
}

impl Clock {
    /// The mapping for `stamps`, with the clocks read now: `realtime_ns`
    /// (`CLOCK_REALTIME`, ROS time) and `monotonic_ns`.
    pub fn new(stamps: Ros2Stamps, realtime_ns: i64, monotonic_ns: u64) -> Self {
        Self {
            offset_ns: match stamps {
                Ros2Stamps::Monotonic => realtime_ns.saturating_sub(monotonic_ns as i64),
                Ros2Stamps::Ros => 0,
            },
        }
    }

    /// A services' stamp as ROS time.
    pub fn to_ros(&self, stamp_ns: u64) -> Time {
        Time::from_nanos((stamp_ns as i64).saturating_add(self.offset_ns))
    }

    /// A ROS time as a services' stamp; `None` for a `nanosec` not below
    /// 1e9 or a time before the services' clock starts.
    pub fn to_stamp(&self, t: Time) -> Option<u64> {
        let ns = t.to_nanos()?.checked_sub(self.offset_ns)?;
        u64::try_from(ns).ok().filter(|s| *s > 0)
    }
}

/// A header in `frame` at the services' `stamp_ns`.
pub fn header(clock: &Clock, stamp_ns: u64, frame: &str) -> Header {
    Header {
        stamp: clock.to_ros(stamp_ns),
        frame_id: frame.to_string(),
    }
}

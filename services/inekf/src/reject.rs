//! Why an input was not used, and how often.

use std::fmt;

/// The reason an input (or a step) was rejected. The discriminant is the
/// reason's code: its index in [`RejectCounters`] and in
/// `shared_types::Health::rejected` of the inekf service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum RejectReason {
    /// An IMU sample with a non-finite time, rate or specific force.
    ImuNonFinite = 0,
    /// An IMU sample older than the previous one (dt < 0).
    ImuOutOfOrder = 1,
    /// An IMU sample at (almost) the previous one's time (0 <= dt <= 1e-6 s).
    ImuDuplicate = 2,
    /// An IMU sample after a gap longer than `inekf.max_dt_s`: not integrated;
    /// the integration restarts at this sample.
    ImuGap = 3,
    /// A kinematics message with a non-finite time, foot position or covariance.
    KinematicsNonFinite = 4,
    /// A kinematics message not newer than the previous one.
    KinematicsOutOfOrder = 5,
    /// A kinematics message naming one foot id twice.
    FootIdDuplicate = 6,
    /// A foot's `contact` or `has_cov` flag is neither 0 nor 1.
    FootInvalidFlag = 7,
    /// A foot's covariance has a negative variance.
    FootCovarianceNegative = 8,
    /// A touchdown while `inekf.max_feet` feet are already in contact (the
    /// foot is skipped), or a message with more feet than the message capacity.
    TooManyFeet = 9,
    /// The innovation covariance of a kinematic correction is not positive
    /// definite (its Cholesky factorisation failed): no update.
    SingularInnovation = 10,
    /// A step would have produced a non-finite state or covariance: no update.
    NonFiniteResult = 11,
    /// A direct propagation with a non-finite or non-positive interval.
    InvalidInterval = 12,
}

impl RejectReason {
    /// Number of reasons (codes are `0..COUNT`).
    pub const COUNT: usize = 13;

    /// All reasons in code order.
    pub const ALL: [RejectReason; Self::COUNT] = [
        RejectReason::ImuNonFinite,
        RejectReason::ImuOutOfOrder,
        RejectReason::ImuDuplicate,
        RejectReason::ImuGap,
        RejectReason::KinematicsNonFinite,
        RejectReason::KinematicsOutOfOrder,
        RejectReason::FootIdDuplicate,
        RejectReason::FootInvalidFlag,
        RejectReason::FootCovarianceNegative,
        RejectReason::TooManyFeet,
        RejectReason::SingularInnovation,
        RejectReason::NonFiniteResult,
        RejectReason::InvalidInterval,
    ];

    /// The reason's code.
    pub fn code(self) -> usize {
        self as usize
    }

    /// A short snake_case name for reports.
    pub fn name(self) -> &'static str {
        match self {
            RejectReason::ImuNonFinite => "imu_non_finite",
            RejectReason::ImuOutOfOrder => "imu_out_of_order",
            RejectReason::ImuDuplicate => "imu_duplicate",
            RejectReason::ImuGap => "imu_gap",
            RejectReason::KinematicsNonFinite => "kinematics_non_finite",
            RejectReason::KinematicsOutOfOrder => "kinematics_out_of_order",
            RejectReason::FootIdDuplicate => "foot_id_duplicate",
            RejectReason::FootInvalidFlag => "foot_invalid_flag",
            RejectReason::FootCovarianceNegative => "foot_covariance_negative",
            RejectReason::TooManyFeet => "too_many_feet",
            RejectReason::SingularInnovation => "singular_innovation",
            RejectReason::NonFiniteResult => "non_finite_result",
            RejectReason::InvalidInterval => "invalid_interval",
        }
    }
}

impl fmt::Display for RejectReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::error::Error for RejectReason {}

const _: () = assert!(RejectReason::COUNT <= shared_types::MAX_REJECT_REASONS);

/// Counts of rejections by reason since construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectCounters {
    counts: [u64; RejectReason::COUNT],
}

impl RejectCounters {
    /// Counts one rejection.
    pub fn count(&mut self, reason: RejectReason) {
        self.counts[reason.code()] += 1;
    }

    /// Rejections for `reason`.
    pub fn get(&self, reason: RejectReason) -> u64 {
        self.counts[reason.code()]
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// The counts laid out as `shared_types::Health::rejected` (by code, the
    /// unused tail zero).
    pub fn health_array(&self) -> [u64; shared_types::MAX_REJECT_REASONS] {
        let mut out = [0; shared_types::MAX_REJECT_REASONS];
        out[..RejectReason::COUNT].copy_from_slice(&self.counts);
        out
    }
}

impl fmt::Display for RejectCounters {
    /// `name=count` for every reason with a non-zero count, comma separated
    /// (`none` when there is none).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut any = false;
        for r in RejectReason::ALL {
            let n = self.get(r);
            if n > 0 {
                if any {
                    f.write_str(", ")?;
                }
                write!(f, "{}={n}", r.name())?;
                any = true;
            }
        }
        if !any {
            f.write_str("none")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_the_indices_of_all() {
        for (i, r) in RejectReason::ALL.iter().enumerate() {
            assert_eq!(r.code(), i);
        }
        let mut c = RejectCounters::default();
        c.count(RejectReason::ImuGap);
        c.count(RejectReason::ImuGap);
        c.count(RejectReason::InvalidInterval);
        assert_eq!(c.get(RejectReason::ImuGap), 2);
        assert_eq!(c.total(), 3);
        assert_eq!(c.health_array()[3], 2);
        assert_eq!(c.to_string(), "imu_gap=2, invalid_interval=1");
    }
}

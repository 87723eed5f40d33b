//! Why an input was not used, and how often.

shared_types::reject_reasons! {
    /// The reason an input (or a step) was rejected. Its code is its index in
    /// [`RejectCounters`] and in `shared_types::Health::rejected` of the inekf
    /// service; its name is the variant's in snake_case.
    pub enum RejectReason {
        /// An IMU sample with a non-finite time, rate or specific force.
        ImuNonFinite,
        /// An IMU sample older than the previous one (dt < 0).
        ImuOutOfOrder,
        /// An IMU sample at (almost) the previous one's time (0 <= dt <= 1e-6 s).
        ImuDuplicate,
        /// An IMU sample after a gap longer than `inekf.max_dt_s`: not integrated;
        /// the integration restarts at this sample.
        ImuGap,
        /// A kinematics message with a non-finite time, foot position or covariance.
        KinematicsNonFinite,
        /// A kinematics message not newer than the previous one.
        KinematicsOutOfOrder,
        /// A kinematics message naming one foot id twice.
        FootIdDuplicate,
        /// A foot's `contact` or `has_cov` flag is neither 0 nor 1.
        FootInvalidFlag,
        /// A foot's covariance has a negative variance.
        FootCovarianceNegative,
        /// A touchdown while `inekf.max_feet` feet are already in contact (the
        /// foot is skipped), or a message with more feet than the message capacity.
        TooManyFeet,
        /// The innovation covariance of a kinematic correction is not positive
        /// definite (its Cholesky factorisation failed): no update.
        SingularInnovation,
        /// A step would have produced a non-finite state or covariance: no update.
        NonFiniteResult,
        /// A direct propagation with a non-finite or non-positive interval.
        InvalidInterval,
        /// The service dropped a held kinematics message: its queue was full
        /// (no IMU sample of its time arrived). Never returned by the filter.
        HeldQueueFull,
        /// The service saw enough IMU samples in a row older than the filter's
        /// time to count the source as restarted; the filter keeps its state
        /// and re-anchors on the new time base. Never returned by the filter.
        SourceRestarted,
    }
}

impl std::error::Error for RejectReason {}

/// Counts of rejections by reason since construction.
pub type RejectCounters = shared_types::reject::Counters<RejectReason>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_names_are_the_published_ones() {
        // The codes and names are an interface (health reports, logs): they
        // may grow at the end, never change.
        let names = [
            "imu_non_finite",
            "imu_out_of_order",
            "imu_duplicate",
            "imu_gap",
            "kinematics_non_finite",
            "kinematics_out_of_order",
            "foot_id_duplicate",
            "foot_invalid_flag",
            "foot_covariance_negative",
            "too_many_feet",
            "singular_innovation",
            "non_finite_result",
            "invalid_interval",
            "held_queue_full",
            "source_restarted",
        ];
        assert_eq!(RejectReason::ALL.map(RejectReason::name), names);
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

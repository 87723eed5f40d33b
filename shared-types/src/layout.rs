//! Message layouts, for trace files and foreign-language mirrors.

use crate::*;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Layout of one message, for trace files and foreign-language mirrors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// iceoryx2 type name (with layout version).
    pub type_name: &'static str,
    /// Size, bytes.
    pub size: usize,
    /// Alignment, bytes.
    pub align: usize,
}

/// The layout of a message type.
pub fn layout_of<T: ZeroCopySend>() -> Layout {
    Layout {
        // SAFETY: `type_name` is `unsafe` only because a wrong implementation
        // could break iceoryx2's type check; ours come from the derive.
        type_name: unsafe { <T as ZeroCopySend>::type_name() },
        size: core::mem::size_of::<T>(),
        align: core::mem::align_of::<T>(),
    }
}

macro_rules! assert_layout {
    ($t:ty, $size:expr, $align:expr) => {
        const _: () = assert!(core::mem::size_of::<$t>() == $size);
        const _: () = assert!(core::mem::align_of::<$t>() == $align);
    };
}

assert_layout!(Header, 32, 8);
assert_layout!(Pose2d, 24, 8);
assert_layout!(ImuSample, 80, 8);
assert_layout!(Foot, 56, 8);
assert_layout!(LegKinematics, 32 + 8 + 56 * MAX_FEET, 8);
assert_layout!(Landmark, 24, 8);
assert_layout!(LandmarkFrame, 32 + 8 + 24 * MAX_LANDMARKS, 8);
assert_layout!(Odometry, 32 + 32 + 24 + 24 + 24 + 72 + 8, 8);
assert_layout!(Hypothesis, 32, 8);
assert_layout!(Hypotheses, 32 + 8 + 24 + 8 + 32 * MAX_HYPOTHESES, 8);
assert_layout!(LocalEstimate, 32 + 8 + 24 + 72 + 24 + 8 + 8, 8);
assert_layout!(GlobalEstimate, 32 + 48 + 8 + 8 + 8, 8);
assert_layout!(FusedPose, 32 + 24 + 72 + 8, 8);
assert_layout!(ResetRequest, 32 + 8 + 24 * MAX_RESET_POSES + 24, 8);
assert_layout!(TruthPose, 56, 8);
assert_layout!(Particles, 32 + 16 + 32 * MAX_PARTICLE_SAMPLES, 8);
assert_layout!(Calibration, 32 + 4 * 32 + 8 + 8 + 16 + 4 + 4, 8);
assert_layout!(
    Health,
    32 + SERVICE_NAME_LEN + 6 * 8 + 8 * MAX_REJECT_REASONS + 8 + 8,
    8
);

assert_layout!(Progress, 32 + SERVICE_NAME_LEN + 8 + 16 * MAX_COUNTED, 8);
const _: () = assert!(names::COUNTED.len() <= MAX_COUNTED);

// The same sizes as literals, one per message. A failing line here means the
// layout changed: change the size => bump the version in the type name
// (`claploc::<Name>V<n>`, the rule at the top of lib.rs and in
// docs/architecture.md: message layouts are public), note what changed in the
// type's doc, and update the mirrors (tools/python) and this number.

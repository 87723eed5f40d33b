//! Messages as bytes and back.

use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::{
    FusedPose, GlobalEstimate, Health, Hypotheses, ImuSample, LandmarkFrame, LegKinematics,
    LocalEstimate, Odometry, Progress, ResetRequest, Stamped, TruthPose,
};

mod sealed {
    pub trait Sealed {}
}

/// A pipeline message a trace can hold.
///
/// Sealed: implemented only for the `shared_types` messages, which are
/// `#[repr(C)]`, made of integers and floats with explicit padding fields
/// (checked by that crate's layout assertions), so every byte pattern of
/// their size is a valid value and their bytes have no uninitialised
/// padding.
pub trait Payload: ZeroCopySend + Copy + Stamped + sealed::Sealed + 'static {}

macro_rules! payload {
    ($($t:ty),* $(,)?) => {
        $(
            impl sealed::Sealed for $t {}
            impl Payload for $t {}
        )*
    };
}

payload!(
    ImuSample,
    LegKinematics,
    LandmarkFrame,
    Odometry,
    Hypotheses,
    LocalEstimate,
    GlobalEstimate,
    FusedPose,
    ResetRequest,
    Health,
    Progress,
    TruthPose,
);

/// The message's bytes, as they are in shared memory.
pub fn encode<T: Payload>(m: &T) -> Vec<u8> {
    // SAFETY: `T` is one of the sealed plain-data messages (no implicit
    // padding, see `Payload`), so all `size_of::<T>()` bytes are initialised.
    let bytes =
        unsafe { core::slice::from_raw_parts((m as *const T).cast::<u8>(), size_of::<T>()) };
    bytes.to_vec()
}

/// The message of `entry`'s service from its bytes; an error when the
/// service carries another type or layout, or the size is wrong.
pub fn decode<T: Payload>(entry: &crate::ServiceEntry, bytes: &[u8]) -> Result<T, String> {
    let l = shared_types::layout_of::<T>();
    if !entry.carries::<T>() {
        return Err(format!(
            "service {} carries {} ({} bytes, align {}), not {} ({} bytes, align {})",
            entry.name, entry.type_name, entry.size, entry.align, l.type_name, l.size, l.align
        ));
    }
    if bytes.len() != l.size {
        return Err(format!(
            "service {}: payload of {} bytes, {} expected",
            entry.name,
            bytes.len(),
            l.size
        ));
    }
    // SAFETY: the length is `size_of::<T>()` (checked), `T` accepts every
    // byte pattern (see `Payload`), and the read is unaligned-safe.
    Ok(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

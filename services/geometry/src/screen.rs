//! The rules every screening of a landmark frame applies to one detection:
//! finite coordinates, a known label, within the camera's range. The
//! intake (`FrameValidator`), the local path (`ClapLocal::set_observations`)
//! and the baselines' observation buffer call [`screen_detection`]; what
//! each does around it differs on purpose:
//!
//! * the intake checks an input contract first and rejects the *whole
//!   frame* on a non-finite value or a confidence outside [0, 1] (a sender
//!   that writes those is broken), then drops detections under
//!   `intake.confidence_threshold` and keeps the closest or the most
//!   confident `clap.max_landmarks`;
//! * the local path counts each dropped observation by reason and keeps the
//!   closest `clap.max_landmarks`, closest first (it may run without the
//!   intake: offline, on scenario files);
//! * the baselines keep the closest `capacity` in arrival order with the
//!   farthest replaced (their seeded RANSAC draws by index, so the order is
//!   part of their results) and count drops without reasons.

use shared_types::Label;

/// Why a detection is not usable, in the order the rules are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectionDrop {
    /// A non-finite coordinate.
    NonFinite,
    /// A label code that is no [`Label`].
    UnknownLabel,
    /// Farther than `max_range` from the body origin.
    BeyondRange,
}

/// The label and range (m) of a usable detection at body-frame `(x, y)`,
/// or why it is not usable.
///
/// ```
/// use claploc_geometry::screen::{DetectionDrop, screen_detection};
/// use shared_types::Label;
/// assert_eq!(screen_detection(1, 3.0, 4.0, 6.0), Ok((Label::T, 5.0)));
/// assert_eq!(screen_detection(1, 3.0, 4.0, 4.0), Err(DetectionDrop::BeyondRange));
/// assert_eq!(screen_detection(9, 3.0, 4.0, 6.0), Err(DetectionDrop::UnknownLabel));
/// assert_eq!(screen_detection(9, f64::NAN, 4.0, 6.0), Err(DetectionDrop::NonFinite));
/// ```
pub fn screen_detection(
    label: u8,
    x: f64,
    y: f64,
    max_range: f64,
) -> Result<(Label, f64), DetectionDrop> {
    if !(x.is_finite() && y.is_finite()) {
        return Err(DetectionDrop::NonFinite);
    }
    let label = Label::from_code(label).ok_or(DetectionDrop::UnknownLabel)?;
    let range = x.hypot(y);
    if range > max_range {
        return Err(DetectionDrop::BeyondRange);
    }
    Ok((label, range))
}

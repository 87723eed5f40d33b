//! The vision intake: where landmark detections from the outside world
//! enter the pipeline.
//!
//! Every frame, whatever brought it, passes one [`FrameValidator`] before it
//! is published on `claploc/landmarks`: a corrupt frame is rejected whole, an
//! implausible detection is dropped from its frame, the `clap.max_landmarks`
//! cap keeps the closest (or the most confident) detections, and the
//! published frame lists them closest first. A [`RateLimiter`] then thins
//! floods above `intake.max_rate_hz` (the newest frame wins). Each rejection
//! is counted under a [`Reason`] code, the index into the intake's
//! `Health::rejected`.
//!
//! Inputs ("adapters"):
//!
//! * shared memory: a vision process publishes `LandmarkFrame`s on
//!   `claploc/detections` (the process's main loop reads them);
//! * [`adapter`]: sources on their own thread that hand frames to the main
//!   loop over a channel: a scenario file or JSON Lines on stdin, both read
//!   with the strict scenario reader and played at their records' pace;
//! * [`udp`]: datagrams (JSON or a compact binary form) from allow-listed
//!   senders, read by the main loop from a non-blocking socket as soon as
//!   one arrives (the loop's WaitSet waits on the socket); detections given as 3-D camera points are
//!   projected with the `[intake.camera]` mount.
//!
//! The validator and the limiter are pure: the host time is an argument, no
//! clock is read, nothing allocates per frame.
#![warn(missing_docs)]

pub mod adapter;
mod log;
mod rate;
pub mod udp;
mod validate;

pub use log::RejectLog;
pub use rate::{Offer, RateLimiter};
pub use validate::{Accepted, FrameValidator};

shared_types::reject_reasons! {
    /// Reasons of the intake's rejections: their codes are the `Health::rejected`
    /// indices, their names the variants' in snake_case.
    ///
    /// Codes 0-5 reject a whole frame, 6 a frame superseded by a newer one,
    /// 7-10 drop single detections from an accepted frame, 11 is the resync of
    /// a restarted source (its frame is accepted), 12 a record an adapter
    /// could not read.
    pub enum Reason {
        /// The frame's `count` exceeds the message capacity (`MAX_LANDMARKS`).
        CountOverCapacity,
        /// A detection with a non-finite position or confidence.
        NonFinite,
        /// A detection with a confidence outside [0, 1].
        ConfidenceOutOfRange,
        /// The frame's stamp is older than the previous accepted frame's.
        TimestampBackwards,
        /// The frame's stamp equals the previous accepted frame's (a resend).
        TimestampDuplicate,
        /// The frame's stamp advanced more than the host clock did since the
        /// previous accepted frame, plus `intake.max_future_s`.
        TimestampFuture,
        /// A frame replaced by a newer one before it could be published within
        /// `intake.max_rate_hz` (a flood: the newest wins).
        RateLimited,
        /// A detection with a label code that is not a [`shared_types::Label`].
        UnknownLabel,
        /// A detection beyond `vision.max_range`.
        BeyondRange,
        /// A detection below `intake.confidence_threshold`.
        LowConfidence,
        /// A detection beyond the `clap.max_landmarks` cap (or, from an
        /// adapter, beyond the message capacity).
        Capped,
        /// `intake.resync_after` frames in a row were rejected for their
        /// stamps: the source restarted, its frame is the new time base.
        SourceRestarted,
        /// An adapter's record the scenario reader refused (bad JSON, a missing
        /// key, a wrong type, a non-finite number, time going backwards, ...),
        /// or a UDP datagram with a missing key, a wrong type or an
        /// out-of-range value.
        BadRecord,
        /// A UDP datagram from a sender outside `intake.udp_allow`.
        UdpNotAllowed,
        /// A UDP datagram longer than `intake.udp_max_datagram`.
        UdpOversize,
        /// A UDP datagram that is neither JSON nor the binary form (bad magic,
        /// version or length), or JSON that is not an object.
        UdpMalformed,
    }
}

//! The health report every service publishes.

use crate::{Header, MAX_REJECT_REASONS, SERVICE_NAME_LEN};
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Health of one service, published at 1 Hz.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::HealthV1")]
pub struct Health {
    /// Header; `stamp_ns` is the monotonic time of the report.
    pub header: Header,
    /// Service name, ASCII, NUL padded.
    pub service: [u8; SERVICE_NAME_LEN],
    /// Cycles (steps) since start.
    pub cycles: u64,
    /// Cycles that overran the service's period.
    pub deadline_misses: u64,
    /// Longest cycle since start, ns.
    pub worst_cycle_ns: u64,
    /// Longest cycle in the last report interval, ns.
    pub recent_worst_cycle_ns: u64,
    /// The service's nominal period, ns (0: event driven without a period).
    pub period_ns: u64,
    /// Inputs lost, detected by gaps in their sequence numbers (and, for a
    /// UDP socket, the datagrams the kernel dropped for a full receive
    /// buffer).
    pub drops: u64,
    /// Inputs rejected, by reason; the service documents its reason codes.
    pub rejected: [u64; MAX_REJECT_REASONS],
    /// Resident set size of the process, bytes.
    pub rss_bytes: u64,
}

impl Default for Health {
    fn default() -> Self {
        Self {
            header: Header::default(),
            service: [0; SERVICE_NAME_LEN],
            cycles: 0,
            deadline_misses: 0,
            worst_cycle_ns: 0,
            recent_worst_cycle_ns: 0,
            period_ns: 0,
            drops: 0,
            rejected: [0; MAX_REJECT_REASONS],
            rss_bytes: 0,
        }
    }
}

/// `name` as a NUL-padded service-name field (truncated to the capacity).
fn name_field(name: &str) -> [u8; SERVICE_NAME_LEN] {
    let mut field = [0; SERVICE_NAME_LEN];
    for (dst, src) in field.iter_mut().zip(name.bytes()) {
        *dst = src;
    }
    field
}

/// A service-name field up to the first NUL, or `"?"` when not UTF-8.
fn field_name(field: &[u8; SERVICE_NAME_LEN]) -> &str {
    let end = field
        .iter()
        .position(|&b| b == 0)
        .unwrap_or(SERVICE_NAME_LEN);
    core::str::from_utf8(&field[..end]).unwrap_or("?")
}

impl Health {
    /// Sets the service name (truncated to the capacity).
    pub fn set_service(&mut self, name: &str) {
        self.service = name_field(name);
    }

    /// The service name up to the first NUL, or `"?"` when not ASCII.
    pub fn service_name(&self) -> &str {
        field_name(&self.service)
    }
}

/// Capacity of [`Progress`]'s count arrays (>= [`names::COUNTED`](crate::names::COUNTED)).
pub const MAX_COUNTED: usize = 16;

/// What one service has read and published so far, reported after every
/// step in a lockstep replay (`runtime.lockstep`): the replayer sends the
/// next input once every service has read everything published to it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("claploc::ProgressV1")]
pub struct Progress {
    /// Header; `stamp_ns` is the monotonic time of the report.
    pub header: Header,
    /// Service name, ASCII, NUL padded.
    pub service: [u8; SERVICE_NAME_LEN],
    /// Bit `i` set: the service reads [`names::COUNTED`](crate::names::COUNTED)`[i]`.
    pub reads: u32,
    /// Bit `i` set: the service publishes `COUNTED[i]`.
    pub writes: u32,
    /// Messages read from `COUNTED[i]` since the service started.
    pub received: [u64; MAX_COUNTED],
    /// Messages published on `COUNTED[i]` since the service started.
    pub published: [u64; MAX_COUNTED],
}

impl Default for Progress {
    fn default() -> Self {
        Self {
            header: Header::default(),
            service: [0; SERVICE_NAME_LEN],
            reads: 0,
            writes: 0,
            received: [0; MAX_COUNTED],
            published: [0; MAX_COUNTED],
        }
    }
}

impl Progress {
    /// Sets the service name (truncated to the capacity).
    pub fn set_service(&mut self, name: &str) {
        self.service = name_field(name);
    }

    /// The service name up to the first NUL, or `"?"` when not ASCII.
    pub fn service_name(&self) -> &str {
        field_name(&self.service)
    }
}

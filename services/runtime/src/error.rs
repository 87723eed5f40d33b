//! The runtime's errors: one enum, each variant says which operation failed
//! on what.

use std::fmt;

/// An error of the service runtime.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RuntimeError {
    /// A name (node, service, prefix) that iceoryx2 does not accept.
    InvalidName {
        /// What the name is for (`"node"`, `"service"`, `"prefix"`).
        kind: &'static str,
        /// The offending name.
        name: String,
    },
    /// Creating the iceoryx2 node failed.
    Node {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Opening or creating a service failed (often: another process created
    /// it with another payload type or smaller QoS).
    Service {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Creating a port (publisher, subscriber, notifier, listener) failed.
    Port {
        /// The service name.
        service: String,
        /// Which port.
        port: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Sending or receiving a sample failed.
    Transfer {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// An OS call failed (timerfd, eventfd, sigaction, ...).
    Os {
        /// The call.
        call: &'static str,
        /// `errno` as text.
        reason: String,
    },
    /// The WaitSet failed.
    WaitSet {
        /// iceoryx2's reason.
        reason: String,
    },
    /// Listing or cleaning up nodes or services of a prefix failed.
    Cleanup {
        /// The prefix.
        prefix: String,
        /// What failed.
        reason: String,
    },
}

impl RuntimeError {
    /// An [`RuntimeError::Os`] from the current `errno`.
    pub(crate) fn last_os(call: &'static str) -> Self {
        RuntimeError::Os {
            call,
            reason: std::io::Error::last_os_error().to_string(),
        }
    }
}

impl fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RuntimeError::InvalidName { kind, name } => {
                write!(f, "invalid iceoryx2 {kind} name {name:?}")
            }
            RuntimeError::Node { name, reason } => {
                write!(f, "cannot create iceoryx2 node {name:?}: {reason}")
            }
            RuntimeError::Service { service, reason } => write!(
                f,
                "cannot open or create service {service:?}: {reason} (every process must open it through claploc_runtime::topics with the same message type)"
            ),
            RuntimeError::Port {
                service,
                port,
                reason,
            } => write!(f, "cannot create a {port} on {service:?}: {reason}"),
            RuntimeError::Transfer { service, reason } => {
                write!(f, "transfer on {service:?} failed: {reason}")
            }
            RuntimeError::Os { call, reason } => write!(f, "{call} failed: {reason}"),
            RuntimeError::WaitSet { reason } => write!(f, "event loop (WaitSet) failed: {reason}"),
            RuntimeError::Cleanup { prefix, reason } => {
                write!(f, "cleanup of iceoryx2 prefix {prefix:?} failed: {reason}")
            }
        }
    }
}

impl std::error::Error for RuntimeError {}

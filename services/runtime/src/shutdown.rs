//! SIGINT/SIGTERM handling: a flag and an eventfd set from the signal
//! handler, so a process blocked in its WaitSet wakes up at once and leaves
//! its loop, and then drops its ports and node in order.
//!
//! iceoryx2's own handlers are disabled (`SignalHandlingMode::Disabled`) on
//! every node and WaitSet the runtime creates; this module owns the signals.

use crate::error::RuntimeError;
use iceoryx2::prelude::{FileDescriptor, FileDescriptorBased, SynchronousMultiplexing};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicI32, Ordering};

/// The signal that requested the shutdown, 0 while none did.
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// The eventfd the handler writes to, -1 before [`install`].
static EVENT_FD: AtomicI32 = AtomicI32::new(-1);
static INSTALLED: OnceLock<Result<(), RuntimeError>> = OnceLock::new();

/// `SIGNAL` value of a shutdown requested by code, not by a signal.
const REQUESTED_BY_CODE: i32 = -1;

extern "C" fn on_signal(signo: libc::c_int) {
    // Only async-signal-safe operations: an atomic store and write(2).
    SIGNAL.store(signo, Ordering::SeqCst);
    wake();
}

fn wake() {
    let fd = EVENT_FD.load(Ordering::SeqCst);
    if fd >= 0 {
        let one: u64 = 1;
        // SAFETY: writes 8 bytes from a valid u64 to an eventfd; a full
        // counter (EAGAIN) still leaves the fd readable, which is all we need.
        unsafe { libc::write(fd, (&one as *const u64).cast(), 8) };
    }
}

/// Installs the SIGINT and SIGTERM handlers and the wake-up eventfd, once
/// per process (later calls return the first result).
pub fn install() -> Result<(), RuntimeError> {
    INSTALLED
        .get_or_init(|| {
            // SAFETY: plain syscalls with valid arguments.
            let fd = unsafe { libc::eventfd(0, libc::EFD_NONBLOCK | libc::EFD_CLOEXEC) };
            if fd < 0 {
                return Err(RuntimeError::last_os("eventfd"));
            }
            EVENT_FD.store(fd, Ordering::SeqCst);
            for signo in [libc::SIGINT, libc::SIGTERM] {
                // SAFETY: a zeroed sigaction with a valid handler and an
                // empty mask is a valid argument.
                let rc = unsafe {
                    let mut sa: libc::sigaction = core::mem::zeroed();
                    sa.sa_sigaction = on_signal as *const () as libc::sighandler_t;
                    sa.sa_flags = libc::SA_RESTART;
                    libc::sigemptyset(&mut sa.sa_mask);
                    libc::sigaction(signo, &sa, core::ptr::null_mut())
                };
                if rc != 0 {
                    return Err(RuntimeError::last_os("sigaction"));
                }
            }
            Ok(())
        })
        .clone()
}

/// The signal number that requested shutdown: `Some(libc::SIGTERM)`, ...;
/// `Some(-1)` after [`request`]; `None` while the process should run.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Requests shutdown from code (the same path as a signal).
pub fn request() {
    SIGNAL.store(REQUESTED_BY_CODE, Ordering::SeqCst);
    wake();
}

/// The eventfd as a WaitSet attachment (readable once shutdown was
/// requested). Never read: once set, the loop leaves.
#[derive(Debug)]
pub(crate) struct ShutdownEvent {
    fd: FileDescriptor,
}

impl ShutdownEvent {
    /// The attachment; [`install`] must have succeeded.
    pub(crate) fn new() -> Result<Self, RuntimeError> {
        install()?;
        let raw = EVENT_FD.load(Ordering::SeqCst);
        let fd = FileDescriptor::non_owning_new(raw).ok_or(RuntimeError::Os {
            call: "eventfd",
            reason: "the shutdown eventfd is not open".to_string(),
        })?;
        Ok(Self { fd })
    }
}

impl FileDescriptorBased for ShutdownEvent {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for ShutdownEvent {}

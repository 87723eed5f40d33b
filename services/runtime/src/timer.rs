//! A periodic Linux `timerfd` on an absolute `CLOCK_MONOTONIC` grid.
//!
//! iceoryx2's WaitSet intervals have millisecond granularity here (see
//! `docs/iceoryx2-notes.md`: median 96 us, max 1.2 ms error on a 10 ms
//! interval); a timerfd attached as a notification fires within tens of
//! microseconds. The grid is absolute, so a late cycle does not shift the
//! following ones, and the kernel counts ticks that passed unserved.

use crate::error::RuntimeError;
use iceoryx2::prelude::{FileDescriptor, FileDescriptorBased, SynchronousMultiplexing};
use std::time::Duration;

/// A periodic timer; readable (for the WaitSet) when at least one tick is due.
#[derive(Debug)]
pub struct Timer {
    fd: FileDescriptor,
    period: Duration,
}

fn timespec(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    }
}

impl Timer {
    /// A timer whose first tick is one `period` from now, then every
    /// `period` on the same grid. `period` must be at least 1 us.
    pub fn periodic(period: Duration) -> Result<Self, RuntimeError> {
        let period_ns = u64::try_from(period.as_nanos()).unwrap_or(u64::MAX);
        if period_ns < 1_000 {
            return Err(RuntimeError::Os {
                call: "timerfd_settime",
                reason: format!("timer period {period:?} is shorter than 1 us"),
            });
        }
        // SAFETY: plain syscall.
        let raw = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_NONBLOCK | libc::TFD_CLOEXEC,
            )
        };
        if raw < 0 {
            return Err(RuntimeError::last_os("timerfd_create"));
        }
        let fd = FileDescriptor::new(raw).ok_or(RuntimeError::Os {
            call: "timerfd_create",
            reason: "returned an invalid descriptor".to_string(),
        })?;
        let first = crate::clock::monotonic_ns().saturating_add(period_ns);
        let spec = libc::itimerspec {
            it_interval: timespec(period_ns),
            it_value: timespec(first),
        };
        // SAFETY: `raw` is our timerfd, `spec` a valid itimerspec.
        let rc = unsafe {
            libc::timerfd_settime(raw, libc::TFD_TIMER_ABSTIME, &spec, core::ptr::null_mut())
        };
        if rc != 0 {
            return Err(RuntimeError::last_os("timerfd_settime"));
        }
        Ok(Self { fd, period })
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Consumes the due ticks and returns how many passed since the last
    /// call (0 when none is due; more than 1 when ticks were missed).
    pub fn take_ticks(&self) -> u64 {
        let mut ticks: u64 = 0;
        // SAFETY: reads 8 bytes into a valid u64 from our timerfd.
        let n = unsafe { libc::read(self.fd.native_handle(), (&mut ticks as *mut u64).cast(), 8) };
        if n == 8 { ticks } else { 0 }
    }
}

impl FileDescriptorBased for Timer {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for Timer {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_accumulate_while_unread() {
        let slow = Timer::periodic(Duration::from_secs(60)).unwrap();
        assert_eq!(slow.take_ticks(), 0, "the first tick is one period away");
        let t = Timer::periodic(Duration::from_millis(1)).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        assert!(t.take_ticks() >= 3);
    }

    #[test]
    fn sub_microsecond_period_is_refused() {
        assert!(Timer::periodic(Duration::from_nanos(10)).is_err());
    }
}

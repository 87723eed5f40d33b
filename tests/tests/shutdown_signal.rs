//! SIGTERM to a process blocked in its event loop wakes it at once through
//! the runtime's eventfd, and the loop returns `Exit::Signal(SIGTERM)`.
//! (Its own test binary: the shutdown flag is per process.)

use claploc_integration_tests::TestPrefix;
use claploc_runtime::{Exit, Runtime, topics};
use std::ops::ControlFlow;

#[test]
fn sigterm_ends_an_idle_loop_with_the_signal() {
    let prefix = TestPrefix::new("selfterm");
    {
        let rt = Runtime::with_prefix("idle", prefix.as_str()).unwrap();
        let imu = rt.subscriber(&topics::IMU).unwrap();
        // Whether the signal lands before or during the wait, the loop sees it.
        let killer = std::thread::spawn(|| {
            // SAFETY: raise(3) on the own process with a handled signal.
            unsafe { libc::kill(libc::getpid(), libc::SIGTERM) };
        });
        let exit = rt
            .run(&[&imu], None, |_| ControlFlow::Continue(()))
            .unwrap();
        killer.join().unwrap();
        assert_eq!(exit, Exit::Signal(libc::SIGTERM));
        assert_eq!(claploc_runtime::shutdown::requested(), Some(libc::SIGTERM));
    }
    assert!(prefix.finish().was_clean());
}

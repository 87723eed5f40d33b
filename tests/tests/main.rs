//! The integration tests: the real claploc processes over real iceoryx2
//! shared memory, each test under its own prefix. One test binary (so the
//! workspace links these dependencies once, not once per file); each
//! module is what was a binary of its own, and [`one_module_at_a_time`]
//! keeps that: the tests of one module may run side by side (up to the
//! harness's threads), never beside another module's, so that no two
//! suites of real-time processes share the machine's cores.
//!
//! `shutdown_signal.rs` stays its own binary: it SIGTERMs its own process,
//! and the shutdown flag is per process.
//!
//! One module: `cargo test --workspace --test integration
//! pipeline::` (a name filter).

use std::sync::{Condvar, Mutex, MutexGuard};

mod calibration;
mod demo_prefix;
mod event_loop;
mod gamecontroller;
mod hostile;
mod kill;
mod lockstep;
mod pipeline;
mod record_kill;
mod reset;
mod ros2;
mod support;
mod transport;
mod udp_sensors;
mod view;

/// Which module's tests run now, and how many.
struct Running {
    module: Option<&'static str>,
    tests: usize,
}

static RUNNING: Mutex<Running> = Mutex::new(Running {
    module: None,
    tests: 0,
});
static TURN: Condvar = Condvar::new();

fn running() -> MutexGuard<'static, Running> {
    // the lock guards two plain fields and nothing in it panics
    RUNNING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Held for the length of a test (see the crate doc).
pub struct ModuleTurn;

impl Drop for ModuleTurn {
    fn drop(&mut self) {
        let mut r = running();
        r.tests -= 1;
        if r.tests == 0 {
            r.module = None;
            TURN.notify_all();
        }
    }
}

/// Waits until no other module's test runs, then runs as one of
/// `module_path`'s tests (its top module counts: `pipeline::inputs` is
/// `pipeline`). The harness runs tests in name order, so one module's tests
/// come together and a wait is only at a module's border.
pub fn one_module_at_a_time(module_path: &'static str) -> ModuleTurn {
    let module = module_path.split("::").nth(1).unwrap_or(module_path);
    let mut r = running();
    while r.module.is_some_and(|m| m != module) {
        r = TURN.wait(r).unwrap_or_else(|e| e.into_inner());
    }
    r.module = Some(module);
    r.tests += 1;
    ModuleTurn
}

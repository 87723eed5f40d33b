//! Process setup for a real-time service: core pinning, `SCHED_FIFO`,
//! `mlockall`. Each is used where the OS permits it; where not, a warning
//! says what was not applied and why, and the service runs anyway.

use rt_config::ServiceSettings;

/// What [`apply_process_settings`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ProcessSetup {
    /// The core the process is pinned to, when pinning succeeded.
    pub pinned_core: Option<usize>,
    /// The `SCHED_FIFO` priority in effect, when setting it succeeded.
    pub fifo_priority: Option<u8>,
    /// Memory is locked.
    pub memory_locked: bool,
    /// One sentence per setting that was asked for but not applied.
    pub warnings: Vec<String>,
}

/// Applies `settings` to the calling thread and the threads it starts later
/// (call it first thing in `main`).
pub fn apply_process_settings(settings: &ServiceSettings) -> ProcessSetup {
    let mut out = ProcessSetup::default();
    if let Some(core) = settings.core {
        let available = core_affinity::get_core_ids().unwrap_or_default();
        if !available.iter().any(|c| c.id == core) {
            out.warnings.push(format!(
                "not pinned: core {core} is not available (cores: {:?})",
                available.iter().map(|c| c.id).collect::<Vec<_>>()
            ));
        } else if core_affinity::set_for_current(core_affinity::CoreId { id: core }) {
            out.pinned_core = Some(core);
        } else {
            out.warnings.push(format!(
                "not pinned: setting the affinity to core {core} failed"
            ));
        }
    }
    if let Some(priority) = settings.priority {
        let param = libc::sched_param {
            sched_priority: priority as libc::c_int,
        };
        // SAFETY: pid 0 is the calling thread; `param` is valid.
        if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
            out.fifo_priority = Some(priority);
        } else {
            out.warnings.push(format!(
                "SCHED_FIFO priority {priority} not set ({}; needs CAP_SYS_NICE or an rtprio limit), running with the normal scheduler",
                std::io::Error::last_os_error()
            ));
        }
    }
    if settings.mlockall {
        // SAFETY: plain syscall.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            out.memory_locked = true;
        } else {
            out.warnings.push(format!(
                "memory not locked ({}; needs CAP_IPC_LOCK or a large enough memlock limit)",
                std::io::Error::last_os_error()
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_asked_nothing_done() {
        let s = ServiceSettings::default();
        assert_eq!(apply_process_settings(&s), ProcessSetup::default());
    }

    #[test]
    fn unavailable_core_is_a_warning_not_a_failure() {
        let s = ServiceSettings {
            core: Some(1000),
            ..ServiceSettings::default()
        };
        let r = apply_process_settings(&s);
        assert_eq!(r.pinned_core, None);
        assert_eq!(r.warnings.len(), 1);
        assert!(r.warnings[0].contains("core 1000"), "{:?}", r.warnings);
    }

    #[test]
    fn pinning_to_an_available_core_or_a_warning() {
        // Runs in a thread so the pinning does not leak into other tests.
        std::thread::spawn(|| {
            let s = ServiceSettings {
                core: Some(0),
                ..ServiceSettings::default()
            };
            let r = apply_process_settings(&s);
            assert!(r.pinned_core == Some(0) || r.warnings.len() == 1, "{r:?}");
        })
        .join()
        .unwrap();
    }
}

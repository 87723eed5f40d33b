//! Process setup for a real-time service: core pinning, `SCHED_FIFO`,
//! `mlockall`, and for the launcher the CPU wake-up latency request
//! ([`request_cpu_latency`]). Each is used where the OS permits it; where
//! not, a warning says what was not applied and why, and the service runs
//! anyway.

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

/// The kernel's PM QoS interface for the longest CPU wake-up latency the
/// system may allow itself.
pub const CPU_DMA_LATENCY_PATH: &str = "/dev/cpu_dma_latency";

/// A held PM QoS request: while it lives, the kernel keeps every idle CPU in
/// idle states whose exit latency is at most the requested one (0: polling
/// idle, no halt). Dropping it closes the file, which withdraws the request.
#[derive(Debug)]
pub struct CpuLatencyRequest {
    _file: std::fs::File,
    /// The requested latency, us.
    pub latency_us: u32,
}

/// Asks the kernel (through [`CPU_DMA_LATENCY_PATH`]) to wake idle CPUs within
/// `latency_us` for as long as the returned request is held. This trades idle
/// power for wake-up latency: a core that may not sleep deeply takes the
/// next sample's wake-up in microseconds instead of the deep state's exit
/// time (on this project's VM the halted vCPU's wake-up dominated the IMU ->
/// pose latency). The error says why it could not be applied (the file is
/// root's by default; deploy/ has a udev rule for the service's group).
pub fn request_cpu_latency(latency_us: u32) -> Result<CpuLatencyRequest, String> {
    request_cpu_latency_at(std::path::Path::new(CPU_DMA_LATENCY_PATH), latency_us)
}

fn request_cpu_latency_at(
    path: &std::path::Path,
    latency_us: u32,
) -> Result<CpuLatencyRequest, String> {
    use std::io::Write;
    let value = i32::try_from(latency_us)
        .map_err(|_| format!("{latency_us} us does not fit the kernel's 32-bit request"))?;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    // The kernel reads the binary form (a native-endian s32) of one write.
    file.write_all(&value.to_ne_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(CpuLatencyRequest {
        _file: file,
        latency_us,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn cpu_latency_request_writes_the_binary_value_and_names_the_file_on_error() {
        let dir = std::env::temp_dir().join(format!("claploc-pmqos-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cpu_dma_latency");
        std::fs::write(&path, b"").unwrap();
        let req = request_cpu_latency_at(&path, 7).unwrap();
        assert_eq!(req.latency_us, 7);
        drop(req);
        assert_eq!(std::fs::read(&path).unwrap(), 7i32.to_ne_bytes());
        let missing = dir.join("absent");
        let err = request_cpu_latency_at(&missing, 0).unwrap_err();
        assert!(err.contains("absent"), "{err}");
        let err = request_cpu_latency_at(&path, u32::MAX).unwrap_err();
        assert!(err.contains("32-bit"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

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

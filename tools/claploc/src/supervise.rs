//! Supervision of the service processes: start each as its own OS process,
//! notice when one exits or dies, clean up its dead iceoryx2 node, restart
//! it with back-off, and stop all of them in order.
//!
//! The supervisor is polled ([`Supervisor::poll`]) by its owner's loop, so
//! `claploc run` and `claploc demo` share it while doing their own work in
//! between. Children get their own process group (a Ctrl-C at the terminal
//! reaches only the launcher, which then stops them in order) and
//! `PR_SET_PDEATHSIG(SIGTERM)` (a launcher that is killed takes its children
//! along instead of leaving them running). Start and poll the supervisor
//! from one long-lived thread: the kernel ties the death signal to the
//! thread that forked.

use claploc_runtime::Backoff;
use claploc_runtime::admin::{self, CleanupReport};
use claploc_runtime::process::{CpuLatencyRequest, request_cpu_latency};
use rt_config::RuntimeConfig;
use std::ffi::OsString;
use std::fmt;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The exit code with which a service reports that it cannot start (bad
/// config, a service it cannot open): restarting it would fail the same way,
/// so the supervisor gives up instead of retrying.
pub const STARTUP_ERROR_EXIT_CODE: i32 = 2;

/// One process to supervise.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// Service name (`intake`, ...), used in reports.
    pub name: String,
    /// Executable.
    pub program: PathBuf,
    /// Arguments.
    pub args: Vec<OsString>,
}

impl ChildSpec {
    /// The service `name` of a claploc stack, run from the launcher's own
    /// executable `exe`: `<exe> service <name> --config <config> --prefix
    /// <prefix>` (the same build as the launcher, always).
    pub fn service(name: &str, exe: &Path, config: &Path, prefix: &str) -> Self {
        Self {
            name: name.to_string(),
            program: exe.to_path_buf(),
            args: vec![
                "service".into(),
                name.into(),
                "--config".into(),
                config.as_os_str().to_owned(),
                "--prefix".into(),
                prefix.into(),
            ],
        }
    }
}

/// Why supervision could not go on.
#[derive(Debug, Clone, PartialEq)]
pub enum SuperviseError {
    /// A child could not be started at all.
    Spawn {
        /// Service name.
        name: String,
        /// Executable.
        program: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// A child exited with [`STARTUP_ERROR_EXIT_CODE`]: it cannot start.
    StartupFailed {
        /// Service name.
        name: String,
        /// Its exit status.
        status: String,
    },
}

impl fmt::Display for SuperviseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SuperviseError::Spawn {
                name,
                program,
                reason,
            } => write!(f, "cannot start {name} ({}): {reason}", program.display()),
            SuperviseError::StartupFailed { name, status } => write!(
                f,
                "{name} cannot start ({status}); its own message is above, nothing was restarted"
            ),
        }
    }
}

impl std::error::Error for SuperviseError {}

/// Something the supervisor did or saw, for its owner to report.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A child exited or was killed.
    Exited {
        /// Service name.
        name: String,
        /// Its pid.
        pid: u32,
        /// How it ended (see [`describe_status`]).
        status: String,
        /// Time since its last start.
        ran_for: Duration,
        /// Delay before it is started again.
        restart_in: Duration,
        /// The dead-node cleanup done right after it was reaped.
        cleanup: CleanupReport,
    },
    /// A child was started again.
    Restarted {
        /// Service name.
        name: String,
        /// Its new pid.
        pid: u32,
        /// Restarts of this service so far.
        restarts: u32,
    },
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Event::Exited {
                name,
                pid,
                status,
                ran_for,
                restart_in,
                cleanup,
            } => write!(
                f,
                "{name} (pid {pid}) {status} after {:.1} s; dead nodes cleaned up: {} ({} failed); restart in {:.2} s",
                ran_for.as_secs_f64(),
                cleanup.cleaned,
                cleanup.failed,
                restart_in.as_secs_f64()
            ),
            Event::Restarted {
                name,
                pid,
                restarts,
            } => write!(f, "{name} restarted (pid {pid}, restart {restarts})"),
        }
    }
}

/// "exited with status 1", "killed by signal 9 (SIGKILL)".
pub fn describe_status(status: &ExitStatus) -> String {
    if let Some(code) = status.code() {
        return format!("exited with status {code}");
    }
    match status.signal() {
        Some(sig) => format!("killed by signal {sig} ({})", signal_name(sig)),
        None => format!("ended ({status})"),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGHUP => "SIGHUP",
        libc::SIGPIPE => "SIGPIPE",
        _ => "signal",
    }
}

/// How one child ended when the supervisor stopped it.
#[derive(Debug, Clone, PartialEq)]
pub struct Stopped {
    /// Service name.
    pub name: String,
    /// Its exit (see [`describe_status`]); "not running" when it was
    /// waiting for a restart.
    pub status: String,
    /// It exited by itself after SIGTERM with status 0.
    pub clean: bool,
    /// It did not exit within the timeout and was sent SIGKILL.
    pub killed: bool,
}

struct Slot {
    spec: ChildSpec,
    child: Option<Child>,
    started: Instant,
    backoff: Backoff,
    restart_at: Option<Instant>,
    restarts: u32,
}

/// The supervised children of one stack, in start order.
pub struct Supervisor {
    prefix: String,
    slots: Vec<Slot>,
    /// A dead-node cleanup failed (another process of the prefix may have
    /// been cleaning the same node): retried on every poll until it passes.
    cleanup_pending: bool,
    /// `runtime.cpu_dma_latency_us`, held while the stack runs.
    cpu_latency: Option<CpuLatencyRequest>,
}

fn spawn(spec: &ChildSpec) -> Result<Child, SuperviseError> {
    let mut cmd = Command::new(&spec.program);
    cmd.args(&spec.args)
        .stdin(Stdio::null())
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit())
        .process_group(0);
    // SAFETY: getpid(2) is always safe.
    let parent = unsafe { libc::getpid() };
    // SAFETY: the closure runs between fork and exec and calls only the
    // async-signal-safe prctl(2), getppid(2) and raise(3).
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher died between fork and prctl: go with it.
            if libc::getppid() != parent {
                libc::raise(libc::SIGTERM);
            }
            Ok(())
        });
    }
    cmd.spawn().map_err(|e| SuperviseError::Spawn {
        name: spec.name.clone(),
        program: spec.program.clone(),
        reason: e.to_string(),
    })
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on the pid of our own child, which has not been reaped
    // yet (reaping happens only through the `Child`), so it is still ours.
    unsafe { libc::kill(child.id() as i32, sig) };
}

impl Supervisor {
    /// Starts every child of `specs` in order, the restart back-off from
    /// `runtime` (`restart_backoff_*`), after asking the kernel for
    /// `runtime.cpu_dma_latency_us` when set (held until the supervisor is
    /// dropped; a warning on stderr where it is not permitted). When one
    /// child cannot be started, the ones already started are stopped again
    /// and the error is returned.
    pub fn start(
        specs: Vec<ChildSpec>,
        prefix: &str,
        runtime: &RuntimeConfig,
    ) -> Result<Self, SuperviseError> {
        let cpu_latency = runtime
            .cpu_dma_latency_us
            .and_then(|us| match request_cpu_latency(us) {
                Ok(r) => Some(r),
                Err(e) => {
                    eprintln!(
                        "claploc: warning: runtime.cpu_dma_latency_us = {us} not applied ({e}; needs root or write access, see deploy/); idle cores keep the kernel's own idle policy"
                    );
                    None
                }
            });
        let mut sup = Supervisor {
            prefix: prefix.to_string(),
            slots: Vec::with_capacity(specs.len()),
            cleanup_pending: false,
            cpu_latency,
        };
        for spec in specs {
            match spawn(&spec) {
                Ok(child) => sup.slots.push(Slot {
                    spec,
                    child: Some(child),
                    started: Instant::now(),
                    backoff: Backoff::new(runtime),
                    restart_at: None,
                    restarts: 0,
                }),
                Err(e) => {
                    sup.stop(Duration::from_secs(2));
                    return Err(e);
                }
            }
        }
        Ok(sup)
    }

    /// Reaps children that exited (cleaning up the prefix's dead nodes right
    /// away) and restarts those whose back-off has passed; what happened is
    /// appended to `events`. A child that exited with
    /// [`STARTUP_ERROR_EXIT_CODE`] is an error (the caller should
    /// [`stop`](Supervisor::stop) the rest).
    pub fn poll(&mut self, now: Instant, events: &mut Vec<Event>) -> Result<(), SuperviseError> {
        let mut fatal = None;
        for i in 0..self.slots.len() {
            let exited = match self.slots[i].child.as_mut().map(Child::try_wait) {
                Some(Ok(Some(status))) => Some(status),
                // ECHILD cannot happen for a child we have not reaped; treat
                // any other error as "still running" and look again later.
                Some(Ok(None)) | Some(Err(_)) | None => None,
            };
            if let Some(status) = exited {
                let cleanup = self.cleanup();
                let slot = &mut self.slots[i];
                let pid = slot.child.take().map_or(0, |c| c.id());
                let ran_for = now.saturating_duration_since(slot.started);
                if status.code() == Some(STARTUP_ERROR_EXIT_CODE) && fatal.is_none() {
                    fatal = Some(SuperviseError::StartupFailed {
                        name: slot.spec.name.clone(),
                        status: describe_status(&status),
                    });
                }
                let restart_in = slot.backoff.after_death(ran_for);
                slot.restart_at = Some(now + restart_in);
                events.push(Event::Exited {
                    name: slot.spec.name.clone(),
                    pid,
                    status: describe_status(&status),
                    ran_for,
                    restart_in,
                    cleanup,
                });
            }
        }
        if let Some(e) = fatal {
            return Err(e);
        }
        if self.cleanup_pending {
            self.cleanup();
        }
        for slot in &mut self.slots {
            if slot.restart_at.is_some_and(|at| at <= now) {
                slot.restart_at = None;
                let child = spawn(&slot.spec)?;
                slot.restarts += 1;
                slot.started = now;
                events.push(Event::Restarted {
                    name: slot.spec.name.clone(),
                    pid: child.id(),
                    restarts: slot.restarts,
                });
                slot.child = Some(child);
            }
        }
        Ok(())
    }

    /// Removes the stale resources of the prefix's dead nodes (a failure to
    /// list them counts as one failed cleanup); a failure is retried on the
    /// next poll.
    fn cleanup(&mut self) -> CleanupReport {
        let report = admin::cleanup_dead_nodes_of_prefix(&self.prefix).unwrap_or(CleanupReport {
            cleaned: 0,
            failed: 1,
        });
        self.cleanup_pending = report.failed > 0;
        report
    }

    /// The children: name and pid of the running process (`None` while it
    /// waits for a restart).
    pub fn children(&self) -> impl Iterator<Item = (&str, Option<u32>)> {
        self.slots
            .iter()
            .map(|s| (s.spec.name.as_str(), s.child.as_ref().map(Child::id)))
    }

    /// Restarts of `name` so far.
    pub fn restarts(&self, name: &str) -> u32 {
        self.slots
            .iter()
            .find(|s| s.spec.name == name)
            .map_or(0, |s| s.restarts)
    }

    /// The iceoryx2 prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The CPU wake-up latency request in effect, us (`None`: none asked
    /// for, or not permitted).
    pub fn cpu_latency_us(&self) -> Option<u32> {
        self.cpu_latency.as_ref().map(|r| r.latency_us)
    }

    /// Stops every child in start order: SIGTERM, then up to `timeout` for
    /// it to exit, SIGKILL when it did not. Pending restarts are cancelled.
    /// Afterwards the prefix's dead nodes (of killed children, or of any
    /// other crashed process) are cleaned up; nothing else of the prefix is
    /// removed.
    pub fn stop(&mut self, timeout: Duration) -> Vec<Stopped> {
        let mut out = Vec::with_capacity(self.slots.len());
        for slot in &mut self.slots {
            slot.restart_at = None;
            let Some(mut child) = slot.child.take() else {
                out.push(Stopped {
                    name: slot.spec.name.clone(),
                    status: "not running".to_string(),
                    clean: true,
                    killed: false,
                });
                continue;
            };
            signal(&child, libc::SIGTERM);
            let deadline = Instant::now() + timeout;
            let mut status = None;
            while Instant::now() < deadline {
                if let Ok(Some(s)) = child.try_wait() {
                    status = Some(s);
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            let killed = status.is_none();
            let status = match status {
                Some(s) => Ok(s),
                None => {
                    signal(&child, libc::SIGKILL);
                    child.wait()
                }
            };
            out.push(match status {
                Ok(s) => Stopped {
                    name: slot.spec.name.clone(),
                    status: describe_status(&s),
                    clean: s.success() && !killed,
                    killed,
                },
                Err(e) => Stopped {
                    name: slot.spec.name.clone(),
                    status: format!("could not be waited for: {e}"),
                    clean: false,
                    killed,
                },
            });
        }
        // Killed children left their nodes; a clean exit leaves nothing, and
        // then this finds nothing to do.
        self.cleanup();
        out
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        if self.slots.iter().any(|s| s.child.is_some()) {
            self.stop(Duration::from_secs(2));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(name: &str, script: &str) -> ChildSpec {
        ChildSpec {
            name: name.to_string(),
            program: PathBuf::from("/bin/sh"),
            args: vec!["-c".into(), script.into()],
        }
    }

    fn fast_backoff() -> RuntimeConfig {
        RuntimeConfig {
            restart_backoff_initial_s: 0.05,
            restart_backoff_max_s: 0.2,
            restart_backoff_reset_s: 10.0,
            ..RuntimeConfig::default()
        }
    }

    fn prefix(test: &str) -> String {
        format!("clsup{}_{test}_", std::process::id())
    }

    /// Polls until `until` holds for the events so far (bounded, no timing assert).
    fn poll_until(sup: &mut Supervisor, until: impl Fn(&[Event]) -> bool) -> Vec<Event> {
        let mut events = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(20);
        while !until(&events) {
            assert!(Instant::now() < deadline, "no such events: {events:?}");
            sup.poll(Instant::now(), &mut events).unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
        events
    }

    #[test]
    fn a_child_that_dies_is_reported_and_restarted_with_growing_delays() {
        let mut sup = Supervisor::start(
            vec![sh("crasher", "exit 3"), sh("steady", "sleep 30")],
            &prefix("crash"),
            &fast_backoff(),
        )
        .unwrap();
        let events = poll_until(&mut sup, |e| {
            e.iter()
                .filter(|e| matches!(e, Event::Restarted { .. }))
                .count()
                >= 2
        });
        let exits: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                Event::Exited {
                    name,
                    status,
                    restart_in,
                    ..
                } => Some((name.as_str(), status.as_str(), *restart_in)),
                _ => None,
            })
            .collect();
        assert!(exits.len() >= 2, "{events:?}");
        assert!(
            exits
                .iter()
                .all(|e| e.0 == "crasher" && e.1 == "exited with status 3")
        );
        assert_eq!(exits[0].2, Duration::from_millis(50));
        assert_eq!(exits[1].2, Duration::from_millis(100), "doubled");
        assert!(sup.restarts("crasher") >= 2);
        assert_eq!(sup.restarts("steady"), 0);
        let stopped = sup.stop(Duration::from_secs(5));
        let steady = stopped.iter().find(|s| s.name == "steady").unwrap();
        assert!(!steady.killed, "sleep ends on SIGTERM: {steady:?}");
        assert_eq!(
            steady.status,
            format!("killed by signal {} (SIGTERM)", libc::SIGTERM)
        );
    }

    #[test]
    fn a_kill_is_reported_with_its_signal() {
        let mut sup = Supervisor::start(
            vec![sh("victim", "sleep 30")],
            &prefix("kill"),
            &fast_backoff(),
        )
        .unwrap();
        let (_, pid) = sup.children().next().unwrap();
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(pid.unwrap() as i32, libc::SIGKILL) };
        let events = poll_until(&mut sup, |e| {
            e.iter().any(|e| matches!(e, Event::Restarted { .. }))
        });
        match &events[0] {
            Event::Exited { name, status, .. } => {
                assert_eq!(name, "victim");
                assert_eq!(status, "killed by signal 9 (SIGKILL)");
            }
            e => panic!("{e:?}"),
        }
        let new_pid = sup.children().next().unwrap().1.unwrap();
        assert_ne!(Some(new_pid), pid);
        sup.stop(Duration::from_secs(5));
    }

    #[test]
    fn stop_is_in_order_and_kills_a_child_that_ignores_sigterm() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("order");
        let log_s = log.display().to_string();
        let polite = |n: &str| {
            sh(
                n,
                &format!("trap 'echo {n} >> {log_s}; exit 0' TERM; while :; do sleep 0.01; done"),
            )
        };
        let mut sup = Supervisor::start(
            vec![
                polite("first"),
                sh("stubborn", "trap '' TERM; while :; do sleep 0.01; done"),
                polite("last"),
            ],
            &prefix("order"),
            &fast_backoff(),
        )
        .unwrap();
        // let the shells install their traps
        std::thread::sleep(Duration::from_millis(300));
        let stopped = sup.stop(Duration::from_millis(300));
        let names: Vec<_> = stopped.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["first", "stubborn", "last"]);
        assert!(stopped[0].clean && !stopped[0].killed, "{stopped:?}");
        assert!(stopped[1].killed && !stopped[1].clean, "{stopped:?}");
        assert_eq!(stopped[1].status, "killed by signal 9 (SIGKILL)");
        assert!(stopped[2].clean, "{stopped:?}");
        assert_eq!(std::fs::read_to_string(&log).unwrap(), "first\nlast\n");
        assert!(sup.children().all(|(_, pid)| pid.is_none()));
    }

    #[test]
    fn a_missing_binary_is_a_clear_error_and_stops_the_started_ones() {
        let missing = ChildSpec {
            name: "fusion".into(),
            program: PathBuf::from("/nonexistent/claploc-fusion"),
            args: vec![],
        };
        let err = Supervisor::start(
            vec![sh("ok", "sleep 30"), missing],
            &prefix("missing"),
            &fast_backoff(),
        )
        .err()
        .unwrap();
        let text = err.to_string();
        assert!(
            text.starts_with("cannot start fusion (/nonexistent/claploc-fusion): "),
            "{text}"
        );
    }

    #[test]
    fn exit_code_two_is_a_startup_failure_not_restarted() {
        let mut sup = Supervisor::start(
            vec![sh("broken", "echo 'broken: bad config' >&2; exit 2")],
            &prefix("startup"),
            &fast_backoff(),
        )
        .unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut events = Vec::new();
        let err = loop {
            assert!(Instant::now() < deadline, "no startup failure seen");
            if let Err(e) = sup.poll(Instant::now(), &mut events) {
                break e;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        assert_eq!(
            err,
            SuperviseError::StartupFailed {
                name: "broken".into(),
                status: "exited with status 2".into()
            }
        );
        assert_eq!(sup.restarts("broken"), 0);
        sup.stop(Duration::from_secs(1));
    }

    #[test]
    fn service_specs_follow_the_binary_contract() {
        let s = ChildSpec::service(
            "clap-local",
            Path::new("/opt/claploc/bin/claploc"),
            Path::new("/etc/claploc.toml"),
            "robot3_",
        );
        assert_eq!(s.program, PathBuf::from("/opt/claploc/bin/claploc"));
        let args: Vec<_> = s.args.iter().map(|a| a.to_str().unwrap()).collect();
        assert_eq!(
            args,
            [
                "service",
                "clap-local",
                "--config",
                "/etc/claploc.toml",
                "--prefix",
                "robot3_"
            ]
        );
    }
}

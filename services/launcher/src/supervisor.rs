//! The supervisor: starts the children, reaps, cleans up and restarts them, and stops them in order.

use crate::STARTUP_ERROR_EXIT_CODE;
use crate::report::{Event, Stopped, SuperviseError, describe_status};
use crate::spec::ChildSpec;
use claploc_runtime::Backoff;
use claploc_runtime::admin::{self, CleanupReport};
use claploc_runtime::process::{CpuLatencyRequest, request_cpu_latency};
use claploc_runtime::{Subscriber, topics};
use iceoryx2::prelude::*;
use rt_config::RuntimeConfig;
use shared_types::Health;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Slot {
    spec: ChildSpec,
    child: Option<Child>,
    started: Instant,
    backoff: Backoff,
    restart_at: Option<Instant>,
    restarts: u32,
    /// When the running child last published its health (`None`: not yet
    /// since its start, so not watched).
    last_health: Option<Instant>,
}

/// The watchdog's view of the stack: every service's `Health`.
struct Watchdog {
    health: Subscriber<Health>,
    timeout: Duration,
    // after the subscriber, which it outlives
    _node: Node<ipc::Service>,
}

impl Watchdog {
    fn new(prefix: &str, timeout: Duration) -> Result<Self, String> {
        let node = admin::create_node("launcher", prefix).map_err(|e| e.to_string())?;
        let health = Subscriber::new(&node, &topics::HEALTH).map_err(|e| e.to_string())?;
        Ok(Self {
            health,
            timeout,
            _node: node,
        })
    }
}

/// How long a child has been silent when a watchdog with `timeout` takes
/// it as hung at `now`: it runs, it reported its health at `last_health`,
/// and not since `timeout`. `None`: not hung (or not watched yet).
fn silent_for(
    running: bool,
    last_health: Option<Instant>,
    now: Instant,
    timeout: Duration,
) -> Option<Duration> {
    let silent = now.saturating_duration_since(last_health?);
    (running && silent > timeout).then_some(silent)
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
    /// `runtime.watchdog_s` when it is not 0.
    watchdog: Option<Watchdog>,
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
        let watchdog = (runtime.watchdog_s > 0.0)
            .then(|| Watchdog::new(prefix, Duration::from_secs_f64(runtime.watchdog_s)))
            .and_then(|w| match w {
                Ok(w) => Some(w),
                Err(e) => {
                    eprintln!(
                        "claploc: warning: runtime.watchdog_s = {} not applied ({e}): a hung service is not restarted",
                        runtime.watchdog_s
                    );
                    None
                }
            });
        let mut sup = Supervisor {
            prefix: prefix.to_string(),
            slots: Vec::with_capacity(specs.len()),
            cleanup_pending: false,
            cpu_latency,
            watchdog,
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
                    last_health: None,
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
                let cleaning = Instant::now();
                let cleanup = self.cleanup();
                let cleanup_took = cleaning.elapsed();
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
                    cleanup_took,
                });
            }
        }
        if let Some(e) = fatal {
            return Err(e);
        }
        if self.cleanup_pending {
            self.cleanup();
        }
        self.watch(now, events);
        for slot in &mut self.slots {
            if slot.restart_at.is_some_and(|at| at <= now) {
                slot.restart_at = None;
                let child = spawn(&slot.spec)?;
                slot.restarts += 1;
                slot.started = now;
                slot.last_health = None;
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

    /// The watchdog: notes each running child's health reports, and kills a
    /// child that reported once and then not for `runtime.watchdog_s` (the
    /// next poll reaps it and restarts it as any child that died).
    fn watch(&mut self, now: Instant, events: &mut Vec<Event>) {
        let Some(w) = &self.watchdog else { return };
        let slots = &mut self.slots;
        // a receive error is the transport's, not a child's: look again on
        // the next poll
        let _ = w.health.drain(|h| {
            if let Some(s) = slots
                .iter_mut()
                .find(|s| s.child.is_some() && s.spec.name == h.service_name())
            {
                s.last_health = Some(now);
            }
        });
        w.health.clear_notifications();
        for slot in slots.iter_mut() {
            let running = slot.child.is_some();
            let Some(silent) = silent_for(running, slot.last_health, now, w.timeout) else {
                continue;
            };
            slot.last_health = None;
            if let Some(child) = &slot.child {
                signal(child, libc::SIGKILL);
                events.push(Event::Unresponsive {
                    name: slot.spec.name.clone(),
                    pid: child.id(),
                    silent_for: silent,
                });
            }
        }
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

    #[test]
    fn a_child_is_hung_once_it_reported_and_then_not_for_the_timeout() {
        let t0 = Instant::now();
        let timeout = Duration::from_secs(3);
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        // never reported since its start: not watched
        assert_eq!(silent_for(true, None, at(100.0), timeout), None);
        // within the timeout
        assert_eq!(silent_for(true, Some(at(1.0)), at(4.0), timeout), None);
        // past it
        assert_eq!(
            silent_for(true, Some(at(1.0)), at(4.5), timeout),
            Some(Duration::from_secs_f64(3.5))
        );
        // waiting for a restart: nothing to kill
        assert_eq!(silent_for(false, Some(at(1.0)), at(10.0), timeout), None);
        // a report stamped after `now` (polled late) is no silence
        assert_eq!(silent_for(true, Some(at(5.0)), at(4.0), timeout), None);
    }
}

//! [`Runtime`]: one process's node, its health, and its event loop.

use crate::admin::{CleanupReport, cleanup_dead_nodes, create_node};
use crate::clock::monotonic_ns;
use crate::error::RuntimeError;
use crate::health::{HealthCounters, RssReader};
use crate::port::{Input, Publisher, Subscriber};
use crate::process::{ProcessSetup, apply_process_settings};
use crate::shutdown::{self, ShutdownEvent};
use crate::timer::Timer;
use crate::topics::{self, Message, Topic};
use core::cell::{Cell, RefCell};
use core::ops::ControlFlow;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use rt_config::RuntimeConfig;
use shared_types::{Health, Progress, names};
use std::rc::Rc;
use std::time::Duration;

/// Why the event loop woke the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// New samples may be waiting on `inputs[i]` (drain it).
    Input(usize),
    /// A tick of the periodic timer; `missed` ticks passed unserved before
    /// it (already counted as deadline misses).
    Tick {
        /// Ticks missed since the previous one.
        missed: u64,
    },
    /// `readables[i]` of [`Runtime::run_with`] is readable (a datagram
    /// waits on the socket): read it until it would block. The loop wakes
    /// again while it stays readable.
    Readable(usize),
}

/// A file descriptor the event loop waits on beside its inputs (a UDP
/// socket): the WaitSet wakes when it is readable. It holds a duplicate of
/// the descriptor (the same socket; closed when this is dropped), so the
/// owner stays free to read it.
#[derive(Debug)]
pub struct Readable {
    fd: FileDescriptor,
}

impl Readable {
    /// A duplicate of `owner`'s descriptor.
    pub fn new(owner: &impl std::os::fd::AsFd) -> Result<Self, RuntimeError> {
        use std::os::fd::IntoRawFd;
        let dup = owner
            .as_fd()
            .try_clone_to_owned()
            .map_err(|e| RuntimeError::Os {
                call: "dup",
                reason: e.to_string(),
            })?;
        let raw = dup.into_raw_fd();
        let fd = FileDescriptor::new(raw).ok_or(RuntimeError::Os {
            call: "dup",
            reason: format!("descriptor {raw} is not valid"),
        })?;
        Ok(Self { fd })
    }
}

impl FileDescriptorBased for Readable {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for Readable {}

/// Why [`Runtime::run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// SIGINT or SIGTERM (the number) arrived.
    Signal(i32),
    /// [`shutdown::request`] was called.
    Requested,
    /// The step returned [`ControlFlow::Break`].
    Stopped,
}

/// One claploc process: its iceoryx2 node (named after the process, under
/// the stack's prefix), its health counters and report publisher, and the
/// event loop.
pub struct Runtime {
    name: String,
    prefix: String,
    health: HealthCounters,
    health_period: Duration,
    explicit_period: bool,
    health_pub: Publisher<Health>,
    health_errors: Cell<u64>,
    rss: RssReader,
    setup: ProcessSetup,
    lockstep: Option<Lockstep>,
    // Dropped last: the ports above belong to it.
    node: Node<ipc::Service>,
}

impl Runtime {
    /// The runtime of service `name` (one of
    /// [`RuntimeConfig::SERVICE_NAMES`], or any other process name) under
    /// `config`: applies the service's process settings (pinning, priority,
    /// mlockall; warnings go to stderr), installs the SIGINT/SIGTERM
    /// handlers and creates the node.
    pub fn new(name: &str, config: &RuntimeConfig) -> Result<Self, RuntimeError> {
        let setup = match config.service(name) {
            Some(s) => apply_process_settings(s),
            None => ProcessSetup::default(),
        };
        for w in &setup.warnings {
            tracing::warn!("{name}: {w}");
        }
        let health_period = Duration::from_secs_f64(1.0 / config.health_hz.clamp(0.01, 100.0));
        let mut rt = Self::create(name, &config.prefix, health_period, setup)?;
        if config.lockstep {
            rt.lockstep = Some(Lockstep::new(&rt.node, name)?);
        }
        Ok(rt)
    }

    /// A runtime for a tool or test process: the given prefix, no process
    /// settings, health at 1 Hz.
    pub fn with_prefix(name: &str, prefix: &str) -> Result<Self, RuntimeError> {
        Self::create(
            name,
            prefix,
            Duration::from_secs(1),
            ProcessSetup::default(),
        )
    }

    fn create(
        name: &str,
        prefix: &str,
        health_period: Duration,
        setup: ProcessSetup,
    ) -> Result<Self, RuntimeError> {
        set_log_level_from_env_or(LogLevel::Warn);
        shutdown::install()?;
        let node = create_node(name, prefix)?;
        let health_pub = Publisher::new(&node, &topics::HEALTH)?;
        Ok(Self {
            name: name.to_string(),
            prefix: prefix.to_string(),
            health: HealthCounters::new(0),
            health_period,
            explicit_period: false,
            health_pub,
            health_errors: Cell::new(0),
            rss: RssReader::new(),
            setup,
            lockstep: None,
            node,
        })
    }

    /// Sets the nominal period of one cycle: a cycle that takes longer is a
    /// deadline miss (default: none, or the tick period of [`Runtime::run`]).
    pub fn with_period(mut self, period: Duration) -> Self {
        self.health = HealthCounters::new(u64::try_from(period.as_nanos()).unwrap_or(u64::MAX));
        self.explicit_period = true;
        self
    }

    /// A publisher on `topic`.
    pub fn publisher<T: Message>(&self, topic: &Topic<T>) -> Result<Publisher<T>, RuntimeError> {
        let p = Publisher::new(&self.node, topic)?;
        if let (Some(l), Some(index)) = (&self.lockstep, names::counted_index(topic.name)) {
            l.ports.borrow_mut().push(Counted {
                index,
                read: false,
                count: p.published_counter(),
                listener: None,
            });
        }
        Ok(p)
    }

    /// A subscriber on `topic`.
    pub fn subscriber<T: Message>(&self, topic: &Topic<T>) -> Result<Subscriber<T>, RuntimeError> {
        let mut s = Subscriber::new(&self.node, topic)?;
        if let Some(l) = &self.lockstep {
            s.set_clock(Rc::clone(&l.clock));
            if let Some(index) = names::counted_index(topic.name) {
                l.ports.borrow_mut().push(Counted {
                    index,
                    read: true,
                    count: s.received_counter(),
                    listener: Some(s.listener_rc()),
                });
            }
        }
        Ok(s)
    }

    /// Whether the stack runs in lockstep (`runtime.lockstep`).
    pub fn lockstep(&self) -> bool {
        self.lockstep.is_some()
    }

    /// The service's time, ns: the host's monotonic clock, or in lockstep
    /// mode the newest stamp any of its subscribers has read (a lockstep
    /// replay runs on the recording's time, whatever its pace). Read it
    /// inside a drain callback to get the time of the sample at hand.
    pub fn now_ns(&self) -> u64 {
        match &self.lockstep {
            Some(l) => l.clock.get(),
            None => monotonic_ns(),
        }
    }

    /// Counts a rejected input under one of the service's reasons (see
    /// [`crate::HealthCounters::reject`]).
    pub fn reject(&self, reason: impl Into<usize>) {
        self.health.reject(reason);
    }

    /// The health counters.
    pub fn health(&self) -> &HealthCounters {
        &self.health
    }

    /// What the process setup applied and warned about.
    pub fn process_setup(&self) -> &ProcessSetup {
        &self.setup
    }

    /// The process (node) name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 node, for what the runtime does not wrap.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Removes the stale resources of the prefix's dead nodes.
    pub fn cleanup_dead_nodes(&self) -> CleanupReport {
        cleanup_dead_nodes(&self.node)
    }

    /// Publishes a health report now (the loop does it every health period).
    pub fn publish_health(&self, inputs: &[&dyn Input]) {
        let drops = inputs.iter().map(|i| i.drops()).sum();
        let report = self
            .health
            .report(&self.name, drops, self.rss.rss_bytes(), monotonic_ns());
        if let Err(e) = self.health_pub.publish(&report) {
            // Health is best effort: say it once, keep the service running.
            if self.health_errors.replace(self.health_errors.get() + 1) == 0 {
                tracing::warn!("{}: health report not published: {e}", self.name);
            }
        }
    }

    /// The event loop. Waits (no polling) on the listeners of `inputs`, on
    /// a periodic timerfd when `tick` is given, on the health timer and on
    /// the shutdown event; calls `step` once per woken input or tick, and
    /// accounts each call as a cycle. Notifications are consumed before
    /// `step` runs, so a step that ignores an input cannot make the loop spin.
    /// Returns on SIGINT/SIGTERM, [`shutdown::request`], or when `step`
    /// breaks; the caller then drops its ports and this runtime.
    pub fn run<F>(
        &self,
        inputs: &[&dyn Input],
        tick: Option<Duration>,
        step: F,
    ) -> Result<Exit, RuntimeError>
    where
        F: FnMut(Wake) -> ControlFlow<()>,
    {
        self.run_with(inputs, &[], tick, step)
    }

    /// [`Runtime::run`], also woken ([`Wake::Readable`]) when one of
    /// `readables` is readable: a socket is served as soon as a datagram
    /// arrives, without a polling tick.
    pub fn run_with<F>(
        &self,
        inputs: &[&dyn Input],
        readables: &[&Readable],
        tick: Option<Duration>,
        mut step: F,
    ) -> Result<Exit, RuntimeError>
    where
        F: FnMut(Wake) -> ControlFlow<()>,
    {
        let ws_err = |what: &str, e: String| RuntimeError::WaitSet {
            reason: format!("{what}: {e}"),
        };
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ws_err("create", format!("{e:?}")))?;
        let shutdown_event = ShutdownEvent::new()?;
        let shutdown_guard = waitset
            .attach_notification(&shutdown_event)
            .map_err(|e| ws_err("attach shutdown", format!("{e:?}")))?;
        let health_timer = Timer::periodic(self.health_period)?;
        let health_guard = waitset
            .attach_notification(&health_timer)
            .map_err(|e| ws_err("attach health timer", format!("{e:?}")))?;
        // lockstep: no timer (nothing may happen on the host's time), but
        // a wake on every counted input the step does not wait on itself
        let timer = match &self.lockstep {
            Some(_) => None,
            None => tick.map(Timer::periodic).transpose()?,
        };
        let timer_guard = match &timer {
            Some(t) => Some(
                waitset
                    .attach_notification(t)
                    .map_err(|e| ws_err("attach timer", format!("{e:?}")))?,
            ),
            None => None,
        };
        let mut input_guards = Vec::with_capacity(inputs.len());
        for (i, input) in inputs.iter().enumerate() {
            input_guards.push(
                waitset
                    .attach_notification(input.listener())
                    .map_err(|e| ws_err(&format!("attach input {i}"), format!("{e:?}")))?,
            );
        }
        let mut readable_guards = Vec::with_capacity(readables.len());
        for (i, r) in readables.iter().enumerate() {
            readable_guards.push(
                waitset
                    .attach_notification(*r)
                    .map_err(|e| ws_err(&format!("attach descriptor {i}"), format!("{e:?}")))?,
            );
        }
        let extra: Vec<Rc<Listener<ipc::Service>>> = match &self.lockstep {
            Some(l) => l.extra_listeners(inputs),
            None => Vec::new(),
        };
        let mut extra_guards = Vec::with_capacity(extra.len());
        for (i, listener) in extra.iter().enumerate() {
            extra_guards.push(
                waitset
                    .attach_notification(listener.as_ref())
                    .map_err(|e| ws_err(&format!("attach lockstep input {i}"), format!("{e:?}")))?,
            );
        }
        if let Some(l) = &self.lockstep {
            // the replayer learns the service is up (and what it reads)
            l.report(&self.name, true);
        }
        if !self.explicit_period {
            // A periodic loop's deadline is its tick unless set otherwise;
            // an event-driven loop without a period has none.
            self.health
                .set_period_ns(tick.map_or(0, |t| u64::try_from(t.as_nanos()).unwrap_or(u64::MAX)));
        }
        let mut stopped = false;
        loop {
            if let Some(s) = shutdown::requested() {
                return Ok(if s < 0 {
                    Exit::Requested
                } else {
                    Exit::Signal(s)
                });
            }
            if stopped {
                return Ok(Exit::Stopped);
            }
            let mut cycle = |w: Wake| -> bool {
                let t0 = monotonic_ns();
                let flow = step(w);
                let dt = monotonic_ns().saturating_sub(t0);
                self.health.cycle(dt);
                if let Some(l) = &self.lockstep {
                    l.report(&self.name, false);
                }
                flow.is_break()
            };
            let result = waitset.wait_and_process_once(|id| {
                if id.has_event_from(&shutdown_guard) {
                    return CallbackProgression::Stop;
                }
                if id.has_event_from(&health_guard) {
                    health_timer.take_ticks();
                    self.publish_health(inputs);
                    if let Some(l) = &self.lockstep {
                        l.report(&self.name, true);
                    }
                    return CallbackProgression::Continue;
                }
                if let (Some(g), Some(t)) = (&timer_guard, &timer)
                    && id.has_event_from(g)
                {
                    let n = t.take_ticks();
                    if n == 0 {
                        return CallbackProgression::Continue;
                    }
                    if n > 1 {
                        self.health.missed(n - 1);
                    }
                    if cycle(Wake::Tick { missed: n - 1 }) {
                        stopped = true;
                        return CallbackProgression::Stop;
                    }
                    return CallbackProgression::Continue;
                }
                for (i, g) in input_guards.iter().enumerate() {
                    if id.has_event_from(g) {
                        inputs[i].clear_notifications();
                        if cycle(Wake::Input(i)) {
                            stopped = true;
                            return CallbackProgression::Stop;
                        }
                        return CallbackProgression::Continue;
                    }
                }
                for (i, g) in readable_guards.iter().enumerate() {
                    if id.has_event_from(g) {
                        if cycle(Wake::Readable(i)) {
                            stopped = true;
                            return CallbackProgression::Stop;
                        }
                        return CallbackProgression::Continue;
                    }
                }
                for (listener, g) in extra.iter().zip(&extra_guards) {
                    if id.has_event_from(g) {
                        // as a tick: the step reads its other inputs then
                        let _ = listener.try_wait(|_| {});
                        if cycle(Wake::Tick { missed: 0 }) {
                            stopped = true;
                            return CallbackProgression::Stop;
                        }
                        break;
                    }
                }
                CallbackProgression::Continue
            });
            match result {
                Ok(WaitSetRunResult::AllEventsHandled)
                | Ok(WaitSetRunResult::StopRequest)
                // A signal interrupted the wait: the flag check above decides.
                | Ok(WaitSetRunResult::Interrupt)
                | Ok(WaitSetRunResult::TerminationRequest) => {}
                Err(e) => return Err(ws_err("wait", format!("{e:?}"))),
            }
        }
    }
}

/// One counted port of a lockstep runtime.
struct Counted {
    /// Position in [`names::COUNTED`].
    index: usize,
    /// A subscriber (else a publisher).
    read: bool,
    count: Rc<Cell<u64>>,
    /// A subscriber's listener.
    listener: Option<Rc<Listener<ipc::Service>>>,
}

/// A runtime in lockstep mode (`runtime.lockstep`): its counted ports, its
/// clock (the newest stamp read) and its progress reports.
struct Lockstep {
    publisher: Publisher<Progress>,
    ports: RefCell<Vec<Counted>>,
    clock: Rc<Cell<u64>>,
    last: Cell<Progress>,
    errors: RefCell<crate::service::ThinnedLog>,
}

impl Lockstep {
    fn new(node: &Node<ipc::Service>, name: &str) -> Result<Self, RuntimeError> {
        let mut last = Progress::default();
        last.set_service(name);
        Ok(Self {
            publisher: Publisher::new(node, &topics::PROGRESS)?,
            ports: RefCell::new(Vec::new()),
            clock: Rc::new(Cell::new(0)),
            last: Cell::new(last),
            errors: RefCell::new(crate::service::ThinnedLog::new(
                name.to_string(),
                "progress publish",
            )),
        })
    }

    /// The counted subscribers' listeners that `inputs` do not hold.
    fn extra_listeners(&self, inputs: &[&dyn Input]) -> Vec<Rc<Listener<ipc::Service>>> {
        let mut out: Vec<Rc<Listener<ipc::Service>>> = Vec::new();
        for l in self
            .ports
            .borrow()
            .iter()
            .filter_map(|p| p.listener.as_ref())
        {
            let held = inputs
                .iter()
                .any(|i| core::ptr::eq(i.listener(), l.as_ref()))
                || out.iter().any(|o| Rc::ptr_eq(o, l));
            if !held {
                out.push(Rc::clone(l));
            }
        }
        out
    }

    /// Publishes the counts when they changed since the last report (or
    /// always with `force`). Best effort: a lost report is repeated with
    /// the next one.
    fn report(&self, name: &str, force: bool) {
        let mut p = Progress::default();
        p.set_service(name);
        for port in self.ports.borrow().iter() {
            let bit = 1u32 << port.index;
            if port.read {
                p.reads |= bit;
                p.received[port.index] += port.count.get();
            } else {
                p.writes |= bit;
                p.published[port.index] += port.count.get();
            }
        }
        let last = self.last.get();
        if !force
            && (p.reads, p.writes, p.received, p.published)
                == (last.reads, last.writes, last.received, last.published)
        {
            return;
        }
        p.header.stamp_ns = monotonic_ns();
        if let Err(e) = self.publisher.publish(&p) {
            self.errors.borrow_mut().error(&e);
        }
        self.last.set(p);
    }
}

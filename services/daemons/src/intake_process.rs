//! `claploc-intake`: validates landmark frames and publishes them for the
//! localizer.
//!
//! Reads `LandmarkFrame`s a vision process publishes on `claploc/detections`
//! (and, with `--scenario FILE` or `--stdin`, the `landmarks` records of the
//! scenario format, and with `[intake] udp_bind` the datagrams of the UDP
//! adapter), checks each with [`intake::FrameValidator`], paces them
//! with [`intake::RateLimiter`] and publishes them on `claploc/landmarks`.
//! A UDP datagram may also carry a reset (`intake::udp`, JSON or binary,
//! the same allow-list): it is published on `claploc/reset` as it came;
//! or an IMU sample or leg kinematics, published on `claploc/imu` and
//! `claploc/kinematics` for the InEKF (each port opened at the first such
//! datagram, so a robot that publishes into shared memory keeps both
//! publisher slots of those services).
//! Datagrams the kernel dropped for the socket (its receive buffer full:
//! Linux `SO_RXQ_OVFL`) count as lost inputs in `Health::drops`.
//! Rejections are counted in `Health` under the [`intake::reason`] codes and
//! logged at most once per second per reason (through `tracing`, filtered
//! by `CLAPLOC_LOG`). Exits 0 on SIGINT/SIGTERM,
//! 2 with a one-line message when it cannot start.

use clap::Parser;
use claploc_runtime::service::{self, ServiceArgs, ServiceError, ThinnedLog};
use claploc_runtime::{Message, Publisher, Readable, Runtime, Topic, Wake, monotonic_ns, topics};
use intake::adapter::{Adapter, AdapterEvent};
use intake::udp::{Datagram, UdpInput};
use intake::{FrameValidator, Offer, RateLimiter, Reason, RejectLog};
use shared_types::LandmarkFrame;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "intake";

/// The vision intake of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-intake", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
    /// Also play the `landmarks` records of this scenario file, at their pace.
    #[arg(long, value_name = "FILE", conflicts_with = "stdin")]
    scenario: Option<PathBuf>,
    /// Also play `landmarks` records of the scenario format read from stdin.
    #[arg(long)]
    stdin: bool,
}

/// The process: parses its command line (its first item is the program's
/// name), runs until SIGINT/SIGTERM.
pub fn main_from(command_line: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    service::main_from("claploc-intake", command_line, run)
}

/// Datagrams read from the UDP socket per wake-up at most (the loop wakes
/// again at once while more wait; a flood beyond the socket buffer is
/// dropped by the kernel, and counted).
const UDP_PER_WAKE: usize = 256;

/// Everything the loop's callback changes.
struct Intake {
    validator: FrameValidator,
    /// The UDP stream's own time base.
    udp_validator: FrameValidator,
    limiter: RateLimiter,
    log: RejectLog,
    out: LandmarkFrame,
    publish_errors: ThinnedLog,
    last_error_ns: u64,
    /// The socket's kernel drops already counted in the health.
    kernel_drops: u64,
}

impl Intake {
    fn reject(&mut self, rt: &Runtime, reason: Reason, n: u64, now: u64, detail: &str) {
        for _ in 0..n {
            rt.reject(reason);
        }
        if let Some(count) = self.log.note(reason, n, now) {
            tracing::warn!("{NAME}: rejected {count} x {reason}{detail}");
        }
    }

    fn frame(
        &mut self,
        rt: &Runtime,
        publisher: &Publisher<LandmarkFrame>,
        frame: &LandmarkFrame,
        now: u64,
        udp: bool,
    ) {
        let validator = if udp {
            &mut self.udp_validator
        } else {
            &mut self.validator
        };
        match validator.validate(frame, now, &mut self.out) {
            Err(code) => self.reject(rt, code, 1, now, ""),
            Ok(accepted) => {
                for (reason, n) in accepted.counts() {
                    self.reject(rt, reason, n as u64, now, "");
                }
                match self.limiter.offer(&self.out, now) {
                    Offer::Publish => {
                        let out = self.out;
                        self.publish(publisher, &out);
                    }
                    Offer::Held => {}
                    Offer::Replaced => self.reject(rt, Reason::RateLimited, 1, now, ""),
                }
            }
        }
    }

    /// A socket error: logged at most once per second, never fatal.
    fn log_error(&mut self, now: u64, e: &str) {
        if now.saturating_sub(self.last_error_ns) >= 1_000_000_000 || self.last_error_ns == 0 {
            self.last_error_ns = now.max(1);
            tracing::error!("{NAME}: {e}");
        }
    }

    fn publish(&mut self, publisher: &Publisher<LandmarkFrame>, frame: &LandmarkFrame) {
        if let Err(e) = publisher.publish(frame) {
            self.publish_errors.error(&e);
        }
    }
}

/// A publisher opened when the first message for it comes: `None` before,
/// `Some(Err)` after it could not be opened (said once, not retried).
type LazyPort<T> = Option<Result<Publisher<T>, ()>>;

/// Publishes `m` (its origin: the datagram's arrival `now`) on `topic`,
/// opening the port first when this is its first message.
fn publish_sample<T: Message + shared_types::Stamped>(
    rt: &Runtime,
    state: &mut Intake,
    port: &mut LazyPort<T>,
    topic: &Topic<T>,
    mut m: T,
    now: u64,
) {
    let port = port.get_or_insert_with(|| match rt.publisher(topic) {
        Ok(p) => {
            tracing::info!("{NAME}: publishing UDP samples on {}", topic.name);
            Ok(p)
        }
        Err(e) => {
            tracing::error!("{NAME}: cannot publish UDP samples on {}: {e}", topic.name);
            Err(())
        }
    });
    if let Ok(p) = port {
        m.header_mut().origin_ns = now;
        if let Err(e) = p.publish(&m) {
            state.publish_errors.error(&e);
        }
    }
}

fn run(args: Args) -> Result<(), ServiceError> {
    let config = args.service.load()?;
    let mut adapters: Vec<Adapter> = Vec::new();
    if let Some(path) = &args.scenario {
        adapters.push(Adapter::scenario_file(path).map_err(ServiceError::Input)?);
    }
    if args.stdin {
        adapters.push(Adapter::stdin());
    }

    let tick = Duration::from_secs_f64(1.0 / config.intake.max_rate_hz);
    let mut udp = UdpInput::bind(&config.intake).map_err(|e| ServiceError::Input(e.to_string()))?;
    if let Some(addr) = udp.as_ref().and_then(|u| u.local_addr()) {
        tracing::info!("{NAME}: UDP adapter on {addr}");
    }
    let rt = Runtime::new(NAME, &config.runtime)?.with_period(tick);
    let detections = rt.subscriber(&topics::DETECTIONS)?;
    let landmarks = rt.publisher(&topics::LANDMARKS)?;
    // resets over UDP go to fusion and the verifier as they came
    let resets = match &udp {
        Some(_) => Some(rt.publisher(&topics::RESET)?),
        None => None,
    };
    let mut imu: LazyPort<shared_types::ImuSample> = None;
    let mut kinematics: LazyPort<shared_types::LegKinematics> = None;
    let mut state = Intake {
        validator: FrameValidator::new(&config),
        udp_validator: FrameValidator::new(&config),
        limiter: RateLimiter::new(config.intake.max_rate_hz, config.intake.max_burst),
        log: RejectLog::new(shared_types::stamp::Nanos::SECOND.ns()),
        out: LandmarkFrame::default(),
        publish_errors: ThinnedLog::new(NAME, "publish"),
        last_error_ns: 0,
        kernel_drops: 0,
    };

    // Shared-memory frames and datagrams on the socket wake the loop;
    // adapters and held frames are served on the tick (at the maximum
    // rate, so a held frame waits at most one interval).
    let readable = udp
        .as_ref()
        .map(|u| Readable::new(u.socket()))
        .transpose()?;
    let readables: Vec<&Readable> = readable.iter().collect();
    let exit = rt.run_with(&[&detections], &readables, Some(tick), |wake| {
        let now = monotonic_ns();
        if let Wake::Input(_) = wake {
            // the service's time: the host clock, or the frame's own
            // stamp in a lockstep replay (as the offline run has it)
            let drained = detections.drain(|f| state.frame(&rt, &landmarks, f, rt.now_ns(), false));
            if let Err(e) = drained {
                tracing::error!("{NAME}: {e}");
            }
        }
        for a in adapters.iter_mut() {
            while let Some(ev) = a.try_next() {
                match ev {
                    AdapterEvent::Frame { frame, overflow } => {
                        if overflow > 0 {
                            state.reject(&rt, Reason::Capped, overflow as u64, now, "");
                        }
                        state.frame(&rt, &landmarks, &frame, now, false);
                    }
                    AdapterEvent::BadRecord(m) => {
                        state.reject(&rt, Reason::BadRecord, 1, now, &format!(": {m}"))
                    }
                    AdapterEvent::Ended(None) => {
                        tracing::info!("{NAME}: adapter {} reached its end", a.name())
                    }
                    AdapterEvent::Ended(Some(m)) => {
                        tracing::warn!("{NAME}: adapter {} stopped: {m}", a.name())
                    }
                }
            }
        }
        if let (Wake::Readable(_), Some(u)) = (wake, udp.as_mut()) {
            let polled = u.poll(UDP_PER_WAKE, |d| match d {
                Datagram::Frame(mut d) => {
                    for (reason, n) in Reason::ALL.into_iter().zip(d.dropped) {
                        if n > 0 {
                            state.reject(&rt, reason, n as u64, now, " (udp)");
                        }
                    }
                    // the chain starts at the datagram's arrival
                    d.frame.header.origin_ns = now;
                    state.frame(&rt, &landmarks, &d.frame, now, true);
                }
                Datagram::Reset { mut request, from } => {
                    request.header.origin_ns = now;
                    if let Some(r) = &resets {
                        match r.publish(&request) {
                            Ok(_) => tracing::info!("{NAME}: reset from {from} published"),
                            Err(e) => state.log_error(now, &format!("reset: {e}")),
                        }
                    }
                }
                Datagram::Imu(m) => publish_sample(&rt, &mut state, &mut imu, &topics::IMU, m, now),
                Datagram::Kinematics(m) => publish_sample(
                    &rt,
                    &mut state,
                    &mut kinematics,
                    &topics::KINEMATICS,
                    m,
                    now,
                ),
                Datagram::Rejected { error, from } => state.reject(
                    &rt,
                    error.reason,
                    1,
                    now,
                    &format!(" (udp from {from}: {})", error.detail),
                ),
            });
            if let Err(e) = polled {
                state.log_error(now, &e.to_string());
            }
            // datagrams the kernel dropped (the receive buffer was full):
            // lost inputs, in the health's drops
            if let Some(total) = u.kernel_drops()
                && total > state.kernel_drops
            {
                rt.health().lost(total - state.kernel_drops);
                state.log_error(
                    now,
                    &format!(
                        "udp: the kernel dropped {} datagrams so far (receive buffer full)",
                        total
                    ),
                );
                state.kernel_drops = total;
            }
        }
        if let Some(frame) = state.limiter.take_due(rt.now_ns()) {
            state.publish(&landmarks, &frame);
        }
        ControlFlow::Continue(())
    })?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}

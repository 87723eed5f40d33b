//! `claploc view`: the live Foxglove view of a running stack. A separate,
//! read-only process: it subscribes to the services' topics over iceoryx2
//! (as `trace record` and `probe` do) and serves them to Foxglove through
//! the official Foxglove SDK's WebSocket server ([`server`]), in the
//! channels of the trace's Foxglove view ([`claploc_trace::foxglove`]: one
//! piece of code makes both), plus `/foxglove/view`, its own counters.
//!
//! It never slows the services: it only reads (iceoryx2's safe overflow
//! lets a reader that falls behind lose its oldest samples, the publisher
//! never waits, and the view counts the gaps), wakes on its own 50 Hz tick
//! instead of on every 500 Hz sample, and hands each message to the SDK,
//! which queues it for each client in a bounded backlog that loses its
//! oldest messages when the client does not keep up (it never blocks).

mod server;

use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::{Message, Runtime, Subscriber, Wake, monotonic_ns, shutdown, topics};
use claploc_trace::foxglove::{self, Input, Sources, View};
use server::{ChannelSpec, Options, Server, Stats};
use shared_types::Stamped;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

/// The view's own counters, once a second.
pub const VIEW_STATS_TOPIC: &str = "/foxglove/view";
/// How often the view reads the topics.
const TICK: Duration = Duration::from_millis(20);

/// Arguments of `claploc view`.
#[derive(clap::Args)]
pub struct Args {
    /// The stack shown; its config's field is drawn and its `[view]`
    /// (address, backlog) serves.
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
    /// IP:PORT to listen on, instead of the config's `view.address`.
    #[arg(long)]
    address: Option<String>,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// Wait up to this many seconds for the stack to come up before
    /// refusing (`run --view` and `demo --view` start the view with the
    /// services).
    #[arg(long, default_value_t = 0.0)]
    wait: f64,
}

/// The topics the view reads.
struct Taps {
    pose: Subscriber<shared_types::FusedPose>,
    truth: Subscriber<shared_types::TruthPose>,
    landmarks: Subscriber<shared_types::LandmarkFrame>,
    reset: Subscriber<shared_types::ResetRequest>,
    health: Subscriber<shared_types::Health>,
    hypotheses: Subscriber<shared_types::Hypotheses>,
    local: Subscriber<shared_types::LocalEstimate>,
    global: Subscriber<shared_types::GlobalEstimate>,
    particles: Subscriber<shared_types::Particles>,
    calibration: Subscriber<shared_types::Calibration>,
}

impl Taps {
    fn open(rt: &Runtime) -> Result<Self, String> {
        let e = |e: claploc_runtime::RuntimeError| e.to_string();
        Ok(Self {
            pose: rt.subscriber(&topics::POSE).map_err(e)?,
            truth: rt.subscriber(&topics::TRUTH).map_err(e)?,
            landmarks: rt.subscriber(&topics::LANDMARKS).map_err(e)?,
            reset: rt.subscriber(&topics::RESET).map_err(e)?,
            health: rt.subscriber(&topics::HEALTH).map_err(e)?,
            hypotheses: rt.subscriber(&topics::HYPOTHESES).map_err(e)?,
            local: rt.subscriber(&topics::LOCAL_ESTIMATE).map_err(e)?,
            global: rt.subscriber(&topics::GLOBAL_ESTIMATE).map_err(e)?,
            particles: rt.subscriber(&topics::PARTICLES).map_err(e)?,
            calibration: rt.subscriber(&topics::CALIBRATION).map_err(e)?,
        })
    }

    /// Messages lost on the topics (sequence gaps: the view fell behind).
    fn drops(&self) -> u64 {
        self.pose.drops()
            + self.truth.drops()
            + self.landmarks.drops()
            + self.reset.drops()
            + self.health.drops()
            + self.hypotheses.drops()
            + self.local.drops()
            + self.global.drops()
            + self.particles.drops()
            + self.calibration.drops()
    }
}

/// The message's time: its publication (or, unpublished, its measurement),
/// as a trace records it.
fn time_of<T: Stamped>(m: &T) -> u64 {
    let h = m.header();
    if h.publish_ns != 0 {
        h.publish_ns
    } else {
        h.stamp_ns
    }
}

/// Drains `sub` into the view; the number read.
fn drain<T: Message>(
    sub: &Subscriber<T>,
    view: &mut View,
    server: &Server,
    input: impl Fn(&T) -> Input<'_>,
) -> Result<usize, String> {
    sub.drain(|m| {
        view.on(input(m), time_of(m), &mut |ch, json| {
            server.publish(ch, time_of(m), json);
        })
    })
    .map_err(|e| e.to_string())
}

/// The server's channels: the view's, then the view's own counters.
fn channels(view: &View) -> Vec<ChannelSpec> {
    let spec = |topic: &str, schema_name: &str, schema: Vec<u8>| ChannelSpec {
        topic: topic.into(),
        encoding: foxglove::VIEW_ENCODING.into(),
        schema_name: schema_name.into(),
        schema_encoding: foxglove::VIEW_SCHEMA_ENCODING.into(),
        schema,
    };
    let mut c: Vec<ChannelSpec> = view
        .channels()
        .iter()
        .map(|c| spec(&c.topic, c.schema_name, c.schema.clone()))
        .collect();
    c.push(spec(
        VIEW_STATS_TOPIC,
        "claploc.ViewStats",
        foxglove::schema("claploc.ViewStats"),
    ));
    c
}

fn stats_json(s: &Stats, topic_drops: u64, read: u64) -> Vec<u8> {
    serde_json::json!({
        "read": read,
        "topic_drops": topic_drops,
        "published": s.published,
        "channels": s.channels,
        "clients": s.clients,
        "connections": s.connections,
        "subscriptions": s.subscriptions,
        "bad_client_messages": s.bad_client_messages,
        "refused": s.refused,
    })
    .to_string()
    .into_bytes()
}

/// Waits up to `wait_s` for a live node under `prefix`; then the check
/// every attaching command makes.
fn wait_for_stack(prefix: &str, wait_s: f64) -> Result<(), CliError> {
    let deadline = Instant::now() + Duration::from_secs_f64(wait_s);
    while Instant::now() < deadline
        && shutdown::requested().is_none()
        && attach::live_nodes(prefix)?.is_empty()
    {
        std::thread::sleep(Duration::from_millis(100));
    }
    attach::require_running("claploc view", prefix, "").map(|_| ())
}

/// Runs the command: exit 2 for bad arguments, a config or address that
/// cannot serve, or nothing running under the prefix.
pub fn run(a: Args) -> Result<(), CliError> {
    if let Some(d) = a.duration
        && !(d.is_finite() && d > 0.0 && d <= 86_400.0)
    {
        return Err(format!("--duration must be within (0, 86400] s (got {d})").into());
    }
    if !(a.wait.is_finite() && (0.0..=600.0).contains(&a.wait)) {
        return Err(format!("--wait must be within [0, 600] s (got {})", a.wait).into());
    }
    let config = a.stack.load()?;
    let prefix = config.runtime.prefix.clone();
    let address = match &a.address {
        Some(addr) => {
            let mut c = config.view.clone();
            c.address = addr.clone();
            let mut check = config.clone();
            check.view = c;
            check.validate().map_err(|e| format!("--address: {e}"))?;
            addr.clone()
        }
        None => config.view.address.clone(),
    };
    let field = config.field_dimensions().map_err(|e| e.to_string())?;
    shutdown::install().map_err(|e| e.to_string())?;
    wait_for_stack(&prefix, a.wait)?;
    let mut view = View::new(&field, Sources::ALL);
    let stats_channel = view.channels().len();
    let server = Server::start(
        &address,
        channels(&view),
        Options {
            name: "claploc view".into(),
            metadata: vec![("prefix".into(), prefix.clone())],
            client_backlog: config.view.client_backlog,
        },
    )
    .map_err(|e| {
        CliError::Usage(format!(
            "claploc view: {e} (set view.address in the config, or --address)"
        ))
    })?;
    let rt = Runtime::with_prefix("view", &prefix).map_err(|e| e.to_string())?;
    let taps = Taps::open(&rt)?;
    eprintln!(
        "claploc view: serving prefix {prefix:?} on ws://{} (Foxglove: Open connection, Foxglove WebSocket)",
        server.local_addr()
    );
    server.publish(0, monotonic_ns(), view.field_scene(monotonic_ns()));
    let start = Instant::now();
    let mut read = 0u64;
    let mut next_stats = Instant::now();
    let mut failure: Option<String> = None;
    let exit = rt
        .run(&[], Some(TICK), |w| {
            if let Wake::Tick { .. } = w {
                // reset requests before the poses that apply them (a reset
                // or a merge), poses before the landmark frames placed
                // under the pose of their time
                let res = (|| -> Result<usize, String> {
                    Ok(drain(&taps.reset, &mut view, &server, |m| Input::Reset(m))?
                        + drain(&taps.pose, &mut view, &server, |m| Input::Pose(m))?
                        + drain(&taps.truth, &mut view, &server, |m| Input::Truth(m))?
                        + drain(&taps.landmarks, &mut view, &server, |m| Input::Landmarks(m))?
                        + drain(&taps.health, &mut view, &server, |m| Input::Health(m))?
                        + drain(&taps.hypotheses, &mut view, &server, |m| {
                            Input::Hypotheses(m)
                        })?
                        + drain(&taps.local, &mut view, &server, |m| Input::Local(m))?
                        + drain(&taps.global, &mut view, &server, |m| Input::Global(m))?
                        + drain(&taps.particles, &mut view, &server, |m| Input::Particles(m))?
                        + drain(&taps.calibration, &mut view, &server, |m| {
                            Input::Calibration(m)
                        })?)
                })();
                match res {
                    Ok(n) => read += n as u64,
                    Err(e) => {
                        failure = Some(e);
                        return ControlFlow::Break(());
                    }
                }
            }
            if Instant::now() >= next_stats {
                next_stats += Duration::from_secs(1);
                let s = server.stats();
                server.publish(
                    stats_channel,
                    monotonic_ns(),
                    stats_json(&s, taps.drops(), read),
                );
            }
            if a.duration
                .is_some_and(|d| start.elapsed().as_secs_f64() >= d)
            {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .map_err(|e| CliError::failed(e.to_string()))?;
    let s = server.stats();
    drop(server);
    eprintln!(
        "claploc view: stopped ({exit:?}) after {:.1} s: {read} messages read, {} lost on the topics (sequence gaps), {} view messages on {} channels, {} clients, {} subscriptions, {} refused, {} bad client messages",
        start.elapsed().as_secs_f64(),
        taps.drops(),
        s.published,
        s.channels,
        s.connections,
        s.subscriptions,
        s.refused,
        s.bad_client_messages
    );
    drop(taps);
    drop(rt);
    failure.map_or(Ok(()), |e| Err(CliError::Failed(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_running_is_refused_with_the_prefix() {
        let prefix = format!("claploc_view_unit_{}_", std::process::id());
        let e = wait_for_stack(&prefix, 0.0).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("claploc view: nothing runs"), "{e}");
    }

    #[test]
    fn the_view_stats_channel_follows_the_views() {
        let field = rt_config::Config::default().field_dimensions().unwrap();
        let view = View::new(&field, Sources::ALL);
        let c = channels(&view);
        assert_eq!(c.len(), view.channels().len() + 1);
        assert_eq!(c.last().unwrap().topic, VIEW_STATS_TOPIC);
        assert!(c.iter().all(|c| c.encoding == "json"));
    }
}

//! The pipeline probe: reads every service of a running stack and measures
//! each hop from the message headers ([`super::hops`]); with `--inject` it
//! also plays the robot (simulated IMU, kinematics and landmark frames in
//! real time, as `claploc demo` does).

use super::hops::{Hop, HopStats, Seen};
use super::{stats_cells, stats_header_cells, stats_json, us};
use crate::cmd::demo::feed::{Feed, Published};
use crate::pace::sleep_to_next_tick;
use claploc_runtime::{Runtime, Subscriber, shutdown, topics};
use claploc_sim::{SimOptions, Simulator};
use rt_config::Config;
use scenario::messages::set_pose_request;
use shared_types::{Health, ResetRequest};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// The probe's polling period: the 500 Hz grid (the subscriber buffers hold
/// 16 samples, 32 ms of the fastest stream; timing comes from the headers,
/// so the polling delay does not enter the numbers).
const TICK: Duration = Duration::from_millis(2);
/// How long `--inject` waits for the services' inputs to have readers.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);

/// What the probe is asked to do.
pub struct Options<'a> {
    /// Measurement time, s.
    pub duration: f64,
    /// Stack prefix.
    pub prefix: &'a str,
    /// Play the robot.
    pub inject: bool,
    /// Camera rate of the injected frames, Hz.
    pub frame_hz: f64,
    /// Send the injected frames over UDP to this intake address.
    pub udp: Option<std::net::SocketAddr>,
    /// Config for the injected robot's field and vision model.
    pub config: &'a Config,
    /// Print a line per second.
    pub live: bool,
}

/// The result.
pub struct Report {
    /// Hop histograms.
    pub hops: HopStats,
    /// Latest health per service.
    pub health: BTreeMap<String, Health>,
    /// Latest camera calibration from clap-local.
    pub calibration: Option<shared_types::Calibration>,
    /// Messages read per topic.
    pub received: BTreeMap<&'static str, u64>,
    /// Samples lost by the probe's own subscribers (sequence gaps).
    pub probe_drops: u64,
    /// Injected messages (IMU, kinematics, frames).
    pub injected: (u64, u64, u64),
    /// Frames sent over UDP not yet seen on claploc/landmarks: (stamp,
    /// send time), oldest first, bounded.
    pub(crate) udp_sent: std::collections::VecDeque<(u64, u64)>,
    /// Measured time, s.
    pub elapsed_s: f64,
    /// Stopped by a signal.
    pub interrupted: bool,
}

impl Report {
    /// Nothing measured yet.
    pub(crate) fn new() -> Self {
        Self {
            hops: HopStats::new(),
            health: BTreeMap::new(),
            calibration: None,
            received: BTreeMap::new(),
            probe_drops: 0,
            injected: (0, 0, 0),
            udp_sent: std::collections::VecDeque::with_capacity(UDP_SENT_KEEP),
            elapsed_s: 0.0,
            interrupted: false,
        }
    }
}

/// UDP frames remembered until the intake publishes them (6 s at 40 Hz).
const UDP_SENT_KEEP: usize = 256;

/// Subscribers on every measured topic and the health topic.
pub(crate) struct Ports {
    detections: Subscriber<shared_types::LandmarkFrame>,
    landmarks: Subscriber<shared_types::LandmarkFrame>,
    local: Subscriber<shared_types::LocalEstimate>,
    imu: Subscriber<shared_types::ImuSample>,
    odometry: Subscriber<shared_types::Odometry>,
    pose: Subscriber<shared_types::FusedPose>,
    health: Subscriber<Health>,
    calibration: Subscriber<shared_types::Calibration>,
}

impl Ports {
    /// Opens them for `rt`'s node.
    pub(crate) fn new(rt: &Runtime) -> Result<Self, String> {
        let e = |e: claploc_runtime::RuntimeError| e.to_string();
        Ok(Self {
            detections: rt.subscriber(&topics::DETECTIONS).map_err(e)?,
            landmarks: rt.subscriber(&topics::LANDMARKS).map_err(e)?,
            local: rt.subscriber(&topics::LOCAL_ESTIMATE).map_err(e)?,
            imu: rt.subscriber(&topics::IMU).map_err(e)?,
            odometry: rt.subscriber(&topics::ODOMETRY).map_err(e)?,
            pose: rt.subscriber(&topics::POSE).map_err(e)?,
            health: rt.subscriber(&topics::HEALTH).map_err(e)?,
            calibration: rt.subscriber(&topics::CALIBRATION).map_err(e)?,
        })
    }

    /// Reads everything new, upstream topics first.
    pub(crate) fn drain(&self, r: &mut Report) -> Result<(), String> {
        let e = |e: claploc_runtime::RuntimeError| e.to_string();
        let hops = &mut r.hops;
        let mut n = [0usize; 7];
        n[0] = self
            .detections
            .drain(|m| hops.observe(Seen::Detections, &m.header))
            .map_err(e)?;
        let sent = &mut r.udp_sent;
        n[1] = self
            .landmarks
            .drain(|m| {
                if let Some(i) = sent.iter().position(|(s, _)| *s == m.header.stamp_ns) {
                    hops.sent_by_udp(m.header.origin_ns, sent[i].1);
                    sent.remove(i);
                }
                hops.observe(Seen::Landmarks, &m.header)
            })
            .map_err(e)?;
        n[2] = self
            .local
            .drain(|m| {
                hops.observe(Seen::LocalEstimate, &m.header);
                if m.valid != 1 {
                    hops.no_estimate(m.header.origin_ns);
                }
            })
            .map_err(e)?;
        n[3] = self
            .imu
            .drain(|m| hops.observe(Seen::Imu, &m.header))
            .map_err(e)?;
        n[4] = self
            .odometry
            .drain(|m| hops.observe(Seen::Odometry, &m.header))
            .map_err(e)?;
        n[5] = self
            .pose
            .drain(|m| hops.observe(Seen::Pose, &m.header))
            .map_err(e)?;
        let calibration = &mut r.calibration;
        self.calibration
            .drain(|c| *calibration = Some(*c))
            .map_err(e)?;
        let health = &mut r.health;
        n[6] = self
            .health
            .drain(|h| {
                health.insert(h.service_name().to_string(), *h);
            })
            .map_err(e)?;
        let names = [
            topics::DETECTIONS.name,
            topics::LANDMARKS.name,
            topics::LOCAL_ESTIMATE.name,
            topics::IMU.name,
            topics::ODOMETRY.name,
            topics::POSE.name,
            topics::HEALTH.name,
        ];
        for (name, k) in names.into_iter().zip(n) {
            *r.received.entry(name).or_default() += k as u64;
        }
        Ok(())
    }

    /// Samples the probe's subscribers lost.
    pub(crate) fn drops(&self) -> u64 {
        self.detections.drops()
            + self.landmarks.drops()
            + self.local.drops()
            + self.imu.drops()
            + self.odometry.drops()
            + self.pose.drops()
    }
}

/// The injected robot.
struct Robot {
    sim: Simulator,
    feed: Feed,
}

fn make_robot(rt: &Runtime, o: &Options) -> Result<(Robot, Option<ResetRequest>), String> {
    let config = o.config;
    let opts = SimOptions {
        seed: 1,
        field: config.field.preset.clone(),
        duration: Some(o.duration + 1.0),
        vision: config.vision.clone(),
        vision_hz: o.frame_hz,
        ..SimOptions::default()
    };
    let sim = Simulator::new(opts).map_err(|e| format!("--inject: {e}"))?;
    let reset = sim.header().initial_pose.as_ref().map(set_pose_request);
    let feed = Feed::new(rt).map_err(|e| e.to_string())?;
    Ok((Robot { sim, feed }, reset))
}

/// Waits for intake, inekf and fusion to read the robot's inputs.
/// `Ok(false)`: interrupted.
fn wait_for_readers(
    feed: &Feed,
    reset: &claploc_runtime::Publisher<ResetRequest>,
) -> Result<bool, String> {
    let deadline = Instant::now() + STARTUP_TIMEOUT;
    loop {
        if shutdown::requested().is_some() {
            return Ok(false);
        }
        let (imu, frames) = feed.readers();
        if imu >= 1 && frames >= 1 && reset.subscriber_count() >= 1 {
            return Ok(true);
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "--inject: no services read the robot's inputs within {} s (readers: imu {imu}, detections {frames}, reset {}); is `claploc run --prefix ...` running with the same prefix?",
                STARTUP_TIMEOUT.as_secs(),
                reset.subscriber_count()
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs the measurement.
pub fn measure(o: &Options) -> Result<Report, String> {
    let rt = Runtime::with_prefix("probe", o.prefix).map_err(|e| e.to_string())?;
    let ports = Ports::new(&rt)?;
    let mut report = Report::new();
    let mut robot = None;
    if o.inject {
        let reset_pub = rt.publisher(&topics::RESET).map_err(|e| e.to_string())?;
        let (r, reset) = make_robot(&rt, o)?;
        if !wait_for_readers(&r.feed, &reset_pub)? {
            report.interrupted = true;
            return Ok(report);
        }
        if let Some(reset) = reset {
            reset_pub.publish(&reset).map_err(|e| e.to_string())?;
        }
        robot = Some(r);
    }
    let udp = match o.udp {
        Some(to) => Some((
            std::net::UdpSocket::bind(if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })
                .map_err(|e| format!("--udp: {e}"))?,
            to,
        )),
        None => None,
    };
    let start = Instant::now();
    let mut next_tick = start;
    let mut next_line = start + Duration::from_secs(1);
    let mut publish_error = None;
    loop {
        if shutdown::requested().is_some() {
            report.interrupted = true;
            break;
        }
        let now = Instant::now();
        let t = now.duration_since(start).as_secs_f64();
        if t >= o.duration {
            break;
        }
        if let Some(r) = &mut robot {
            let (feed, injected, sent) = (&r.feed, &mut report.injected, &mut report.udp_sent);
            r.sim.advance_to(t, &mut |rec| {
                if let (Some((socket, to)), scenario::Record::Landmarks { t, observations }) =
                    (&udp, rec)
                {
                    let frame = scenario::messages::landmark_frame(*t, observations);
                    let bytes = intake::udp::encode_binary(*t, frame.landmarks());
                    if sent.len() == UDP_SENT_KEEP {
                        sent.pop_front();
                    }
                    sent.push_back((frame.header.stamp_ns, claploc_runtime::monotonic_ns()));
                    match socket.send_to(&bytes, to) {
                        Ok(_) => injected.2 += 1,
                        Err(e) => {
                            publish_error.get_or_insert_with(|| format!("udp: {e}"));
                        }
                    }
                    return;
                }
                match feed.publish(rec) {
                    Ok(Published::Imu(_)) => injected.0 += 1,
                    Ok(Published::Kinematics) => injected.1 += 1,
                    Ok(Published::Detections(_)) => injected.2 += 1,
                    Ok(_) => {}
                    Err(e) => {
                        publish_error.get_or_insert_with(|| e.to_string());
                    }
                }
            });
            if let Some(e) = publish_error.take() {
                eprintln!("claploc probe: inject: {e}");
            }
        }
        ports.drain(&mut report)?;
        if now >= next_line {
            next_line += Duration::from_secs(1);
            if o.live {
                println!("{}", live_line(&report, t));
            }
            report.hops.next_interval();
        }
        sleep_to_next_tick(&mut next_tick, TICK);
    }
    // the chains of the last inputs
    std::thread::sleep(Duration::from_millis(50));
    ports.drain(&mut report)?;
    report.elapsed_s = start.elapsed().as_secs_f64();
    report.probe_drops = ports.drops();
    Ok(report)
}

fn live_line(r: &Report, t: f64) -> String {
    let mut s = format!("{t:5.0} s");
    for hop in [Hop::FrameToPose, Hop::ImuToPose] {
        let p = r.hops.interval(hop);
        s += &format!(
            "  {}: n {} p50 {:.0} p99 {:.0} max {:.0} us",
            hop.label(),
            p.count,
            us(p.p50_ns),
            us(p.p99_ns),
            us(p.max_ns)
        );
    }
    let misses: u64 = r.health.values().map(|h| h.deadline_misses).sum();
    let drops: u64 = r.health.values().map(|h| h.drops).sum();
    s += &format!("  misses {misses} drops {drops}");
    s
}

/// The report as JSON with stable keys.
pub fn to_json(r: &Report, o: &Options, machine: (usize, String)) -> serde_json::Value {
    let hops: serde_json::Map<String, serde_json::Value> = Hop::ALL
        .iter()
        .map(|h| (h.key().to_string(), stats_json(&r.hops.total(*h))))
        .collect();
    let health: serde_json::Map<String, serde_json::Value> = r
        .health
        .iter()
        .map(|(name, h)| {
            (
                name.clone(),
                serde_json::json!({
                    "cycles": h.cycles,
                    "deadline_misses": h.deadline_misses,
                    "worst_cycle_us": us(h.worst_cycle_ns),
                    "rejected": h.rejected.iter().sum::<u64>(),
                    "drops": h.drops,
                    "rss_bytes": h.rss_bytes,
                }),
            )
        })
        .collect();
    serde_json::json!({
        "mode": "pipeline",
        "prefix": o.prefix,
        "inject": o.inject,
        "duration_s": r.elapsed_s,
        "interrupted": r.interrupted,
        "hops": hops,
        "health": health,
        "calibration": r.calibration.map(|c| serde_json::json!({
            "applied": c.applied,
            "applied_std": c.applied_std,
            "status": c.status,
            "sigma_factor": c.sigma_factor,
            "frames_used": c.frames_used,
        })),
        "received": r.received,
        "poses": r.hops.poses,
        "unmatched_poses": r.hops.unmatched_poses,
        "probe_drops": r.probe_drops,
        "injected": { "imu": r.injected.0, "kinematics": r.injected.1, "frames": r.injected.2 },
        "machine": { "cpus": machine.0, "model": machine.1 },
    })
}

/// The summary table.
pub fn table(r: &Report, o: &Options, machine: (usize, String)) -> String {
    let mut out = format!(
        "claploc pipeline probe: prefix {}, {:.1} s{}{}\nmachine: {} CPUs, {}\n\n{:<20}{}   (us)\n",
        o.prefix,
        r.elapsed_s,
        if o.inject {
            format!(
                ", injected {} IMU, {} kinematics, {} frames",
                r.injected.0, r.injected.1, r.injected.2
            )
        } else {
            String::new()
        },
        if r.interrupted { " (interrupted)" } else { "" },
        machine.0,
        machine.1,
        "hop",
        stats_header_cells(),
    );
    for hop in Hop::ALL {
        let s = r.hops.total(hop);
        out += &format!("{:<20}{}\n", hop.label(), stats_cells(&s));
    }
    out += &format!(
        "\n{:<16} {:>8} {:>8} {:>12} {:>9} {:>7} {:>9}\n",
        "service", "cycles", "misses", "worst (us)", "rejected", "drops", "rss (MB)"
    );
    if r.health.is_empty() {
        out += "(no Health report received)\n";
    }
    for (name, h) in &r.health {
        out += &format!(
            "{name:<16} {:>8} {:>8} {:>12.1} {:>9} {:>7} {:>9.1}\n",
            h.cycles,
            h.deadline_misses,
            us(h.worst_cycle_ns),
            h.rejected.iter().sum::<u64>(),
            h.drops,
            h.rss_bytes as f64 / 1e6
        );
    }
    out += &format!(
        "\nposes {}, not matched to a pending input {}, probe's own drops {}\n",
        r.hops.poses, r.hops.unmatched_poses, r.probe_drops
    );
    if let Some(c) = &r.calibration {
        out += "\ncamera calibration (claploc/calibration):\n";
        for line in crate::cmd::calibrate::lines(c) {
            out += &format!("  {line}\n");
        }
    }
    out
}

/// Whether a live line per second goes to stdout.
pub fn live_wanted(json: bool) -> bool {
    !json && std::io::stdout().is_terminal()
}

//! `claploc demo`: the real-time services as in `claploc run`, plus a
//! simulated robot in this process publishing IMU, kinematics and landmark
//! detections in real time (from the simulator, or a scenario file with
//! `--scenario`) and the truth, for `--duration` seconds.
//!
//! Every run gets a fresh iceoryx2 prefix (two demos never collide), torn
//! down at the end. Fusion learns the initial pose from a `SET_POSE`
//! `ResetRequest` sent before the first sample. One line per second shows
//! the pose, its error against the truth, the pose and landmark rates, the
//! latency from the sample that started a pose's chain (its `origin_ns`) to
//! the pose's publication, and the reset count; at the end a summary table
//! (accuracy by `claploc_eval` over the collected poses, latency
//! percentiles, deadline misses and worst cycles from the services'
//! `Health`, restarts, CPU and memory of every service from `/proc`) and an
//! SVG of estimate against truth.

pub(crate) mod feed;
mod stats;

use crate::cmd::run::{POLL_PERIOD, STOP_TIMEOUT, check_prefix, locate_services, print_stopped};
use crate::supervise::{ChildSpec, Event, Supervisor};
use claploc_geometry::Pose;
use claploc_runtime::{Runtime, admin, shutdown, topics};
use claploc_sim::{SimOptions, Simulator};
use feed::{Feed, Published};
use iceoryx2::service::port_factory::PortFactory as _;
use rt_config::{Config, FieldDimensions, RuntimeConfig};
use scenario::{PoseRow, Record, Scenario, TimedPose};
use shared_types::{FusedPose, Pose2d, ResetRequest, pose_status, reset_kind};
use stats::{Latency, Origins, ProcessUsage, ServiceHealth, Source};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long the services get to come up (nodes alive, inputs subscribed).
const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// The robot's publishing period: the 500 Hz IMU grid.
const TICK: Duration = Duration::from_millis(2);

/// Arguments of `claploc demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Length of the run, s of wall-clock time.
    #[arg(long, default_value_t = 30.0)]
    duration: f64,
    /// Play this scenario file instead of simulating.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Config file (TOML) for the services and the simulator; built-in
    /// defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// SVG plot of the run to write.
    #[arg(long, default_value = "demo.svg")]
    svg: PathBuf,
    /// Scenario seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Simulator seed (without --scenario).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// iceoryx2 prefix to use instead of a fresh one (for tests that watch
    /// the run; it is then not torn down, only its dead nodes cleaned up).
    #[arg(long, hide = true)]
    prefix: Option<String>,
}

/// Where the robot's data comes from.
enum Robot {
    Sim(Box<Simulator>),
    File { records: Vec<Record>, next: usize },
}

impl Robot {
    fn advance_to(&mut self, t: f64, out: &mut impl FnMut(&Record)) {
        match self {
            Robot::Sim(sim) => sim.advance_to(t, out),
            Robot::File { records, next } => {
                while *next < records.len() && records[*next].t() <= t {
                    out(&records[*next]);
                    *next += 1;
                }
            }
        }
    }

    fn finished(&self) -> bool {
        match self {
            Robot::Sim(sim) => sim.finished(),
            Robot::File { records, next } => *next >= records.len(),
        }
    }
}

struct RobotSource {
    robot: Robot,
    field: FieldDimensions,
    initial_pose: Option<Pose>,
    length_s: f64,
    description: String,
}

fn robot_source(a: &Args, config: &Config) -> Result<RobotSource, String> {
    if let Some(path) = &a.scenario {
        let s = Scenario::load(path).map_err(|e| e.to_string())?;
        let length_s = s.duration();
        return Ok(RobotSource {
            field: s.header.field,
            initial_pose: s.header.initial_pose,
            description: format!("scenario {}", path.display()),
            length_s,
            robot: Robot::File {
                records: s.records(),
                next: 0,
            },
        });
    }
    let field = config.field_dimensions().map_err(|e| e.to_string())?;
    let preset = config.field.preset.clone();
    if FieldDimensions::preset(&preset) != Some(field) {
        return Err(format!(
            "the simulator knows the preset fields only ({}); the config's field is custom: pass --scenario",
            FieldDimensions::PRESET_NAMES.join(", ")
        ));
    }
    let opts = SimOptions {
        seed: a.seed,
        field: preset,
        duration: Some(a.duration * a.speed + 0.5),
        vision: config.vision.clone(),
        // the range-dependent error of the config's vision model, the one the
        // services assume (the simulator's default is the paper's uniform
        // +-0.5 m simulation, which needs config/sim-uniform.toml)
        noise: claploc_sim::VisionNoise::PaperReal,
        ..SimOptions::default()
    };
    let description = format!(
        "simulated robot ({} walk at {} m/s on the {} field, camera {} Hz, paper-real noise, seed {})",
        opts.trajectory.name(),
        opts.speed,
        opts.field,
        opts.vision_hz,
        opts.seed
    );
    let sim = Simulator::new(opts).map_err(|e| e.to_string())?;
    let header = sim.header();
    Ok(RobotSource {
        field: header.field,
        initial_pose: header.initial_pose,
        description,
        length_s: sim.duration(),
        robot: Robot::Sim(Box::new(sim)),
    })
}

/// Everything the demo observes.
struct Observed {
    poses: Vec<PoseRow>,
    truth: Vec<TimedPose>,
    origins: Origins,
    imu_latency: Latency,
    landmark_latency: Latency,
    second_imu: Latency,
    second_landmark: Latency,
    poses_this_second: u64,
    frames_this_second: u64,
    last_pose: Option<FusedPose>,
    odometry_only_poses: u64,
    health: BTreeMap<String, ServiceHealth>,
    usage: BTreeMap<String, ProcessUsage>,
    events: Vec<String>,
}

impl Observed {
    fn new() -> Self {
        Self {
            poses: Vec::new(),
            truth: Vec::new(),
            origins: Origins::default(),
            imu_latency: Latency::new(),
            landmark_latency: Latency::new(),
            second_imu: Latency::new(),
            second_landmark: Latency::new(),
            poses_this_second: 0,
            frames_this_second: 0,
            last_pose: None,
            odometry_only_poses: 0,
            health: BTreeMap::new(),
            usage: BTreeMap::new(),
            events: Vec::new(),
        }
    }

    fn pose(&mut self, p: &FusedPose) {
        let latency = p.header.publish_ns.saturating_sub(p.header.origin_ns);
        match self.origins.classify(p.header.origin_ns) {
            Some(Source::Imu) => {
                self.imu_latency.record(latency);
                self.second_imu.record(latency);
            }
            Some(Source::Landmarks) => {
                self.landmark_latency.record(latency);
                self.second_landmark.record(latency);
            }
            None => {}
        }
        if p.status & pose_status::ODOMETRY_ONLY != 0 {
            self.odometry_only_poses += 1;
        }
        self.poses_this_second += 1;
        let row = PoseRow {
            t: p.header.stamp_ns as f64 * 1e-9,
            pose: Pose::new(p.pose.x, p.pose.y, p.pose.theta),
            localized: p.status & pose_status::NOT_LOCALIZED == 0,
        };
        // A pose published for a local or global estimate carries the
        // newest odometry stamp again: the newer pose of one time wins.
        match self.poses.last_mut() {
            Some(last) if last.t == row.t => *last = row,
            _ => self.poses.push(row),
        }
        self.last_pose = Some(*p);
    }
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        return Err(format!(
            "--duration must be within (0, 86400] s (got {})",
            a.duration
        ));
    }
    if !(a.speed.is_finite() && (0.1..=10.0).contains(&a.speed)) {
        return Err(format!(
            "--speed must be within [0.1, 10] (got {})",
            a.speed
        ));
    }
    let config = Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let source = robot_source(&a, &config)?;
    let own_prefix = a.prefix.is_none();
    let prefix = match &a.prefix {
        Some(p) => check_prefix(&config, p.clone())?,
        None => fresh_prefix(),
    };
    let names: Vec<&'static str> = RuntimeConfig::SERVICE_NAMES
        .into_iter()
        .filter(|n| config.runtime.service(n).is_some_and(|s| s.enabled))
        .collect();
    let bin_dir = locate_services(&names)?;
    // The services read the config from a file: the given one, or the
    // defaults written to a file of this run.
    let temp_dir = std::env::temp_dir().join(format!("claploc-demo-{}", std::process::id()));
    let config_path = match &a.config {
        Some(p) => std::fs::canonicalize(p).map_err(|e| format!("{}: {e}", p.display()))?,
        None => {
            std::fs::create_dir_all(&temp_dir)
                .map_err(|e| format!("{}: {e}", temp_dir.display()))?;
            let path = temp_dir.join("config.toml");
            let text = toml::to_string(&config).map_err(|e| format!("config: {e}"))?;
            std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
            path
        }
    };
    shutdown::install().map_err(|e| e.to_string())?;
    let result = demo(&a, &config, source, &prefix, &names, &bin_dir, &config_path);
    if a.config.is_none() {
        let _ = std::fs::remove_dir_all(&temp_dir);
    }
    // Every process of the run has exited and every port of this one is
    // dropped (inside `demo`): nothing of the prefix may remain.
    if own_prefix {
        match admin::teardown_prefix(&prefix) {
            Ok(r) if !r.was_clean() => eprintln!(
                "claploc demo: teardown of {prefix}: {} dead nodes, {} services, {} files had been left behind",
                r.dead_nodes_cleaned,
                r.services_removed,
                r.files_deleted.len()
            ),
            Ok(_) => {}
            Err(e) => eprintln!("claploc demo: teardown of {prefix}: {e}"),
        }
    } else if let Err(e) = admin::cleanup_dead_nodes_of_prefix(&prefix) {
        eprintln!("claploc demo: cleanup of {prefix}: {e}");
    }
    result
}

fn fresh_prefix() -> String {
    let nanos = claploc_runtime::monotonic_ns() % 1_000_000_000;
    format!("claploc_demo_{}_{nanos}_", std::process::id())
}

#[allow(clippy::too_many_arguments)]
fn demo(
    a: &Args,
    config: &Config,
    mut source: RobotSource,
    prefix: &str,
    names: &[&'static str],
    bin_dir: &std::path::Path,
    config_path: &std::path::Path,
) -> Result<(), String> {
    let rt = Runtime::with_prefix("demo", prefix).map_err(|e| e.to_string())?;
    let feed = Feed::new(&rt).map_err(|e| e.to_string())?;
    let reset = rt.publisher(&topics::RESET).map_err(|e| e.to_string())?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let landmarks = rt
        .subscriber(&topics::LANDMARKS)
        .map_err(|e| e.to_string())?;
    let locals = rt
        .subscriber(&topics::LOCAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let health = rt.subscriber(&topics::HEALTH).map_err(|e| e.to_string())?;
    let outputs = Outputs {
        poses,
        landmarks,
        locals,
        health,
    };

    let specs = names
        .iter()
        .map(|n| ChildSpec::service(n, bin_dir, config_path, prefix))
        .collect();
    let mut sup = Supervisor::start(specs, prefix, &config.runtime).map_err(|e| e.to_string())?;
    println!(
        "claploc demo: {} for {:.0} s at speed {}, prefix {prefix}",
        source.description, a.duration, a.speed
    );
    if let Some(us) = sup.cpu_latency_us() {
        println!("claploc demo: CPU wake-up latency held at {us} us (runtime.cpu_dma_latency_us)");
    }
    // The wake-up events of the inputs the demo feeds: their listeners
    // exist once the services wait on them (a sample notified before its
    // reader's listener exists would wait in the queue unnoticed).
    let events = [
        claploc_runtime::open_event(rt.node(), &topics::IMU),
        claploc_runtime::open_event(rt.node(), &topics::DETECTIONS),
        claploc_runtime::open_event(rt.node(), &topics::RESET),
    ];
    let mut listeners = [0usize; 3];
    let outcome = (|| -> Result<Option<Summary>, String> {
        let mut listening = || -> Result<[usize; 3], String> {
            for (n, e) in listeners.iter_mut().zip(&events) {
                let e = e.as_ref().map_err(|e| e.to_string())?;
                *n = e.dynamic_config().number_of_listeners();
            }
            Ok(listeners)
        };
        if !wait_until_up(&mut sup, names, &mut listening)? {
            return Ok(None);
        }
        if let Some(p) = source.initial_pose {
            let mut r = ResetRequest {
                kind: reset_kind::SET_POSE,
                pose: Pose2d {
                    x: p.x,
                    y: p.y,
                    theta: p.theta,
                },
                ..ResetRequest::default()
            };
            r.header.stamp_ns = 0;
            // fusion answers a reset with a pose at once; until it has (its
            // reset reader may not be connected yet: the verifier also listens
            // on the reset topic), send it again, before any sensor sample
            let deadline = Instant::now() + STARTUP_TIMEOUT;
            let mut confirmed = false;
            while !confirmed && Instant::now() < deadline && shutdown::requested().is_none() {
                reset.publish(&r).map_err(|e| e.to_string())?;
                let until = Instant::now() + std::time::Duration::from_millis(200);
                while !confirmed && Instant::now() < until {
                    outputs
                        .poses
                        .drain(|m: &FusedPose| confirmed |= m.resets >= 1)
                        .map_err(|e| e.to_string())?;
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
            }
            if !confirmed {
                return Err(
                    "fusion did not take the initial pose (SET_POSE) within the start-up time"
                        .into(),
                );
            }
            println!(
                "initial pose sent (SET_POSE): ({:.2}, {:.2}, {:.1} deg)",
                p.x,
                p.y,
                p.theta.to_degrees()
            );
        } else {
            println!("no initial pose in the scenario: fusion bootstraps on its own");
        }
        run_live(a, &mut source, &mut sup, &feed, &outputs).map(Some)
    })();
    let stopped = sup.stop(STOP_TIMEOUT);
    let restarts: Vec<(String, u32)> = names
        .iter()
        .map(|n| (n.to_string(), sup.restarts(n)))
        .collect();
    drop(sup);
    print_stopped(&stopped);
    // this process's ports and node go before the prefix is torn down
    drop((events, feed, reset, outputs, rt));
    let Some(summary) = outcome? else {
        println!("claploc demo: interrupted before the services were up");
        return Ok(());
    };
    summary.print(&restarts, &source);
    let svg_poses: Vec<TimedPose> = summary
        .observed
        .poses
        .iter()
        .filter(|p| p.localized)
        .map(|p| TimedPose {
            t: p.t,
            pose: p.pose,
        })
        .collect();
    let svg = claploc_plot::estimate_vs_truth(
        &source.field,
        &format!(
            "claploc demo: {:.0} s live, estimate vs truth",
            summary.elapsed_s
        ),
        &summary.observed.truth,
        &[("claploc (live)", &svg_poses)],
    )
    .map_err(|e| e.to_string())?;
    claploc_plot::write_svg(&a.svg, &svg).map_err(|e| e.to_string())?;
    println!("plot: {}", a.svg.display());
    if stopped.iter().any(|s| !s.clean) {
        return Err("not every service stopped cleanly".to_string());
    }
    Ok(())
}

/// Waits until every service's node is alive and the inputs the demo
/// feeds (imu, detections, reset) have listeners (`listening` counts them).
/// `Ok(false)`: interrupted by a signal.
fn wait_until_up(
    sup: &mut Supervisor,
    names: &[&str],
    listening: &mut dyn FnMut() -> Result<[usize; 3], String>,
) -> Result<bool, String> {
    let deadline = Instant::now() + STARTUP_TIMEOUT;
    let mut events = Vec::new();
    loop {
        if shutdown::requested().is_some() {
            return Ok(false);
        }
        sup.poll(Instant::now(), &mut events)
            .map_err(|e| e.to_string())?;
        if let Some(e) = events.iter().find(|e| matches!(e, Event::Exited { .. })) {
            return Err(format!("a service ended during startup: {e}"));
        }
        let nodes = admin::list_nodes(sup.prefix()).map_err(|e| e.to_string())?;
        let down: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| {
                !nodes
                    .iter()
                    .any(|e| e.name == *n && e.liveness == admin::NodeLiveness::Alive)
            })
            .collect();
        let [imu_readers, frame_readers, reset_readers] = listening()?;
        let wants = |n: &str| names.contains(&n);
        let inputs_ready = (!wants("inekf") || imu_readers >= 1)
            && (!wants("intake") || frame_readers >= 1)
            && (!wants("fusion") || reset_readers >= 1);
        if down.is_empty() && inputs_ready {
            return Ok(true);
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "the services did not come up within {} s (not up: {}; listeners: imu {imu_readers}, detections {frame_readers}, reset {reset_readers})",
                STARTUP_TIMEOUT.as_secs(),
                if down.is_empty() {
                    "none".to_string()
                } else {
                    down.join(", ")
                }
            ));
        }
        std::thread::sleep(POLL_PERIOD);
    }
}

struct Summary {
    observed: Observed,
    elapsed_s: f64,
    scenario_end_s: f64,
    cpu_wall_s: f64,
    demo_ticks: u64,
    interrupted: bool,
}

/// What the demo reads from the stack.
struct Outputs {
    poses: claploc_runtime::Subscriber<FusedPose>,
    landmarks: claploc_runtime::Subscriber<shared_types::LandmarkFrame>,
    locals: claploc_runtime::Subscriber<shared_types::LocalEstimate>,
    health: claploc_runtime::Subscriber<shared_types::Health>,
}

fn run_live(
    a: &Args,
    source: &mut RobotSource,
    sup: &mut Supervisor,
    feed: &Feed,
    out: &Outputs,
) -> Result<Summary, String> {
    let Outputs {
        poses,
        landmarks,
        locals,
        health,
    } = out;
    let mut obs = Observed::new();
    let names: Vec<String> = sup.children().map(|(n, _)| n.to_string()).collect();
    for (name, pid) in sup.children() {
        obs.usage.entry(name.to_string()).or_default().sample(pid);
    }
    let demo_ticks0 = stats::cpu_ticks(std::process::id()).unwrap_or(0);
    let end_s = (a.duration * a.speed).min(source.length_s);
    let start = Instant::now();
    let mut next_tick = start;
    let mut next_poll = start;
    let mut next_line = start + Duration::from_secs(1);
    let mut publish_error: Option<String> = None;
    let mut events = Vec::new();
    let mut interrupted = false;
    loop {
        if shutdown::requested().is_some() {
            interrupted = true;
            break;
        }
        let now = Instant::now();
        let t = now.duration_since(start).as_secs_f64() * a.speed;
        source.robot.advance_to(t.min(end_s), &mut |r| {
            match feed.publish(r) {
                Ok(Published::Imu(origin)) => obs.origins.imu(origin),
                Ok(Published::Detections(origin)) => obs.origins.frame(origin),
                Ok(_) => {}
                Err(e) => {
                    publish_error.get_or_insert_with(|| e.to_string());
                }
            }
            if let Record::Truth { t, pose } = r {
                obs.truth.push(TimedPose { t: *t, pose: *pose });
            }
        });
        if let Some(e) = publish_error.take() {
            // a full or broken service: say it, keep the demo going
            eprintln!("claploc demo: publish: {e}");
        }
        // upstream first: a pose reflecting a frame needs its estimate noted
        let _ = locals.drain(|e| {
            if e.valid == 1 {
                obs.origins.estimated(e.header.origin_ns);
            }
        });
        let _ = poses.drain(|p| obs.pose(p));
        let _ = landmarks.drain(|_| obs.frames_this_second += 1);
        let _ = health.drain(|h| {
            obs.health
                .entry(h.service_name().to_string())
                .or_default()
                .update(h)
        });
        if now >= next_poll {
            next_poll += POLL_PERIOD;
            sup.poll(now, &mut events).map_err(|e| e.to_string())?;
            for e in events.drain(..) {
                println!("  ! {e}");
                obs.events.push(e.to_string());
            }
        }
        if now >= next_line {
            next_line += Duration::from_secs(1);
            for (name, pid) in sup.children() {
                obs.usage.entry(name.to_string()).or_default().sample(pid);
            }
            println!("{}", live_line(&mut obs, t.min(end_s)));
        }
        if t >= end_s || source.robot.finished() {
            break;
        }
        next_tick += TICK;
        let now = Instant::now();
        if next_tick > now {
            std::thread::sleep(next_tick - now);
        } else if now - next_tick > Duration::from_millis(100) {
            // far behind (the machine was busy): do not try to catch up tick by tick
            next_tick = now;
        }
    }
    // the last poses of the last samples
    std::thread::sleep(Duration::from_millis(50));
    let _ = poses.drain(|p| obs.pose(p));
    let _ = health.drain(|h| {
        obs.health
            .entry(h.service_name().to_string())
            .or_default()
            .update(h)
    });
    for (name, pid) in sup.children() {
        obs.usage.entry(name.to_string()).or_default().sample(pid);
    }
    for n in &names {
        obs.usage.entry(n.clone()).or_default();
    }
    let elapsed = start.elapsed().as_secs_f64();
    Ok(Summary {
        observed: obs,
        elapsed_s: elapsed,
        scenario_end_s: elapsed * a.speed,
        cpu_wall_s: elapsed,
        demo_ticks: stats::cpu_ticks(std::process::id())
            .unwrap_or(0)
            .saturating_sub(demo_ticks0),
        interrupted,
    })
}

fn ms(ns: u64) -> f64 {
    ns as f64 * 1e-6
}

fn status_text(status: u32) -> String {
    let mut s = Vec::new();
    for (bit, name) in [
        (pose_status::LOCALIZED, "localized"),
        (pose_status::ODOMETRY_ONLY, "odometry-only"),
        (pose_status::NOT_LOCALIZED, "not-localized"),
        (pose_status::FALLEN, "fallen"),
        (pose_status::RESET, "reset"),
    ] {
        if status & bit != 0 {
            s.push(name);
        }
    }
    s.join(",")
}

fn live_line(obs: &mut Observed, t: f64) -> String {
    let rates = format!(
        "pose {:>3} Hz  landmarks {:>2} Hz",
        obs.poses_this_second, obs.frames_this_second
    );
    let lat = |p: stats::Percentiles| {
        if p.count == 0 {
            "   -   ".to_string()
        } else {
            format!("{:.2} ms", ms(p.p50))
        }
    };
    let latency = format!(
        "p50 lm->pose {}  imu->pose {}",
        lat(obs.second_landmark.percentiles()),
        lat(obs.second_imu.percentiles())
    );
    obs.poses_this_second = 0;
    obs.frames_this_second = 0;
    obs.second_imu.clear();
    obs.second_landmark.clear();
    let Some(p) = obs.last_pose else {
        return format!("t {t:5.1} s  no pose yet  {rates}  {latency}");
    };
    let pose_t = p.header.stamp_ns as f64 * 1e-9;
    let err = claploc_eval::Truth::new(&obs.truth)
        .at(pose_t)
        .map(|truth| {
            let est = Pose::new(p.pose.x, p.pose.y, p.pose.theta);
            format!(
                "err {:.3} m {:4.1} deg",
                est.distance(&truth),
                est.heading_error(&truth).to_degrees()
            )
        })
        .unwrap_or_else(|| "err   -".to_string());
    format!(
        "t {t:5.1} s  pose ({:6.2}, {:6.2}, {:6.1} deg)  {err}  {rates}  {latency}  resets {}  [{}]",
        p.pose.x,
        p.pose.y,
        p.pose.theta.to_degrees(),
        p.resets,
        status_text(p.status)
    )
}

impl Summary {
    fn print(&self, restarts: &[(String, u32)], source: &RobotSource) {
        let o = &self.observed;
        println!();
        println!(
            "summary: {:.1} s wall clock, scenario 0 .. {:.1} s of {}{}",
            self.elapsed_s,
            self.scenario_end_s.min(source.length_s),
            source.description,
            if self.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        );
        println!();
        println!(
            "accuracy (claploc_eval over {} fused poses against the truth):",
            o.poses.len()
        );
        let m = claploc_eval::evaluate(&o.truth, &o.poses);
        for line in m.table().lines() {
            println!("  {line}");
        }
        let share = if o.poses.is_empty() {
            0.0
        } else {
            100.0 * o.odometry_only_poses as f64 / o.poses.len() as f64
        };
        println!("  odometry-only poses    {share:.1} %");
        println!();
        println!("latency, pose published - origin of the sample that started it (ms):");
        println!(
            "  {:<18} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "", "count", "p50", "p90", "p99", "max"
        );
        for (name, l) in [
            ("landmark -> pose", &o.landmark_latency),
            ("imu -> pose", &o.imu_latency),
        ] {
            let p = l.percentiles();
            if p.count == 0 {
                println!(
                    "  {name:<18} {:>8} {:>8} {:>8} {:>8} {:>8}",
                    0, "-", "-", "-", "-"
                );
                continue;
            }
            println!(
                "  {name:<18} {:>8} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
                p.count,
                ms(p.p50),
                ms(p.p90),
                ms(p.p99),
                ms(p.max)
            );
        }
        println!();
        println!("services (Health reports; CPU and memory from /proc):");
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7} {:>8} {:>9}",
            "service",
            "restarts",
            "cycles",
            "misses",
            "worst (ms)",
            "drops",
            "rejected",
            "CPU %",
            "RSS MB",
            "peak MB"
        );
        let tps = stats::ticks_per_second();
        let pct = |ticks: u64| 100.0 * ticks as f64 / tps / self.cpu_wall_s.max(1e-9);
        let mb = |b: u64| b as f64 / (1024.0 * 1024.0);
        let mut total_ticks = 0;
        for (name, restarts) in restarts {
            let h = o.health.get(name).cloned().unwrap_or_default();
            let u = o.usage.get(name).cloned().unwrap_or_default();
            total_ticks += u.ticks();
            println!(
                "  {name:<16} {restarts:>8} {:>9} {:>8} {:>11.3} {:>6} {:>8} {:>7.2} {:>8.1} {:>9.1}",
                h.cycles,
                h.deadline_misses,
                ms(h.worst_cycle_ns),
                h.drops,
                h.rejected,
                pct(u.ticks()),
                mb(u.rss),
                mb(u.peak_rss)
            );
        }
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7.2}   (of one core)",
            "all services",
            restarts.iter().map(|r| r.1).sum::<u32>(),
            "",
            "",
            "",
            "",
            "",
            pct(total_ticks)
        );
        println!(
            "  {:<16} {:>8} {:>9} {:>8} {:>11} {:>6} {:>8} {:>7.2}   (simulator + publisher + this report)",
            "demo itself",
            "",
            "",
            "",
            "",
            "",
            "",
            pct(self.demo_ticks)
        );
        if !o.events.is_empty() {
            println!();
            println!("supervisor events:");
            for e in &o.events {
                println!("  {e}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_bits_read_as_words() {
        assert_eq!(
            status_text(pose_status::LOCALIZED | pose_status::RESET),
            "localized,reset"
        );
        assert_eq!(status_text(pose_status::ODOMETRY_ONLY), "odometry-only");
        assert_eq!(status_text(0), "");
    }

    #[test]
    fn fresh_prefixes_are_valid_and_differ() {
        let a = fresh_prefix();
        std::thread::sleep(Duration::from_millis(1));
        let b = fresh_prefix();
        assert_ne!(a, b);
        assert!(check_prefix(&Config::default(), a).is_ok());
    }
}

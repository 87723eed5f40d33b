//! `claploc soak`: loops a trace's replay into the services for a long
//! time and reports what degrades: drops, deadline misses, latency per hop
//! (per report interval and overall), resident memory at the start (after
//! the first loop, the warm-up) and the end, restarts, and how far each
//! loop's fused poses are from the first loop's at the same relative stamp.
//! The raw iceoryx2 hop is measured in the same run (a 500 Hz ping between
//! two processes of the soak's own, on its own prefix) and each stage's p99
//! is reported as a ratio to it.
//! Exits non-zero on a drop, a restart, memory growth over
//! `--max-rss-growth-mb`, an end-to-end p99 over `--max-p99-us`, or a
//! stage's p99 over `--max-hop-ratio` times the raw hop's.

use crate::cmd::probe::hops::{Hop, HopStats};
use crate::cmd::probe::pipeline::{Ports, Report};
use crate::cmd::run::{POLL_PERIOD, STOP_TIMEOUT, check_prefix, locate_services, print_stopped};
use crate::cmd::trace::Replayer;
use crate::supervise::{ChildSpec, Supervisor};
use claploc_runtime::{Runtime, admin, shutdown, topics};
use claploc_trace::Trace;
use rt_config::{Config, RuntimeConfig};
use shared_types::{FusedPose, Health, pose_status};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `claploc soak`.
#[derive(clap::Args)]
pub struct Args {
    /// Trace to loop (its imu, kinematics and detections).
    #[arg(long)]
    trace: PathBuf,
    /// Length of the soak, s of wall-clock time.
    #[arg(long)]
    duration: f64,
    /// Replay speed factor.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// iceoryx2 prefix (default: a fresh one; with --attach: the config's).
    #[arg(long)]
    prefix: Option<String>,
    /// Use services already running under the prefix instead of starting them.
    #[arg(long)]
    attach: bool,
    /// Config (TOML) for the services; built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Largest allowed RSS growth per service after warm-up, MB.
    #[arg(long, default_value_t = 1.0)]
    max_rss_growth_mb: f64,
    /// Largest allowed end-to-end p99 (frame -> pose and imu -> pose), us.
    #[arg(long, default_value_t = 1000.0)]
    max_p99_us: f64,
    /// Largest allowed ratio of a stage's p99 (sensor -> intake, ...,
    /// inekf -> fusion) to the raw iceoryx2 hop's p99, measured in the same
    /// run by a ping stream between two processes of the soak's own.
    #[arg(long, default_value_t = 3.0)]
    max_hop_ratio: f64,
    /// Seconds between interval reports.
    #[arg(long, default_value_t = 60.0)]
    report_every: f64,
}

/// Health of one service: the first report after warm-up and the latest.
#[derive(Clone, Copy)]
struct HealthSpan {
    first: Health,
    last: Health,
}

/// Poses of loop 0 by relative stamp, and the largest deviation of later loops.
#[derive(Default)]
struct Determinism {
    first_stamp: Option<u64>,
    /// The loop whose start placement (`SET_POSE`) was sent last: poses
    /// stamped in an earlier loop that arrive after it were computed across
    /// the placement (in flight when it came) and are not compared.
    placed: u64,
    loop0: HashMap<u64, (f64, f64, f64)>,
    compared: u64,
    max_pos: f64,
    max_heading: f64,
    /// Loop and time into the loop (s) of the largest position difference.
    max_pos_at: (u64, f64),
}

impl Determinism {
    fn pose(&mut self, p: &FusedPose, period_ns: u64) {
        // an unlocalized pose is a placeholder: comparing those says nothing
        if p.status & pose_status::LOCALIZED == 0 {
            return;
        }
        let s = p.header.stamp_ns;
        let first = *self.first_stamp.get_or_insert(s);
        if period_ns == 0 || s < first {
            return;
        }
        let k = (s - first) / period_ns;
        if k < self.placed {
            return;
        }
        let rel = s - k * period_ns;
        let v = (p.pose.x, p.pose.y, p.pose.theta);
        if k == 0 {
            // the newest pose of one stamp wins (estimates repeat the stamp)
            self.loop0.insert(rel, v);
        } else if let Some(a) = self.loop0.get(&rel) {
            self.compared += 1;
            let d = (a.0 - v.0).hypot(a.1 - v.1);
            if d > self.max_pos {
                self.max_pos = d;
                self.max_pos_at = (k + 1, (rel - first) as f64 * 1e-9);
            }
            self.max_heading = self
                .max_heading
                .max(claploc_geometry::angle_diff(a.2, v.2).abs());
        }
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn hop_lines(h: &HopStats, interval: bool) -> String {
    let mut out = String::new();
    for hop in Hop::ALL {
        let s = if interval {
            h.interval(hop)
        } else {
            h.total(hop)
        };
        out += &format!(
            "  {:<20} n {:>8}  p50 {:>9.1}  p99 {:>9.1}  p99.9 {:>9.1}  max {:>9.1} us\n",
            hop.label(),
            s.count,
            us(s.p50_ns),
            us(s.p99_ns),
            us(s.p999_ns),
            us(s.max_ns)
        );
    }
    out
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 7.0 * 86_400.0) {
        return Err(format!(
            "--duration must be within (0, 604800] s (got {})",
            a.duration
        ));
    }
    if !(a.speed.is_finite() && a.speed > 0.0 && a.speed <= 100.0) {
        return Err(format!("--speed must be within (0, 100] (got {})", a.speed));
    }
    if !(a.max_hop_ratio.is_finite() && a.max_hop_ratio > 0.0) {
        return Err(format!(
            "--max-hop-ratio must be a positive number (got {})",
            a.max_hop_ratio
        ));
    }
    if !(a.report_every.is_finite() && a.report_every >= 0.5) {
        return Err(format!(
            "--report-every must be at least 0.5 s (got {})",
            a.report_every
        ));
    }
    let mut config = Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    // The intake's flood limit is in frames per second of wall-clock time: a
    // replay at X times the speed sends X times the camera's rate, which must
    // not count as a flood (the services started here get the scaled limit).
    let scaled_rate = (config.intake.max_rate_hz * a.speed).min(1000.0);
    if a.speed > 1.0 && !a.attach {
        println!(
            "--speed {}: intake.max_rate_hz {} -> {scaled_rate} for the services started here",
            a.speed, config.intake.max_rate_hz
        );
        config.intake.max_rate_hz = scaled_rate;
        config.validate().map_err(|e| e.to_string())?;
    } else if a.speed > 1.0 {
        println!(
            "warning: --attach at --speed {}: the running intake's max_rate_hz ({}) thins frames above it unless it was started with at least {scaled_rate}",
            a.speed, config.intake.max_rate_hz
        );
    }
    let trace = Trace::load(&a.trace)?;
    let own_prefix = a.prefix.is_none() && !a.attach;
    let prefix = match &a.prefix {
        Some(p) => check_prefix(&config, p.clone())?,
        None if a.attach => config.runtime.prefix.clone(),
        None => format!(
            "claploc_soak_{}_{}_",
            std::process::id(),
            claploc_runtime::monotonic_ns() % 1_000_000_000
        ),
    };
    shutdown::install().map_err(|e| e.to_string())?;
    let temp_dir = std::env::temp_dir().join(format!("claploc-soak-{}", std::process::id()));
    let mut sup = None;
    if !a.attach {
        let names: Vec<&'static str> = RuntimeConfig::SERVICE_NAMES
            .into_iter()
            .filter(|n| config.runtime.service(n).is_some_and(|s| s.enabled))
            .collect();
        let bin_dir = locate_services(&names)?;
        let config_path = match &a.config {
            Some(p) if a.speed <= 1.0 => {
                std::fs::canonicalize(p).map_err(|e| format!("{}: {e}", p.display()))?
            }
            _ => {
                std::fs::create_dir_all(&temp_dir)
                    .map_err(|e| format!("{}: {e}", temp_dir.display()))?;
                let path = temp_dir.join("config.toml");
                let text = toml::to_string(&config).map_err(|e| format!("config: {e}"))?;
                std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
                path
            }
        };
        let specs = names
            .iter()
            .map(|n| ChildSpec::service(n, &bin_dir, &config_path, &prefix))
            .collect();
        sup = Some(Supervisor::start(specs, &prefix, &config.runtime).map_err(|e| e.to_string())?);
    }
    let result = soak(&a, trace, &prefix, &mut sup);
    if let Some(s) = &mut sup {
        let stopped = s.stop(STOP_TIMEOUT);
        print_stopped(&stopped);
    }
    drop(sup);
    let _ = std::fs::remove_dir_all(&temp_dir);
    if own_prefix {
        let _ = admin::teardown_prefix(&prefix);
    }
    result
}

fn soak(a: &Args, trace: Trace, prefix: &str, sup: &mut Option<Supervisor>) -> Result<(), String> {
    let rt = Runtime::with_prefix("soak", prefix).map_err(|e| e.to_string())?;
    let ports = Ports::new(&rt)?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let replayer = Replayer::new(&rt, trace, &a.trace.display().to_string(), true)?;
    match replayer.start_pose() {
        Some((from, p)) => println!(
            "each loop starts with SET_POSE ({:.3}, {:.3}, {:.1} deg), the trace's first {from}",
            p.x,
            p.y,
            p.theta.to_degrees()
        ),
        None => println!(
            "the trace has no fused pose or truth: loops start without SET_POSE, the services carry their state over (loops will differ)"
        ),
    }
    // the services are up once they read the replayed inputs
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut events = Vec::new();
    while replayer.readers() == 0 {
        if shutdown::requested().is_some() {
            return Err("interrupted before the services were up".to_string());
        }
        if let Some(s) = sup.as_mut() {
            s.poll(Instant::now(), &mut events)
                .map_err(|e| e.to_string())?;
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "no service read the replayed inputs under prefix {prefix:?} within 20 s"
            ));
        }
        std::thread::sleep(POLL_PERIOD);
    }
    // the raw transport, measured alongside for the whole soak on its own
    // prefix (ports are not Send: the probe lives in its thread)
    let raw_prefix = format!("{prefix}raw_");
    let raw = {
        let raw_prefix = raw_prefix.clone();
        let duration = a.duration;
        std::thread::spawn(move || crate::cmd::probe::measure_raw(&raw_prefix, duration, 500.0))
    };
    let mut report = Report::new();
    let mut det = Determinism::default();
    let mut health: BTreeMap<String, HealthSpan> = BTreeMap::new();
    let mut warm = false;
    let mut messages = 0u64;
    let mut failed = 0u64;
    let mut pose_count = 0u64;
    let mut event_log: Vec<String> = Vec::new();
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(a.duration);
    let mut next_report = start + Duration::from_secs_f64(a.report_every);
    let period = replayer.stamp_period_ns;
    let mut loops = 0u64;
    let mut stop_err: Option<String> = None;
    let mut between = |warm: bool,
                       report: &mut Report,
                       health: &mut BTreeMap<String, HealthSpan>,
                       det: &mut Determinism,
                       pose_count: &mut u64,
                       loops: u64|
     -> bool {
        if let Err(e) = ports.drain(report) {
            stop_err.get_or_insert(e);
            return false;
        }
        let _ = poses.drain(|p| {
            *pose_count += 1;
            det.pose(p, period);
        });
        if warm {
            for (name, h) in &report.health {
                health
                    .entry(name.clone())
                    .and_modify(|s| s.last = *h)
                    .or_insert(HealthSpan {
                        first: *h,
                        last: *h,
                    });
            }
        }
        if let Some(s) = sup.as_mut() {
            let _ = s.poll(Instant::now(), &mut events);
            for e in events.drain(..) {
                println!("  ! {e}");
                event_log.push(e.to_string());
            }
        }
        let now = Instant::now();
        if now >= next_report {
            next_report += Duration::from_secs_f64(a.report_every);
            println!(
                "[{:>6.0} s] loop {loops}, poses {pose_count}, interval latency:\n{}",
                now.duration_since(start).as_secs_f64(),
                hop_lines(&report.hops, true)
            );
            report.hops.next_interval();
        }
        now < end
    };
    let placing = replayer.start_pose().is_some();
    loop {
        if placing {
            det.placed = loops;
        }
        let (s, f, stopped) = replayer.play(loops, Some(a.speed), start, &mut || {
            between(
                warm,
                &mut report,
                &mut health,
                &mut det,
                &mut pose_count,
                loops,
            )
        });
        messages += s;
        failed += f;
        if stopped || Instant::now() >= end {
            break;
        }
        loops += 1;
        // after the first loop: the warm-up is over, memory counts from here
        warm = true;
    }
    std::thread::sleep(Duration::from_millis(100));
    between(
        true,
        &mut report,
        &mut health,
        &mut det,
        &mut pose_count,
        loops,
    );
    let raw = raw
        .join()
        .map_err(|_| "the raw transport probe thread panicked".to_string())
        .and_then(|r| r);
    let _ = admin::teardown_prefix(&raw_prefix);
    if let Some(e) = stop_err {
        return Err(e);
    }
    let restarts: u32 = match sup.as_ref() {
        Some(s) => s.children().map(|(n, _)| s.restarts(n)).sum(),
        None => 0,
    };
    println!(
        "\nclaploc soak: {:.1} s, {} loops started, {messages} messages replayed ({failed} failed), {pose_count} poses received, restarts {restarts}\n\noverall latency:\n{}",
        start.elapsed().as_secs_f64(),
        loops + 1,
        hop_lines(&report.hops, false)
    );
    println!(
        "{:<16} {:>7} {:>8} {:>12} {:>13} {:>13} {:>10}",
        "service", "drops", "misses", "worst (us)", "rss start MB", "rss end MB", "growth MB"
    );
    let mut failures = Vec::new();
    for (name, h) in &health {
        let growth = h.last.rss_bytes as f64 / 1e6 - h.first.rss_bytes as f64 / 1e6;
        println!(
            "{name:<16} {:>7} {:>8} {:>12.1} {:>13.2} {:>13.2} {:>10.3}",
            h.last.drops,
            h.last.deadline_misses,
            us(h.last.worst_cycle_ns),
            h.first.rss_bytes as f64 / 1e6,
            h.last.rss_bytes as f64 / 1e6,
            growth
        );
        if growth > a.max_rss_growth_mb {
            failures.push(format!("{name}: RSS grew {growth:.3} MB"));
        }
        if h.last.drops > 0 {
            failures.push(format!("{name}: {} drops", h.last.drops));
        }
    }
    if health.is_empty() {
        failures.push("no Health report after the warm-up loop (soak too short?)".to_string());
    }
    println!(
        "\ndeterminism: {} localized poses of loops 2.. compared with loop 1 at the same relative stamp: largest difference {:.6} m (loop {}, {:.3} s into it), {:.6} rad",
        det.compared, det.max_pos, det.max_pos_at.0, det.max_pos_at.1, det.max_heading
    );
    if restarts > 0 {
        failures.push(format!("{restarts} restarts"));
    }
    if failed > 0 {
        failures.push(format!("{failed} messages could not be published"));
    }
    match &raw {
        Ok(r) => {
            let raw_p99 = r.one_hop.p99_ns.max(1);
            println!(
                "\nraw iceoryx2 hop in the same run (500 Hz ping between two processes, same wake-up): n {} p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us",
                r.one_hop.count,
                us(r.one_hop.p50_ns),
                us(r.one_hop.p99_ns),
                us(r.one_hop.p999_ns),
                us(r.one_hop.max_ns)
            );
            for hop in Hop::ALL.into_iter().filter(|h| h.is_stage()) {
                let s = report.hops.total(hop);
                if s.count == 0 {
                    continue;
                }
                let ratio = s.p99_ns as f64 / raw_p99 as f64;
                println!("  {:<20} p99 / raw p99 = {ratio:.2}", hop.label());
                if ratio > a.max_hop_ratio {
                    failures.push(format!(
                        "{} p99 {:.1} us is {ratio:.2}x the raw hop's (over {}x)",
                        hop.label(),
                        us(s.p99_ns),
                        a.max_hop_ratio
                    ));
                }
            }
        }
        Err(e) => failures.push(format!("raw transport probe: {e}")),
    }
    for hop in [Hop::FrameToPose, Hop::ImuToPose] {
        let p99 = us(report.hops.total(hop).p99_ns);
        if p99 > a.max_p99_us {
            failures.push(format!(
                "{} p99 {p99:.1} us over {} us",
                hop.label(),
                a.max_p99_us
            ));
        }
    }
    if failures.is_empty() {
        println!("verdict: PASS");
        Ok(())
    } else {
        println!("verdict: FAIL ({})", failures.join("; "));
        Err(format!("soak failed: {}", failures.join("; ")))
    }
}

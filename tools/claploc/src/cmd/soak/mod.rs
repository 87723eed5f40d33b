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
//!
//! `replay` is the replay thread, `report` the accounting of health,
//! determinism and latency lines.

mod replay;
mod report;

use replay::{ReplayJob, spawn_replay};
use report::{Determinism, HealthSpan, hop_lines};

use crate::cmd::attach;
use crate::cmd::probe::hops::Hop;
use crate::cmd::probe::pipeline::{Ports, Report};
use crate::cmd::probe::us;
use crate::cmd::run::{check_prefix, print_stopped};
use crate::error::CliError;
use claploc_launcher::{
    ChildSpec, POLL_PERIOD, STOP_TIMEOUT, Supervisor, config_file, enabled_services,
    locate_services,
};
use claploc_runtime::{Runtime, admin, shutdown, topics};
use claploc_trace::Trace;
use rt_config::Config;
use std::collections::BTreeMap;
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
    /// Seconds into each loop after which its poses count as settled in
    /// the determinism report (the trace's end and start are not the same
    /// motion state: the InEKF and the particles need a moment after the
    /// seam).
    #[arg(long, default_value_t = 3.0)]
    settle_s: f64,
    /// The warm-up ends after the first loop or after this many seconds,
    /// whichever comes first (a long trace plays one loop only); memory
    /// growth and drops count from then on.
    #[arg(long, default_value_t = 30.0)]
    warm_up_s: f64,
    /// Seconds between interval reports.
    #[arg(long, default_value_t = 60.0)]
    report_every: f64,
}

/// Runs the command: exit code 1 when the verdict fails (or the run does),
/// 2 for bad arguments or input, or nothing under the prefix with --attach.
pub fn run(a: Args) -> Result<(), CliError> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 7.0 * 86_400.0) {
        return Err(CliError::Usage(format!(
            "--duration must be within (0, 604800] s (got {})",
            a.duration
        )));
    }
    if !(a.speed.is_finite() && a.speed > 0.0 && a.speed <= 100.0) {
        return Err(CliError::Usage(format!(
            "--speed must be within (0, 100] (got {})",
            a.speed
        )));
    }
    if !(a.warm_up_s.is_finite() && a.warm_up_s >= 0.0) {
        return Err(CliError::Usage(format!(
            "--warm-up-s must be a non-negative number (got {})",
            a.warm_up_s
        )));
    }
    if !(a.settle_s.is_finite() && a.settle_s >= 0.0) {
        return Err(CliError::Usage(format!(
            "--settle-s must be a non-negative number (got {})",
            a.settle_s
        )));
    }
    if !(a.max_hop_ratio.is_finite() && a.max_hop_ratio > 0.0) {
        return Err(CliError::Usage(format!(
            "--max-hop-ratio must be a positive number (got {})",
            a.max_hop_ratio
        )));
    }
    if !(a.report_every.is_finite() && a.report_every >= 0.5) {
        return Err(CliError::Usage(format!(
            "--report-every must be at least 0.5 s (got {})",
            a.report_every
        )));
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
    let trace = crate::cmd::trace::load(&a.trace, "claploc soak")?;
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
    if a.attach {
        attach::require_running(
            "claploc soak --attach",
            &prefix,
            "without --attach the soak starts services of its own",
        )?;
    }
    shutdown::install().map_err(|e| e.to_string())?;
    let temp_dir = std::env::temp_dir().join(format!("claploc-soak-{}", std::process::id()));
    let mut sup = None;
    if !a.attach {
        let names = enabled_services(&config.runtime);
        let bin_dir = locate_services(&names)?;
        // a faster replay changes the config: the services read it from a file of this run
        let given = a.config.as_deref().filter(|_| a.speed <= 1.0);
        let config_path = config_file(given, &config, &temp_dir)?;
        let specs = ChildSpec::services(&names, &bin_dir, &config_path, &prefix);
        sup = Some(
            Supervisor::start(specs, &prefix, &config.runtime)
                .map_err(|e| CliError::failed(e.to_string()))?,
        );
    }
    // the verdict and every failure of the run itself: exit code 1
    let result = soak(&a, trace, &prefix, &mut sup).map_err(CliError::Failed);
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
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let rt = Runtime::with_prefix("soak", prefix).map_err(|e| e.to_string())?;
    let ports = Ports::new(&rt)?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    let current_loop = Arc::new(AtomicU64::new(0));
    let (setup_tx, setup_rx) = std::sync::mpsc::channel();
    // the end is set once the services are up; until then a generous bound
    let setup_deadline = Instant::now() + Duration::from_secs(30);
    let end_after_setup = Duration::from_secs_f64(a.duration);
    let replay = spawn_replay(ReplayJob {
        trace,
        name: a.trace.display().to_string(),
        prefix: prefix.to_string(),
        speed: a.speed,
        end: setup_deadline + end_after_setup,
        stop: stop.clone(),
        current_loop: current_loop.clone(),
        setup: setup_tx,
    });
    let mut events = Vec::new();
    let setup = loop {
        match setup_rx.recv_timeout(POLL_PERIOD) {
            Ok(Ok(s)) => break s,
            Ok(Err(e)) => {
                let _ = replay.join();
                return Err(e);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(match replay.join() {
                    Ok(Err(e)) => e,
                    _ => "the replay thread ended before it started".to_string(),
                });
            }
        }
        if shutdown::requested().is_some() {
            stop.store(true, Ordering::Relaxed);
        }
        if let Some(s) = sup.as_mut()
            && let Err(e) = s.poll(Instant::now(), &mut events)
        {
            stop.store(true, Ordering::Relaxed);
            let _ = replay.join();
            return Err(e.to_string());
        }
    };
    match setup.start_pose {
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
    // the raw transport, measured alongside for the whole soak on its own
    // prefix (ports are not Send: the probe lives in its thread)
    let raw_prefix = format!("{prefix}raw_");
    let raw = {
        let raw_prefix = raw_prefix.clone();
        let duration = a.duration;
        std::thread::spawn(move || crate::cmd::probe::measure_raw(&raw_prefix, duration, 500.0))
    };
    let mut report = Report::new();
    let mut det = Determinism {
        settle_ns: shared_types::stamp::Nanos::from_secs(a.settle_s).ns(),
        ..Determinism::default()
    };
    let mut health: BTreeMap<String, HealthSpan> = BTreeMap::new();
    let mut pose_count = 0u64;
    let mut event_log: Vec<String> = Vec::new();
    let start = Instant::now();
    let end = start + end_after_setup;
    let mut next_report = start + Duration::from_secs_f64(a.report_every);
    let pb = crate::progress::bar("soak");
    let period = setup.stamp_period_ns;
    let placing = setup.start_pose.is_some();
    let mut stop_err: Option<String> = None;
    // the reading side: drains every 2 ms (the 64-sample buffers hold
    // 12.8 ms of a 500 Hz stream replayed at 10x)
    loop {
        let loops = current_loop.load(Ordering::Relaxed);
        if placing {
            det.placed = loops;
        }
        // after the first loop or --warm-up-s, whichever comes first: the
        // warm-up is over, memory and drops count from here
        let warm = loops > 0 || start.elapsed().as_secs_f64() >= a.warm_up_s;
        if let Err(e) = ports.drain(&mut report) {
            stop_err.get_or_insert(e);
            break;
        }
        let _ = poses.drain(|p| {
            pose_count += 1;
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
                pb.suspend(|| println!("  ! {e}"));
                event_log.push(e.to_string());
            }
        }
        let now = Instant::now();
        let elapsed = now.duration_since(start).as_secs_f64();
        pb.set_position((elapsed / a.duration * 1000.0).min(1000.0) as u64);
        if now >= next_report {
            next_report += Duration::from_secs_f64(a.report_every);
            pb.suspend(|| {
                println!(
                    "[{elapsed:>6.0} s] loop {loops}, poses {pose_count}, interval latency:\n{}",
                    hop_lines(&report.hops, true)
                )
            });
            report.hops.next_interval();
        }
        if shutdown::requested().is_some() || now >= end || replay.is_finished() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    pb.finish_and_clear();
    stop.store(true, Ordering::Relaxed);
    let (messages, failed, loops, slips) = match replay.join() {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            stop_err.get_or_insert(e);
            (0, 0, 0, (Duration::ZERO, 0))
        }
        Err(_) => {
            stop_err.get_or_insert("the replay thread panicked".to_string());
            (0, 0, 0, (Duration::ZERO, 0))
        }
    };
    // the last poses of the last loop
    std::thread::sleep(Duration::from_millis(100));
    let _ = ports.drain(&mut report);
    let _ = poses.drain(|p| {
        pose_count += 1;
        det.pose(p, period);
    });
    for (name, h) in &report.health {
        if let Some(s) = health.get_mut(name) {
            s.last = *h;
        }
    }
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
        loops,
        hop_lines(&report.hops, false)
    );
    if slips.1 > 0 {
        println!(
            "the replay fell behind its schedule {} times (the soak process was off the CPU) and moved on instead of bursting: {:.1} ms in total",
            slips.1,
            slips.0.as_secs_f64() * 1e3
        );
    }
    println!(
        "{:<16} {:>7} {:>13} {:>8} {:>12} {:>13} {:>13} {:>10}",
        "service",
        "drops",
        "warm-up drops",
        "misses",
        "worst (us)",
        "rss start MB",
        "rss end MB",
        "growth MB"
    );
    let mut failures = Vec::new();
    for (name, h) in &health {
        let growth = h.last.rss_bytes as f64 / 1e6 - h.first.rss_bytes as f64 / 1e6;
        // drops after the warm-up loop (the services' first samples may
        // arrive before their loops run); a restart resets the counters
        let drops = h.last.drops.saturating_sub(h.first.drops);
        println!(
            "{name:<16} {:>7} {:>13} {:>8} {:>12.1} {:>13.2} {:>13.2} {:>10.3}",
            drops,
            h.first.drops,
            h.last.deadline_misses,
            us(h.last.worst_cycle_ns),
            h.first.rss_bytes as f64 / 1e6,
            h.last.rss_bytes as f64 / 1e6,
            growth
        );
        if growth > a.max_rss_growth_mb {
            failures.push(format!("{name}: RSS grew {growth:.3} MB"));
        }
        if drops > 0 {
            failures.push(format!("{name}: {drops} drops after the warm-up"));
        }
    }
    if health.is_empty() {
        failures.push("no Health report after the warm-up (soak too short?)".to_string());
    }
    println!(
        "\ndeterminism: {} localized poses of loops 2.. compared with loop 1 at the same relative stamp: largest difference {:.6} m (loop {}, {:.3} s into it), {:.6} rad; {:.3} s or more into a loop: {:.6} m, {:.6} rad",
        det.compared,
        det.max_pos,
        det.max_pos_at.0,
        det.max_pos_at.1,
        det.max_heading,
        a.settle_s,
        det.settled_pos,
        det.settled_heading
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
            println!(
                "the machine's timer wake-up lateness in the same run (the probe's 500 Hz timerfd): p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1} us",
                us(r.timer_lateness.p50_ns),
                us(r.timer_lateness.p99_ns),
                us(r.timer_lateness.p999_ns),
                us(r.timer_lateness.max_ns)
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

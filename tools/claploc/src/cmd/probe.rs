//! `claploc probe`: latency measurements.
//!
//! `--raw` measures the transport itself: this process publishes a 500 Hz
//! stream, a second process of its own (`claploc probe --raw-echo`, hidden)
//! wakes on each sample through the WaitSet exactly as the services do and
//! answers; the report gives one hop (publish -> reader has the sample) and
//! the round trip as HdrHistogram percentiles.
//!
//! Without `--raw` the probe reads every service of a running stack
//! (`claploc run --prefix P`) and reports each hop and the two end-to-end
//! chains from the message headers ([`hops`]), plus each service's latest
//! `Health`; `--inject` also plays a simulated robot into the stack
//! ([`pipeline`]).

pub(crate) mod hops;
pub(crate) mod pipeline;

use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::admin;
use claploc_runtime::probe::{LatencyStats, RawProbe, RawProbeReport, run_echo};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Arguments of `claploc probe`.
#[derive(clap::Args)]
pub struct Args {
    /// Measure plain iceoryx2 one-hop latency and round trip between two
    /// processes of the probe's own, with the services' wake-up mechanism.
    #[arg(long)]
    raw: bool,
    /// Measurement time, s.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Stream rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Print the report as JSON with stable keys.
    #[arg(long)]
    json: bool,
    /// iceoryx2 prefix: of the stack to probe (default: the config's
    /// `runtime.prefix`); with `--raw` a fresh one for this run, removed after.
    #[arg(long)]
    prefix: Option<String>,
    /// Drive the pipeline with a simulated robot (500 Hz IMU and
    /// kinematics, landmark frames at --frame-hz) while measuring.
    #[arg(long, conflicts_with = "raw")]
    inject: bool,
    /// Camera rate of the injected landmark frames, Hz.
    #[arg(long, default_value_t = 40.0)]
    frame_hz: f64,
    /// With --inject: send the landmark frames as binary UDP datagrams to
    /// the intake at IP:PORT (its `intake.udp_bind`) instead of publishing
    /// them on claploc/detections; the frame hops then start at the send.
    #[arg(long, value_name = "IP:PORT", requires = "inject")]
    udp: Option<std::net::SocketAddr>,
    /// Config (TOML): the stack's prefix and the injected robot's field
    /// and vision model; with `--raw`, its `runtime.cpu_dma_latency_us` is
    /// held during the measurement as the launcher holds it. Built-in
    /// defaults when omitted.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// The echo side of `--raw` (started by the probe itself).
    #[arg(long, hide = true)]
    raw_echo: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), CliError> {
    if a.raw_echo {
        let prefix = a
            .prefix
            .ok_or("--raw-echo needs the --prefix of the probe")?;
        return run_echo(&prefix)
            .map(|_| ())
            .map_err(|e| CliError::failed(e.to_string()));
    }
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        return Err(CliError::Usage(format!(
            "--duration must be within (0, 86400] s (got {})",
            a.duration
        )));
    }
    if !(a.rate.is_finite() && (1.0..=10_000.0).contains(&a.rate)) {
        return Err(CliError::Usage(format!(
            "--rate must be within [1, 10000] Hz (got {})",
            a.rate
        )));
    }
    if !a.raw {
        return probe_pipeline(&a);
    }
    let own_prefix = a.prefix.is_none();
    let prefix = a
        .prefix
        .clone()
        .unwrap_or_else(|| format!("claploc_probe_{}_", std::process::id()));
    // the config's CPU wake-up latency request, as the launcher would hold it
    let config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let cpu_latency = config.runtime.cpu_dma_latency_us.and_then(|us| {
        claploc_runtime::process::request_cpu_latency(us)
            .map_err(|e| {
                eprintln!(
                    "claploc probe: warning: runtime.cpu_dma_latency_us = {us} not applied ({e})"
                )
            })
            .ok()
    });
    let cpu_latency_us = cpu_latency.as_ref().map(|r| r.latency_us);
    let report = measure_raw(&prefix, a.duration, a.rate).map_err(CliError::Failed)?;
    drop(cpu_latency);
    if own_prefix {
        // Both processes are gone: nothing of the run may stay behind.
        admin::teardown_prefix(&prefix).map_err(|e| CliError::failed(e.to_string()))?;
    }
    if a.json {
        println!("{}", to_json(&report, &a, &prefix, cpu_latency_us));
    } else {
        print!("{}", table(&report, &a, &prefix, cpu_latency_us));
    }
    Ok(())
}

/// What the probe can do without a stack, in its "nothing runs" errors.
const WITHOUT_A_STACK: &str = "`claploc probe --raw` measures the transport alone";

fn probe_pipeline(a: &Args) -> Result<(), CliError> {
    if !(a.frame_hz.is_finite() && (1.0..=200.0).contains(&a.frame_hz)) {
        return Err(CliError::Usage(format!(
            "--frame-hz must be within [1, 200] Hz (got {})",
            a.frame_hz
        )));
    }
    let config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let prefix = a
        .prefix
        .clone()
        .unwrap_or_else(|| config.runtime.prefix.clone());
    attach::require_running("claploc probe", &prefix, WITHOUT_A_STACK)?;
    claploc_runtime::shutdown::install().map_err(|e| e.to_string())?;
    let o = pipeline::Options {
        duration: a.duration,
        prefix: &prefix,
        inject: a.inject,
        frame_hz: a.frame_hz,
        udp: a.udp,
        config: &config,
        live: pipeline::live_wanted(a.json),
    };
    let report = pipeline::measure(&o).map_err(CliError::Failed)?;
    if a.json {
        let v = pipeline::to_json(&report, &o, machine());
        println!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", pipeline::table(&report, &o, machine()));
    }
    if report.hops.poses == 0 && !report.interrupted {
        // the stack runs (checked at the start) but produced nothing
        return Err(CliError::Usage(format!(
            "no fused pose was read under prefix {prefix:?} in {:.1} s: is the whole stack running (`claploc run --prefix {prefix}`){}? ({WITHOUT_A_STACK})",
            report.elapsed_s,
            if a.inject {
                ""
            } else {
                " and a robot publishing (or pass --inject)"
            }
        )));
    }
    Ok(())
}

/// The raw transport measurement under `prefix` (the caller's own: the
/// caller tears it down): starts the echo process, pings at `rate` Hz for
/// `duration_s`, stops the echo.
pub(crate) fn measure_raw(
    prefix: &str,
    duration_s: f64,
    rate: f64,
) -> Result<RawProbeReport, String> {
    let probe = RawProbe::new(prefix).map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find own binary: {e}"))?;
    let mut echo = Command::new(exe)
        .args(["probe", "--raw-echo", "--prefix", prefix])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start the echo process: {e}"))?;
    let result = probe
        .wait_for_echo(Duration::from_secs(10))
        .map_err(|e| e.to_string())
        .and_then(|up| {
            if up {
                probe
                    .measure(Duration::from_secs_f64(duration_s), rate)
                    .map_err(|e| e.to_string())
            } else {
                Err("the echo process did not answer within 10 s".to_string())
            }
        });
    stop(&mut echo)?;
    drop(probe);
    result
}

/// SIGTERM, then SIGKILL after 5 s.
fn stop(child: &mut Child) -> Result<(), String> {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match child.try_wait() {
            Ok(Some(status)) if status.success() => return Ok(()),
            Ok(Some(status)) => return Err(format!("the echo process failed: {status}")),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return Err("the echo process did not stop on SIGTERM".to_string());
            }
        }
    }
}

/// ns as us, for the reports.
pub(crate) fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// The column names of [`stats_cells`], aligned with them.
pub(crate) fn stats_header_cells() -> String {
    format!(
        " {:>7} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "count", "p50", "p90", "p99", "p99.9", "max"
    )
}

/// The count and the p50, p90, p99, p99.9 and max of `s` in us, as the
/// columns of a latency table row (each with its leading space).
pub(crate) fn stats_cells(s: &LatencyStats) -> String {
    format!(
        " {:>7} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1}",
        s.count,
        us(s.p50_ns),
        us(s.p90_ns),
        us(s.p99_ns),
        us(s.p999_ns),
        us(s.max_ns)
    )
}

/// Percentiles as JSON with stable keys (us).
pub(crate) fn stats_json(s: &LatencyStats) -> serde_json::Value {
    serde_json::json!({
        "count": s.count,
        "p50_us": us(s.p50_ns),
        "p90_us": us(s.p90_ns),
        "p99_us": us(s.p99_ns),
        "p99_9_us": us(s.p999_ns),
        "max_us": us(s.max_ns),
        "mean_us": s.mean_ns / 1000.0,
    })
}

fn machine() -> (usize, String) {
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".to_string());
    (cpus, model)
}

fn to_json(r: &RawProbeReport, a: &Args, prefix: &str, cpu_latency_us: Option<u32>) -> String {
    let (cpus, model) = machine();
    let v = serde_json::json!({
        "mode": "raw",
        "prefix": prefix,
        "rate_hz": r.rate_hz,
        "duration_s": a.duration,
        "sent": r.sent,
        "answered": r.answered,
        "drops": r.drops,
        "deadline_misses": r.deadline_misses,
        "interrupted": r.interrupted.is_some(),
        "one_hop": stats_json(&r.one_hop),
        "round_trip": stats_json(&r.round_trip),
        "timer_lateness": stats_json(&r.timer_lateness),
        "machine": { "cpus": cpus, "model": model },
        "cpu_dma_latency_us": cpu_latency_us,
    });
    serde_json::to_string_pretty(&v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

fn table(r: &RawProbeReport, a: &Args, prefix: &str, cpu_latency_us: Option<u32>) -> String {
    let (cpus, model) = machine();
    let row = |name: &str, s: &LatencyStats| format!("{name:<11}{}\n", stats_cells(s));
    let mut out = format!(
        "raw iceoryx2 transport: 2 processes, {} Hz for {} s, publish+notify -> WaitSet wake-up\n\
         machine: {cpus} CPUs, {model}; prefix {prefix}; CPU wake-up latency request: {}\n\n\
         {:<11}{}   (us)\n",
        r.rate_hz,
        a.duration,
        cpu_latency_us.map_or("none".to_string(), |us| format!("{us} us")),
        "",
        stats_header_cells(),
    );
    out += &row("one hop", &r.one_hop);
    out += &row("round trip", &r.round_trip);
    out += &row("timer late", &r.timer_lateness);
    out += "(timer late: how late the probe's own periodic timerfd woke it, the\n machine's wake-up floor that no process chain on it can beat)\n";
    out += &format!(
        "\nsent {}, answered {}, drops {}, probe deadline misses {}{}\n",
        r.sent,
        r.answered,
        r.drops,
        r.deadline_misses,
        if r.interrupted.is_some() {
            " (interrupted)"
        } else {
            ""
        }
    );
    out
}

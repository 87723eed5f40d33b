//! `claploc trace record|replay|info|export|import`: byte-exact MCAP
//! recordings of the pipeline's shared-memory traffic (the layout in
//! `claploc_trace`).

//!
//! `record` taps the live services, `replay` plays a trace into them
//! ([`Replayer`], also the soak's player); `info`, `export` and `import`
//! (here) work on files only.

mod lockstep;
mod record;
mod replay;

pub(crate) use replay::Replayer;

use crate::error::CliError;
use claploc_trace::Trace;
use std::path::PathBuf;

/// Arguments of `claploc trace`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Subcommand)]
enum Cmd {
    /// Record every message of the chosen services into a trace file (MCAP).
    Record(RecordArgs),
    /// Publish a trace's sensor messages (imu, kinematics, detections)
    /// into the live services with the recorded timing.
    Replay(ReplayArgs),
    /// Services, counts, rates, duration and gaps of a trace.
    Info {
        /// Trace file.
        #[arg(long = "trace")]
        file: PathBuf,
    },
    /// A trace's sensor messages (and odometry, truth) as a scenario file.
    Export {
        /// Trace file.
        #[arg(long = "trace")]
        file: PathBuf,
        /// Scenario file to write (JSON Lines).
        #[arg(
            long = "output",
            short = 'o',
            visible_alias = "scenario",
            value_name = "FILE"
        )]
        scenario: PathBuf,
        /// Field preset of the scenario header when the trace has none (a
        /// recorded trace); default: the built-in config's.
        #[arg(long)]
        field: Option<String>,
    },
    /// A scenario file as a trace (MCAP: opens in Foxglove and any MCAP
    /// reader).
    Import {
        /// Scenario file.
        #[arg(long)]
        scenario: PathBuf,
        /// Trace file to write (MCAP, conventionally `.mcap`).
        #[arg(
            long = "output",
            short = 'o',
            visible_alias = "out",
            value_name = "FILE"
        )]
        out: PathBuf,
    },
}

#[derive(clap::Args)]
struct RecordArgs {
    /// Trace file to write (MCAP, conventionally `.mcap`).
    #[arg(
        long = "output",
        short = 'o',
        visible_alias = "out",
        value_name = "FILE"
    )]
    out: PathBuf,
    /// Services, comma separated, short (`imu`) or full (`claploc/imu`)
    /// names; default: every service but the large hypotheses.
    #[arg(long, value_delimiter = ',')]
    services: Option<Vec<String>>,
    /// Recording time, s (default: until SIGINT/SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
    /// The stack recorded; its config's field is drawn in the recording's
    /// Foxglove channels.
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// Trace file.
    #[arg(long = "trace")]
    file: PathBuf,
    /// Speed: a factor (2 = twice as fast) or `max` (no waiting).
    #[arg(long, default_value = "1")]
    speed: String,
    /// Times to play the trace (stamps continue across loops).
    #[arg(long = "loop", default_value_t = 1)]
    loops: u64,
    /// Do not place the robot at the trace's start pose (a `SET_POSE`
    /// reset) at the start of each loop.
    #[arg(long)]
    no_set_pose: bool,
    /// Lockstep: send each input only when the services (running with
    /// `runtime.lockstep = true`) have passed the previous one through the
    /// whole pipeline; as fast as they go, `--speed` does not apply. The
    /// services then see their inputs as `claploc localize` does.
    #[arg(long)]
    lockstep: bool,
    /// With `--lockstep`: write the fused pose after each IMU sample at
    /// full precision to FILE (the format of `claploc localize --fused`).
    #[arg(long, value_name = "FILE", requires = "lockstep")]
    fused: Option<PathBuf>,
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), CliError> {
    match a.cmd {
        Cmd::Record(r) => record::record(r),
        Cmd::Replay(r) => replay::replay(r),
        Cmd::Info { file } => {
            print!("{}", info_text(&Trace::load(&file)?, &file));
            Ok(())
        }
        Cmd::Export {
            file,
            scenario: out,
            field,
        } => {
            let trace = load(&file, "claploc trace export")?;
            let field = field.unwrap_or_else(|| rt_config::Config::default().field.preset);
            let fallback = scenario::Header::for_preset(
                &field,
                None,
                &format!("exported from {}", file.display()),
            )
            .ok_or_else(|| format!("--field {field}: not a field preset"))?;
            let s = claploc_trace::to_scenario(&trace, Some(fallback))?;
            s.save(&out)
                .map_err(|e| format!("{}: {e}", out.display()))?;
            println!(
                "{}: {} imu, {} kinematics, {} frames, {} odometry, {} truth records",
                out.display(),
                s.imu.len(),
                s.kinematics.len(),
                s.landmarks.len(),
                s.odometry.len(),
                s.truth.len()
            );
            Ok(())
        }
        Cmd::Import {
            scenario: path,
            out,
        } => {
            let pb = crate::progress::bar("trace import: reading the scenario");
            let s = scenario::Scenario::load(&path).map_err(|e| e.to_string())?;
            pb.set_position(600);
            pb.set_message("trace import: converting");
            let (trace, loss) = claploc_trace::from_scenario(&s)?;
            drop(s);
            pb.set_position(750);
            pb.set_message("trace import: writing the trace");
            trace.save(&out)?;
            pb.finish_and_clear();
            println!("{}: {} records", out.display(), trace.records.len());
            if !loss.is_exact() {
                println!(
                    "not exact: {} times rounded to the ns, {} confidences changed (f32, or an explicit 1.0), {} observations and {} feet over capacity dropped",
                    loss.rounded_times,
                    loss.changed_confidences,
                    loss.dropped_observations,
                    loss.dropped_feet
                );
            }
            Ok(())
        }
    }
}

/// What a cut recording holds, in a sentence: where it ends and what the
/// reader kept.
pub(crate) fn cut_text(t: &Trace) -> Option<String> {
    t.cut.as_ref().map(|c| {
        format!(
            "cut at byte {}, not finished (its recorder was killed?): {}; the {} records before it are read",
            c.offset,
            c.what,
            t.records.len()
        )
    })
}

/// Reads a trace file; a cut one (its recorder was killed) is read up to
/// the cut, with a warning on stderr saying where.
pub(crate) fn load(path: &std::path::Path, command: &str) -> Result<Trace, String> {
    let t = Trace::load(path)?;
    if let Some(c) = cut_text(&t) {
        eprintln!("{command}: warning: {}: {c}", path.display());
    }
    Ok(t)
}

fn info_text(t: &Trace, path: &std::path::Path) -> String {
    let info = t.info();
    let first = info.iter().filter_map(|i| i.span_ns.map(|s| s.0)).min();
    let last = info.iter().filter_map(|i| i.span_ns.map(|s| s.1)).max();
    let duration = match (first, last) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
        _ => 0.0,
    };
    let mut out = format!(
        "{}: MCAP, {} records, {:.3} s{}\n{}\n{:<26} {:<30} {:>7} {:>9} {:>9} {:>12} {:>6} {:>5}\n",
        path.display(),
        t.records.len(),
        duration,
        if t.metadata.is_empty() {
            ""
        } else {
            ", scenario header in the metadata"
        },
        cut_text(t).map_or(String::new(), |c| format!("{c}\n")),
        "service",
        "type",
        "size",
        "count",
        "rate Hz",
        "max gap ms",
        "gaps",
        "back"
    );
    for i in &info {
        out += &format!(
            "{:<26} {:<30} {:>7} {:>9} {:>9.1} {:>12.1} {:>6} {:>5}\n",
            i.entry.name,
            i.entry.type_name,
            i.entry.size,
            i.count,
            i.rate_hz,
            i.max_gap_ns as f64 * 1e-6,
            i.gaps,
            i.backwards
        );
    }
    out
}

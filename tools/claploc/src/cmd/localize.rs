//! `claploc localize`: the whole pipeline offline, one process, one file.

pub use crate::methods::Method;
use crate::progress;
use claploc_offline::{FusedWriter, OdometryChoice, PoseWriter, RunError};
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

/// Odometry sources.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OdometryArg {
    /// The InEKF over imu and kinematics records.
    Inekf,
    /// The scenario's odometry records.
    Records,
    /// The InEKF when imu and kinematics are present, records otherwise.
    Auto,
}

impl OdometryArg {
    /// The runner's choice.
    pub fn choice(self) -> OdometryChoice {
        match self {
            OdometryArg::Inekf => OdometryChoice::Inekf,
            OdometryArg::Records => OdometryChoice::Records,
            OdometryArg::Auto => OdometryChoice::Auto,
        }
    }
}

/// Arguments of `claploc localize`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (JSON Lines, format v1).
    #[arg(long)]
    scenario: PathBuf,
    /// Poses CSV to write.
    #[arg(long, short = 'o', visible_alias = "out", value_name = "FILE")]
    output: PathBuf,
    /// Localization method.
    #[arg(long, value_enum, default_value = "clap")]
    method: Method,
    /// Odometry source.
    #[arg(long, value_enum, default_value = "auto")]
    odometry: OdometryArg,
    /// Config file (TOML); built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also write the fused-pose message of every odometry sample at full
    /// precision (`--method clap`): the file `claploc trace replay
    /// --lockstep --fused` writes from the live services, for comparing
    /// the two byte for byte.
    #[arg(long, value_name = "FILE")]
    fused: Option<PathBuf>,
    /// Print the wall time of each phase (read, run, flush) to stderr.
    #[arg(long)]
    timings: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let start = Instant::now();
    let config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let s = scenario::Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let read = start.elapsed();
    let choice = a.odometry.choice();
    let in_scenario = |e: String| format!("{}: {e}", a.scenario.display());
    // before the output file exists: a scenario without the chosen source
    claploc_offline::choose_source(&s, choice).map_err(in_scenario)?;
    if let Some(note) = cap_note(&s, config.clap.max_landmarks) {
        eprintln!("{note}");
    }
    // the field comes from the scenario's header (claploc_offline::config_for)
    let mut localizer = crate::methods::build(a.method, &config, &s.header)?;
    if a.fused.is_some() && localizer.fused().is_none() {
        return Err(format!(
            "--fused: the {} method makes no fused-pose messages (only clap does)",
            a.method.name()
        ));
    }
    let create = |path: &PathBuf| {
        std::fs::File::create(path)
            .map(|f| BufWriter::with_capacity(1 << 20, f))
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    let mut w = PoseWriter::new(create(&a.output)?).map_err(|e| e.to_string())?;
    let mut fused = match &a.fused {
        Some(path) => {
            Some(FusedWriter::new(create(path)?).map_err(|e| format!("{}: {e}", path.display()))?)
        }
        None => None,
    };
    let pb = progress::bar("localize");
    // which file a write error is about
    let fused_failed = std::cell::Cell::new(false);
    claploc_offline::run_scenario_with(
        &s,
        choice,
        &config.inekf,
        config.localize.output_hz,
        localizer.as_mut(),
        |row| {
            if let (Some(f), Some(m)) = (fused.as_mut(), row.fused.as_ref()) {
                f.write(m).inspect_err(|_| fused_failed.set(true))?;
            }
            w.write(row)
        },
        |f| pb.set_position((f * 1000.0) as u64),
    )
    .map_err(|e| match e {
        RunError::Odometry(m) => in_scenario(m),
        RunError::Output(e) => {
            let path = match (&a.fused, fused_failed.get()) {
                (Some(fused), true) => fused,
                _ => &a.output,
            };
            format!("{}: {e}", path.display())
        }
    })?;
    pb.finish_and_clear();
    let ran = start.elapsed();
    w.finish()
        .map_err(|e| format!("{}: {e}", a.output.display()))?;
    if let (Some(f), Some(path)) = (fused, &a.fused) {
        f.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(line) = localizer.summary() {
        eprintln!("{line}");
    }
    if a.timings {
        let total = start.elapsed();
        eprintln!(
            "timings: read {:.3} s, run {:.3} s (odometry, {}, output), flush {:.3} s, total {:.3} s",
            read.as_secs_f64(),
            (ran - read).as_secs_f64(),
            a.method.name(),
            (total - ran).as_secs_f64(),
            total.as_secs_f64()
        );
    }
    Ok(())
}

/// A note when the scenario's frames hold more detections than the methods
/// use (`clap.max_landmarks`, closest first): e.g. `claploc sim
/// --outlier-ratio` appends false detections after the detector's cap of 7,
/// and a localizer at the default 7 would cut them again.
fn cap_note(s: &scenario::Scenario, cap: usize) -> Option<String> {
    let over = s
        .landmarks
        .iter()
        .filter(|f| f.observations.len() > cap)
        .count();
    let most = s.landmarks.iter().map(|f| f.observations.len()).max()?;
    (over > 0).then(|| {
        format!(
            "note: {over} of {} landmark frames hold more than clap.max_landmarks = {cap} \
             detections (up to {most}); the method uses the closest {cap} of each \
             (set clap.max_landmarks to {} in --config to use them all)",
            s.landmarks.len(),
            most.min(shared_types::MAX_LANDMARKS)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::parse_args;
    use claploc_sim::{SimOptions, TrajectoryKind, generate};

    #[test]
    fn frames_beyond_the_methods_cap_are_noted() {
        let clean = generate(&SimOptions {
            duration: Some(5.0),
            raw_imu: false,
            ..SimOptions::default()
        })
        .unwrap();
        assert_eq!(cap_note(&clean, 7), None);
        let outliers = generate(&SimOptions {
            duration: Some(5.0),
            raw_imu: false,
            outlier_ratio: 1.2,
            ..SimOptions::default()
        })
        .unwrap();
        let note = cap_note(&outliers, 7).expect("a note");
        assert!(note.contains("clap.max_landmarks = 7"), "{note}");
        assert_eq!(cap_note(&outliers, 16), None);
    }

    fn localize(args: &[&str]) -> Result<(), String> {
        let mut v = vec!["localize"];
        v.extend_from_slice(args);
        run(parse_args(&v).map_err(|e| e.to_string())?)
    }

    #[test]
    fn runs_twice_to_the_same_bytes_and_checks_the_source_first() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("s.jsonl");
        let s = generate(&SimOptions {
            trajectory: TrajectoryKind::C,
            duration: Some(10.0),
            ..SimOptions::default()
        })
        .unwrap();
        s.save(&scenario).unwrap();
        let scenario = scenario.to_str().unwrap();
        let out = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
        for odometry in ["auto", "records"] {
            let (a, b) = (out("a.csv"), out("b.csv"));
            for o in [&a, &b] {
                let args = [
                    "--scenario",
                    scenario,
                    "--output",
                    o,
                    "--method",
                    "clap",
                    "--odometry",
                    odometry,
                    "--timings",
                ];
                localize(&args).unwrap();
            }
            let a = std::fs::read(a).unwrap();
            assert_eq!(a, std::fs::read(b).unwrap(), "--odometry {odometry}");
            // one row per odometry sample: 500 Hz (InEKF) or 100 Hz (records)
            let rows = a.iter().filter(|&&c| c == b'\n').count() - 1;
            let expected = if odometry == "auto" {
                s.imu.len()
            } else {
                s.odometry.len()
            };
            assert_eq!(rows, expected, "--odometry {odometry}");
        }
        // no imu and kinematics: the error names the scenario, no output file
        let mut records_only = s.clone();
        records_only.imu.clear();
        let path = dir.path().join("records.jsonl");
        records_only.save(&path).unwrap();
        let never = out("never.csv");
        let args = [
            "--scenario",
            path.to_str().unwrap(),
            "--output",
            &never,
            "--odometry",
            "inekf",
        ];
        let e = localize(&args).unwrap_err();
        assert!(
            e.contains("records.jsonl") && e.contains("no imu and kinematics"),
            "{e}"
        );
        assert!(!std::path::Path::new(&never).exists());
    }
}

//! `claploc calibrate`: the camera's calibration (range scale, bearing
//! offset, frame latency) estimated from a recording, by the same local
//! node `localize --method clap` and the live clap-local run, printed with
//! its uncertainty and optionally written as a calibration file
//! (`calibration.path`).

use crate::cmd::localize::OdometryArg;
use crate::progress;
use claploc_offline::{ClapLocalizer, RunError, config_for};
use shared_types::calibration_status;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (JSON Lines, format v1).
    #[arg(long)]
    scenario: PathBuf,
    /// Config file (TOML); built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Odometry source.
    #[arg(long, value_enum, default_value = "auto")]
    odometry: OdometryArg,
    /// Write the calibration file here (the format `calibration.path` reads).
    #[arg(long, short = 'o', value_name = "FILE")]
    output: Option<PathBuf>,
    /// Print the result as JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Result<(), String> {
    let mut config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    // the command's purpose is the estimate, whatever calibration.enabled,
    // learn_bearing and learn_tilt say (a node that does not learn the
    // bearing or the tilt still applies the one of its file)
    config.calibration.enabled = true;
    config.calibration.learn_bearing = true;
    config.calibration.learn_tilt = true;
    // the estimate comes from the recording alone, not from a file
    config.calibration.path.clear();
    let s = scenario::Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    let in_scenario = |e: String| format!("{}: {e}", a.scenario.display());
    let choice = a.odometry.choice();
    claploc_offline::choose_source(&s, choice).map_err(in_scenario)?;
    let config = config_for(&config, &s.header);
    let mut localizer =
        ClapLocalizer::new(&config, s.header.initial_pose).map_err(|e| e.to_string())?;
    let pb = progress::bar("calibrate");
    claploc_offline::run_scenario_with(
        &s,
        choice,
        &config.inekf,
        config.localize.output_hz,
        &mut localizer,
        |_| Ok(()),
        |f| pb.set_position((f * 1000.0) as u64),
    )
    .map_err(|e| match e {
        RunError::Odometry(m) => in_scenario(m),
        RunError::Output(e) => e.to_string(),
    })?;
    pb.finish_and_clear();
    let node = localizer.local_node();
    let m = node.calibration_message();
    let learned = [
        calibration_status::SCALE_LEARNED,
        calibration_status::BEARING_LEARNED,
        calibration_status::LATENCY_LEARNED,
        calibration_status::TILT_LEARNED,
    ]
    .map(|bit| m.status & bit != 0);
    if a.json {
        let v = serde_json::json!({
            "range_scale": {"applied": m.applied[0], "std": m.applied_std[0], "learned": learned[0], "batches": m.batches[0]},
            "bearing_offset_rad": {"applied": m.applied[1], "std": m.applied_std[1], "learned": learned[1], "batches": m.batches[1]},
            "latency_s": {"applied": m.applied[2], "std": m.applied_std[2], "learned": learned[2], "batches": m.batches[2]},
            "tilt_per_m": {"applied": m.applied[3], "std": m.applied_std[3], "learned": learned[3], "batches": m.batches[3]},
            "sigma_factor": m.sigma_factor,
            "frames_used": m.frames_used,
        });
        println!("{v}");
    } else {
        for line in lines(&m) {
            println!("{line}");
        }
    }
    if let Some(path) = &a.output {
        node.calibration_file()
            .save(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// The calibration as text lines (also the demo's and the probe's summary).
pub fn lines(m: &shared_types::Calibration) -> [String; 5] {
    // what the data says beside what is applied: they differ while the
    // estimate is not yet significant, and for a bearing not learned
    // (`calibration.learn_bearing` off)
    let learned = |bit: u32, i: usize, unit: f64, digits: usize| {
        if m.status & bit != 0 {
            format!(
                " (data: {:.digits$} +- {:.digits$})",
                m.estimate[i] * unit,
                m.estimate_std[i] * unit
            )
        } else {
            " (not learned: the prior)".to_string()
        }
    };
    let deg = 1f64.to_degrees();
    [
        format!(
            "range scale     {:.4} +- {:.4}{}",
            m.applied[0],
            m.applied_std[0],
            learned(calibration_status::SCALE_LEARNED, 0, 1.0, 4)
        ),
        format!(
            "bearing offset  {:.3} +- {:.3} deg{}",
            m.applied[1].to_degrees(),
            m.applied_std[1].to_degrees(),
            learned(calibration_status::BEARING_LEARNED, 1, deg, 3)
        ),
        format!(
            "frame latency   {:.1} +- {:.1} ms{}",
            m.applied[2] * 1e3,
            m.applied_std[2] * 1e3,
            learned(calibration_status::LATENCY_LEARNED, 2, 1e3, 1)
        ),
        format!(
            "tilt left in    {:.3} +- {:.3} /m{}",
            m.applied[3],
            m.applied_std[3],
            learned(calibration_status::TILT_LEARNED, 3, 1.0, 3)
        ),
        format!(
            "sigma factor    {:.2}; {} frames taught it{}",
            m.sigma_factor,
            m.frames_used,
            if m.status & calibration_status::FROZEN != 0 {
                "; frozen now (pose not confirmed)"
            } else {
                ""
            }
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_shows_the_applied_value_and_what_the_data_says() {
        // the bearing estimated (1 degree) but not applied, the latency not
        // learned at all
        let m = shared_types::Calibration {
            applied: [1.03, 0.0, 0.0, 0.8],
            applied_std: [0.001, 0.035, 0.05, 0.01],
            estimate: [1.03, 1f64.to_radians(), 0.0, 0.8],
            estimate_std: [0.001, 0.2f64.to_radians(), 0.0, 0.01],
            status: calibration_status::SCALE_LEARNED
                | calibration_status::BEARING_LEARNED
                | calibration_status::TILT_LEARNED,
            ..shared_types::Calibration::default()
        };
        let l = lines(&m);
        assert_eq!(
            l[0],
            "range scale     1.0300 +- 0.0010 (data: 1.0300 +- 0.0010)"
        );
        assert_eq!(
            l[1],
            "bearing offset  0.000 +- 2.005 deg (data: 1.000 +- 0.200)"
        );
        assert_eq!(
            l[2],
            "frame latency   0.0 +- 50.0 ms (not learned: the prior)"
        );
        assert_eq!(
            l[3],
            "tilt left in    0.800 +- 0.010 /m (data: 0.800 +- 0.010)"
        );
    }
}

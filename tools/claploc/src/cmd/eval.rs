//! `claploc eval`: score poses against the scenario's truth.

use std::path::PathBuf;

/// Arguments of `claploc eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file with truth records.
    #[arg(long)]
    scenario: PathBuf,
    /// Poses CSV (`t,x,y,theta[,...]`).
    #[arg(long)]
    poses: PathBuf,
    /// Print the metrics as JSON with stable keys instead of a table.
    #[arg(long)]
    json: bool,
    /// Score only from this many seconds after the first truth record
    /// (e.g. after a calibration's first 30 s); truth and poses before are
    /// left out.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    after: f64,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let s = scenario::Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    if s.truth.is_empty() {
        return Err(format!(
            "{}: the scenario has no truth records to score against",
            a.scenario.display()
        ));
    }
    let mut poses = scenario::read_poses(&a.poses).map_err(|e| e.to_string())?;
    if !(a.after.is_finite() && a.after >= 0.0) {
        return Err(format!("--after {}: must be a time >= 0 s", a.after));
    }
    let from = s.truth[0].t + a.after;
    let truth: Vec<_> = s.truth.iter().filter(|p| p.t >= from).copied().collect();
    if truth.is_empty() {
        return Err(format!(
            "--after {}: the scenario's truth ends before that",
            a.after
        ));
    }
    poses.retain(|r| r.t >= from);
    let m = claploc_eval::evaluate(&truth, &poses);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&m).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", m.table());
    }
    Ok(())
}

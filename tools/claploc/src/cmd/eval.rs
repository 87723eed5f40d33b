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
    let poses = scenario::read_poses(&a.poses).map_err(|e| e.to_string())?;
    let m = claploc_eval::evaluate(&s.truth, &poses);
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

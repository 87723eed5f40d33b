//! `claploc demo`: the real-time services as in `claploc run`, plus a
//! simulated robot in this process publishing IMU, kinematics and landmark
//! detections in real time (from the simulator, or a scenario file with
//! `--scenario`) and the truth, for `--duration` seconds.
//!
//! Every run gets a fresh iceoryx2 prefix (two demos never collide), torn
//! down at the end, or the `--prefix` given (refused when something already
//! runs there). Once the services are up, the demo prints how to attach the
//! bundled tools (`claploc probe --prefix P`, `claploc trace record --prefix
//! P ...`). Fusion learns the initial pose from a `SET_POSE`
//! `ResetRequest` sent before the first sample. One line per second shows
//! the pose, its error against the truth, the pose and landmark rates, the
//! latency from the sample that started a pose's chain (its `origin_ns`) to
//! the pose's publication, and the reset count; at the end a summary table
//! (accuracy by `claploc_eval` over the collected poses, latency
//! percentiles, deadline misses and worst cycles from the services'
//! `Health`, restarts, CPU and memory of every service from `/proc`) and an
//! SVG of estimate against truth.
//!
//! One file per step: [`source`] builds the robot (simulator or scenario
//! file), [`session`] starts the services and places the robot, [`live`]
//! plays it and prints the live lines, [`summary`] the final table;
//! [`observe`] holds what is read back, [`feed`] what is published,
//! [`stats`] the latency and usage accounting.

pub(crate) mod feed;
mod live;
mod observe;
mod session;
mod source;
mod stats;
mod summary;

use crate::cmd::attach;
use crate::cmd::run::check_prefix;
use crate::error::CliError;
use claploc_launcher::{config_file, enabled_services, locate_services};
use claploc_runtime::{admin, shutdown};
use rt_config::Config;
use std::path::PathBuf;
use std::time::Duration;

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
    #[arg(
        long = "output",
        short = 'o',
        visible_alias = "svg",
        value_name = "FILE",
        default_value = "demo.svg"
    )]
    svg: PathBuf,
    /// Scenario seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Simulator seed (without --scenario).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// iceoryx2 prefix of the run's services (default: a fresh one, torn
    /// down at the end). The bundled tools attach to the run with it
    /// (`claploc probe --prefix P`); refused when something already runs
    /// there. A given prefix is not torn down, only its dead nodes cleaned
    /// up (other processes may still watch it).
    #[arg(long)]
    prefix: Option<String>,
    /// Also start the live Foxglove view (`claploc view`, supervised like
    /// the services) on the config's `view.address`.
    #[arg(long)]
    view: bool,
    /// IP:PORT of the live view instead of `view.address` (implies --view).
    #[arg(long, value_name = "IP:PORT")]
    view_address: Option<String>,
}

impl Args {
    /// Whether the live view runs too.
    pub(crate) fn view_wanted(&self) -> bool {
        self.view || self.view_address.is_some()
    }
}

/// Runs the command: exit code 2 for bad arguments or input (or a busy
/// `--prefix`), 1 when the run failed.
pub fn run(a: Args) -> Result<(), CliError> {
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        return Err(CliError::Usage(format!(
            "--duration must be within (0, 86400] s (got {})",
            a.duration
        )));
    }
    if !(a.speed.is_finite() && (0.1..=10.0).contains(&a.speed)) {
        return Err(CliError::Usage(format!(
            "--speed must be within [0.1, 10] (got {})",
            a.speed
        )));
    }
    let config = Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    if let Some(addr) = &a.view_address {
        crate::cmd::run::check_view_address(&config, addr)?;
    }
    let source = source::robot_source(&a, &config)?;
    let own_prefix = a.prefix.is_none();
    let prefix = match &a.prefix {
        Some(p) => {
            let p = check_prefix(&config, p.clone())?;
            let alive = attach::live_nodes(&p)?;
            if !alive.is_empty() {
                return Err(CliError::Usage(format!(
                    "--prefix {p}: something already runs there (live nodes: {}); stop it, or attach to it instead (`claploc probe --prefix {p}`)",
                    alive.join(", ")
                )));
            }
            p
        }
        None => fresh_prefix(),
    };
    let names = enabled_services(&config.runtime);
    let bin_dir = locate_services(&names)?;
    // The services read the config from a file: the given one, or the
    // defaults written to a file of this run.
    let temp_dir = std::env::temp_dir().join(format!("claploc-demo-{}", std::process::id()));
    let config_path = config_file(a.config.as_deref(), &config, &temp_dir)?;
    shutdown::install().map_err(|e| e.to_string())?;
    let result = session::demo(&a, &config, source, &prefix, &names, &bin_dir, &config_path)
        .map_err(CliError::Failed);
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

#[cfg(test)]
mod tests {
    use super::*;
    use live::status_text;
    use shared_types::pose_status;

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

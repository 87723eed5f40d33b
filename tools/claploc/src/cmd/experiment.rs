//! `claploc experiment`: the paper's experiments on simulated data, from
//! scenario generation to the report (`robustness`), the particle-count
//! measurement of the fusion stage (`particles`), and CLAP with and without
//! the camera's online calibration (`calibration`).

mod calibration;
mod particles;
mod report;
mod robustness;
mod runner;
mod suite;

use rt_config::Config;
use std::path::{Path, PathBuf};

/// The vision error model of the paper's uniform-noise simulation: the very
/// file `config/sim-uniform.toml`, compiled in.
const SIM_UNIFORM_TOML: &str = include_str!("../../../../config/sim-uniform.toml");
const SIM_UNIFORM_PATH: &str = "config/sim-uniform.toml";
/// The paper's whole simulation (its vision and its odometry error model):
/// `config/sim-paper.toml`, compiled in; the paper's scenarios take its
/// motion noise, particles and output smoothing.
const SIM_PAPER_TOML: &str = include_str!("../../../../config/sim-paper.toml");
const SIM_PAPER_PATH: &str = "config/sim-paper.toml";

/// Arguments of `claploc experiment`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// The paper's tables and figures: accuracy (Table I), divergence (Fig. 11)
    /// and velocity jumps (Fig. 10) against the false-detection ratio,
    /// trajectories (Figs. 7-9), plus a neighbouring field and a kidnap;
    /// every method on simulated scenarios; writes report.md, results.json
    /// and SVG figures.
    Robustness(robustness::Args),
    /// CLAP's accuracy against the particle filter's particle count; names
    /// the smallest count within a tolerance of the largest's.
    Particles(particles::Args),
    /// CLAP with and without the camera's online calibration on the
    /// simulator's camera errors and on an exact camera, with the learned
    /// values against the truth; writes calibration.md and calibration.json.
    Calibration(calibration::Args),
}

/// Where every experiment writes, the config its methods start from and
/// its worker threads.
#[derive(clap::Args, Debug, Clone)]
struct Run {
    /// Directory to write the report into (created when missing).
    #[arg(
        long = "output",
        short = 'o',
        visible_alias = "out",
        value_name = "DIR",
        default_value = "docs/results"
    )]
    out: PathBuf,
    /// Config file (TOML) of the methods; built-in defaults (= config/default.toml) when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    jobs: Option<usize>,
}

impl Run {
    /// The config of `--config`, or the defaults.
    fn config(&self) -> Result<Config, String> {
        Config::load_or_default(self.config.as_deref()).map_err(|e| e.to_string())
    }

    /// The worker threads of `--jobs` (default: the available cores).
    fn threads(&self) -> Result<usize, String> {
        match self.jobs {
            Some(0) => Err("--jobs: must be at least 1".into()),
            Some(n) => Ok(n),
            None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
        }
    }

    /// Creates the output directory (and its parents) when missing.
    fn create_out(&self) -> Result<(), String> {
        std::fs::create_dir_all(&self.out)
            .map_err(|e| format!("cannot create {}: {e}", self.out.display()))
    }
}

/// Options of the robustness and particle experiments.
#[derive(clap::Args, Debug, Clone)]
struct Common {
    #[command(flatten)]
    run: Run,
    /// Config file whose [vision] error model scores the uniform-noise
    /// scenarios; config/sim-uniform.toml (compiled in) when omitted.
    #[arg(long)]
    uniform_config: Option<PathBuf>,
    /// Simulator seed of every scenario.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The configs of the methods: for the paper-real scenarios, for the
/// uniform-noise ones (the same with the vision error model of
/// sim-uniform), and for the paper's own simulation (the uniform one with
/// sim-paper's fusion settings for the paper's odometry errors: the motion
/// noise, the particles and the output smoothing; its intake rate for the
/// paper's 250 Hz frames; and its calibration switch).
struct Configs {
    paper_real: Config,
    uniform: Config,
    paper_sim: Config,
}

impl Common {
    fn configs(&self) -> Result<Configs, String> {
        let base = self.run.config()?;
        let vision = match &self.uniform_config {
            Some(p) => Config::load(p).map_err(|e| e.to_string())?.vision,
            None => {
                Config::from_toml_str(SIM_UNIFORM_TOML, Some(Path::new(SIM_UNIFORM_PATH)))
                    .map_err(|e| e.to_string())?
                    .vision
            }
        };
        let mut uniform = base.clone();
        uniform.vision = vision;
        uniform.validate().map_err(|e| e.to_string())?;
        let paper = Config::from_toml_str(SIM_PAPER_TOML, Some(Path::new(SIM_PAPER_PATH)))
            .map_err(|e| e.to_string())?;
        let mut paper_sim = uniform.clone();
        paper_sim.fusion.noise_trans_per_sqrt_s = paper.fusion.noise_trans_per_sqrt_s;
        paper_sim.fusion.noise_rot_per_sqrt_s = paper.fusion.noise_rot_per_sqrt_s;
        paper_sim.fusion.particles = paper.fusion.particles;
        paper_sim.fusion.smoothing_s = paper.fusion.smoothing_s;
        paper_sim.intake.max_rate_hz = paper.intake.max_rate_hz;
        // an exact simulated camera with uniform errors: nothing to learn
        paper_sim.calibration.enabled = paper.calibration.enabled;
        // ILM's complementary filter moves a share of the way per frame: at
        // the paper's frame rate the same share would be a six times
        // shorter time constant (and ILM follows single frames' wrong
        // associations off the field), so it keeps the share per second
        paper_sim.ilm.fusion_gain = gain_at_rate(
            uniform.ilm.fusion_gain,
            claploc_sim::SimOptions::default().vision_hz,
            suite::PAPER_SIM_VISION_HZ,
        );
        paper_sim.validate().map_err(|e| e.to_string())?;
        Ok(Configs {
            paper_real: base,
            uniform,
            paper_sim,
        })
    }
}

/// The per-frame share `gain` of a filter that moves that share of the way
/// to each measurement at `from_hz`, as the share at `to_hz` with the same
/// time constant: `1 - (1 - gain)^(from_hz / to_hz)`.
fn gain_at_rate(gain: f64, from_hz: f64, to_hz: f64) -> f64 {
    1.0 - (1.0 - gain).powf(from_hz / to_hz)
}

#[cfg(test)]
impl Common {
    /// The options with the built-in defaults (seed 1), for tests.
    fn defaults() -> Self {
        Common {
            run: Run {
                out: PathBuf::from("unused"),
                config: None,
                jobs: None,
            },
            uniform_config: None,
            seed: 1,
        }
    }
}

/// Checks the ratios of a sweep: at least one, sorted, duplicates removed.
fn sweep_ratios(mut ratios: Vec<f64>) -> Result<Vec<f64>, String> {
    if ratios.is_empty() {
        return Err("--ratios: give at least one ratio".into());
    }
    if let Some(r) = ratios
        .iter()
        .find(|r| !(r.is_finite() && (0.0..=5.0).contains(*r)))
    {
        return Err(format!("--ratios: {r} is not within [0, 5]"));
    }
    ratios.sort_by(f64::total_cmp);
    ratios.dedup_by(|a, b| suite::percent(*a) == suite::percent(*b));
    Ok(ratios)
}

/// The command line as typed, for the reports.
fn command_line() -> String {
    let mut args: Vec<String> = std::env::args().collect();
    if let Some(first) = args.first_mut() {
        *first = "claploc".to_string();
    }
    args.join(" ")
}

fn write_file(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    match a.which {
        Which::Robustness(r) => robustness::run(r),
        Which::Particles(p) => particles::run(p),
        Which::Calibration(c) => calibration::run(c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The configs of the experiments with the built-in defaults.
    fn default_configs() -> Configs {
        Common::defaults().configs().unwrap()
    }

    #[test]
    fn the_uniform_config_takes_only_the_vision_model_of_sim_uniform() {
        let c = default_configs();
        assert_eq!(c.paper_real, Config::default());
        assert_ne!(c.uniform.vision, c.paper_real.vision);
        let mut same = c.uniform.clone();
        same.vision = c.paper_real.vision.clone();
        assert_eq!(same, c.paper_real);
    }

    #[test]
    fn a_per_frame_gain_keeps_its_time_constant_at_another_rate() {
        // two frames at 80 Hz move as far as one at 40 Hz
        let g = gain_at_rate(0.5, 40.0, 80.0);
        assert!(((1.0 - g) * (1.0 - g) - 0.5).abs() < 1e-12, "{g}");
        assert!((gain_at_rate(0.3, 40.0, 40.0) - 0.3).abs() < 1e-12);
        let c = default_configs();
        // the paper's simulation runs at 250 Hz: 0.5 per 40 Hz frame
        let g = c.paper_sim.ilm.fusion_gain;
        assert!((g - 0.1051).abs() < 1e-3, "{g}");
        assert_eq!(c.paper_sim.intake.max_rate_hz, suite::PAPER_SIM_VISION_HZ);
    }

    #[test]
    fn ratios_are_checked_sorted_and_deduplicated() {
        assert_eq!(sweep_ratios(vec![1.2, 0.0, 1.2]).unwrap(), vec![0.0, 1.2]);
        assert!(sweep_ratios(vec![]).is_err());
        assert!(sweep_ratios(vec![f64::NAN]).is_err());
        assert!(sweep_ratios(vec![-0.1]).is_err());
    }
}

//! `claploc experiment particles`: CLAP's accuracy against the particle
//! filter's particle count (`fusion.particles`) on a simulated suite, and
//! the smallest count whose accuracy stays within a tolerance of the
//! largest count's.

use super::runner;
use super::suite::{Kind, Noise, PAPER_TRAJECTORIES, Spec};
use super::{Common, command_line, sweep_ratios, write_file};
use crate::methods::Method;
use crate::progress;
use std::fmt::Write as _;

/// Arguments of `claploc experiment particles`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// Particle counts to compare, comma separated (the largest is the reference).
    #[arg(long, value_delimiter = ',', default_values_t = [50usize, 100, 200, 300, 500, 1000, 10000])]
    counts: Vec<usize>,
    /// Scenario length, s.
    #[arg(long, default_value_t = 120.0)]
    duration: f64,
    /// False-detection ratios, comma separated (each on trajectories c, x, zigzag).
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 1.2])]
    ratios: Vec<f64>,
    /// Runs per count and scenario, with fusion seeds 1..=N (averaged).
    #[arg(long, default_value_t = 1)]
    fusion_seeds: u64,
    /// Accuracy tolerance against the reference count, %.
    #[arg(long, default_value_t = 5.0)]
    tolerance_pct: f64,
}

/// CLAP's accuracy with one particle count, averaged over the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct CountScore {
    /// Particles.
    pub particles: usize,
    /// Mean position MAE over the runs, m.
    pub pos_mae_m: f64,
    /// Mean heading MAE over the runs, deg.
    pub heading_mae_deg: f64,
    /// Mean divergence over the runs, %.
    pub divergence_pct: f64,
    /// Runs averaged.
    pub runs: usize,
}

/// The measurement: scores per count (ascending) and the choice.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// One score per count, ascending in particles.
    pub scores: Vec<CountScore>,
    /// The reference (largest) count's index in `scores`.
    pub reference: usize,
    /// Tolerance, share (0.05 for 5 %).
    pub tolerance: f64,
}

impl Sweep {
    /// Whether `s` is within the tolerance of the reference in both
    /// position and heading MAE (being better counts as within).
    pub fn within(&self, s: &CountScore) -> bool {
        let r = &self.scores[self.reference];
        s.pos_mae_m <= r.pos_mae_m * (1.0 + self.tolerance)
            && s.heading_mae_deg <= r.heading_mae_deg * (1.0 + self.tolerance)
    }

    /// The smallest count from which on every larger count is within the
    /// tolerance too (a count that is within by luck while a larger one is
    /// not does not qualify).
    pub fn chosen(&self) -> usize {
        let mut chosen = self.scores[self.reference].particles;
        for s in self.scores.iter().rev() {
            if self.within(s) {
                chosen = s.particles;
            } else {
                break;
            }
        }
        chosen
    }
}

/// Averages run scores `(particles, pos MAE, heading MAE, divergence)` per count.
pub fn aggregate(runs: &[(usize, f64, f64, f64)], tolerance: f64) -> Option<Sweep> {
    let mut counts: Vec<usize> = runs.iter().map(|r| r.0).collect();
    counts.sort_unstable();
    counts.dedup();
    let scores: Vec<CountScore> = counts
        .iter()
        .map(|&n| {
            let mine: Vec<_> = runs.iter().filter(|r| r.0 == n).collect();
            let k = mine.len() as f64;
            CountScore {
                particles: n,
                pos_mae_m: mine.iter().map(|r| r.1).sum::<f64>() / k,
                heading_mae_deg: mine.iter().map(|r| r.2).sum::<f64>() / k,
                divergence_pct: mine.iter().map(|r| r.3).sum::<f64>() / k,
                runs: mine.len(),
            }
        })
        .collect();
    let reference = scores.len().checked_sub(1)?;
    Some(Sweep {
        scores,
        reference,
        tolerance,
    })
}

/// The Markdown table of the measurement.
pub fn table(sweep: &Sweep) -> String {
    let r = &sweep.scores[sweep.reference];
    let mut s = format!(
        "| particles | position MAE (m) | heading MAE (deg) | divergence (%) | position vs {0} | heading vs {0} | within {1} % |\n\
         |---:|---:|---:|---:|---:|---:|:-:|\n",
        r.particles,
        super::report::num(100.0 * sweep.tolerance, 0)
    );
    for c in &sweep.scores {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.3} | {:.2} | {:+.1} % | {:+.1} % | {} |",
            c.particles,
            c.pos_mae_m,
            c.heading_mae_deg,
            c.divergence_pct,
            100.0 * (c.pos_mae_m / r.pos_mae_m - 1.0),
            100.0 * (c.heading_mae_deg / r.heading_mae_deg - 1.0),
            if sweep.within(c) { "yes" } else { "no" }
        );
    }
    s
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let started = std::time::Instant::now();
    if a.counts.is_empty() || a.counts.contains(&0) {
        return Err("--counts: give particle counts of at least 1".into());
    }
    if !(a.tolerance_pct.is_finite() && a.tolerance_pct >= 0.0) {
        return Err(format!(
            "--tolerance-pct: must be >= 0, got {}",
            a.tolerance_pct
        ));
    }
    if a.fusion_seeds == 0 {
        return Err("--fusion-seeds: must be at least 1".into());
    }
    let ratios = sweep_ratios(a.ratios)?;
    let configs = a.common.configs()?;
    if !configs.paper_real.localize.particle_filter {
        return Err(
            "the config turns the particle filter off (localize.particle_filter = false): \
                    the particle count has no effect"
                .into(),
        );
    }
    let threads = a.common.threads()?;
    a.common.create_out()?;
    let specs: Vec<Spec> = PAPER_TRAJECTORIES
        .iter()
        .flat_map(|&t| {
            ratios.iter().map(move |&r| Spec {
                kind: Kind::Sweep,
                trajectory: t,
                noise: Noise::PaperReal,
                outlier_ratio: r,
                duration: a.duration,
                seed: a.common.seed,
                plot: false,
            })
        })
        .collect();
    let scenarios = runner::parallel_map(&specs, threads, |sp| {
        let s =
            claploc_sim::generate(&sp.sim_options()).map_err(|e| format!("{}: {e}", sp.id()))?;
        let odometry = runner::record_odometry(&s).map_err(|e| format!("{}: {e}", sp.id()))?;
        Ok((s, odometry))
    })?;
    // the largest counts first, so that the slowest jobs do not come last
    let mut jobs: Vec<(usize, u64, usize)> = Vec::new();
    for &n in &a.counts {
        for seed in 1..=a.fusion_seeds {
            for i in 0..specs.len() {
                jobs.push((n, seed, i));
            }
        }
    }
    jobs.sort_by(|x, y| y.0.cmp(&x.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let pb = progress::bar("experiment particles");
    pb.set_length(jobs.len() as u64);
    let runs = runner::parallel_map(&jobs, threads, |&(n, seed, i)| {
        let mut config = configs.paper_real.clone();
        config.fusion.particles = n;
        config.fusion.seed = seed;
        let (s, odometry) = &scenarios[i];
        let r = runner::run_method(Method::Clap, &config, s, odometry, false)
            .map_err(|e| format!("{} with {n} particles: {e}", specs[i].id()))?;
        pb.inc(1);
        let m = r.metrics;
        Ok((n, m.pos_mae_m, m.heading_mae_deg, m.divergence_pct))
    })?;
    pb.finish_and_clear();
    let sweep = aggregate(&runs, a.tolerance_pct / 100.0)
        .ok_or_else(|| "no runs to aggregate".to_string())?;
    let default = rt_config::Config::default().fusion.particles;
    let scenario_list: Vec<String> = specs.iter().map(Spec::id).collect();
    let mut md = format!(
        "# Particle count of the fusion stage\n\nMade by `{}`. CLAP (the config's values, \
         `fusion.particles` overridden, fusion seeds 1..={}) on {} simulated scenarios of {} s \
         ({}); MAE averaged over the runs.\n\n",
        command_line(),
        a.fusion_seeds,
        specs.len(),
        a.duration,
        scenario_list.join(", ")
    );
    md.push_str(&table(&sweep));
    let chosen = sweep.chosen();
    let _ = writeln!(
        md,
        "\nSmallest count within {} % of {} particles (and every larger count too): **{chosen}**. \
         Built-in default (`fusion.particles`): {default}.",
        a.tolerance_pct, sweep.scores[sweep.reference].particles
    );
    write_file(&a.common.out.join("particles.md"), &md)?;
    let json = serde_json::json!({
        "command": command_line(),
        "duration_s": a.duration,
        "ratios": ratios,
        "fusion_seeds": a.fusion_seeds,
        "scenarios": scenario_list,
        "tolerance_pct": a.tolerance_pct,
        "scores": sweep.scores.iter().map(|c| serde_json::json!({
            "particles": c.particles,
            "pos_mae_m": c.pos_mae_m,
            "heading_mae_deg": c.heading_mae_deg,
            "divergence_pct": c.divergence_pct,
            "runs": c.runs,
        })).collect::<Vec<_>>(),
        "chosen": chosen,
        "default": default,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| format!("particles.json: {e}"))?;
    write_file(&a.common.out.join("particles.json"), &(text + "\n"))?;
    print!("{}", table(&sweep));
    println!(
        "\nsmallest count within {} %: {chosen} (default {default}); wrote {} in {:.1} s",
        a.tolerance_pct,
        a.common.out.join("particles.md").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choice_is_the_smallest_count_from_which_on_all_are_within() {
        let runs = vec![
            (50, 0.060, 1.00, 0.0),
            (100, 0.0400, 0.80, 0.0), // within by luck
            (200, 0.0450, 0.90, 0.0), // heading 12 % worse: not within
            (300, 0.0415, 0.81, 0.0),
            (300, 0.0405, 0.83, 0.0), // two seeds: mean 0.041, 0.82
            (1000, 0.0400, 0.80, 0.0),
        ];
        let s = aggregate(&runs, 0.05).unwrap();
        assert_eq!(s.scores.len(), 5);
        assert_eq!(s.scores[3].runs, 2);
        assert!((s.scores[3].pos_mae_m - 0.041).abs() < 1e-12);
        assert!(s.within(&s.scores[1]) && !s.within(&s.scores[2]));
        assert_eq!(s.chosen(), 300);
        let t = table(&s);
        assert!(t.contains("| 300 | 0.0410 | 0.820 |"), "{t}");
        assert!(
            t.contains("| 200 | 0.0450 | 0.900 | 0.00 | +12.5 % | +12.5 % | no |"),
            "{t}"
        );
        assert!(aggregate(&[], 0.05).is_none());
    }
}

#[cfg(test)]
mod run_tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn a_tiny_sweep_writes_its_table_and_choice() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        let a = Cli::try_parse_from([
            "particles",
            "--out",
            out,
            "--duration",
            "8",
            "--ratios",
            "0",
            "--counts",
            "200,20",
        ])
        .unwrap()
        .args;
        run(a).unwrap();
        let md = std::fs::read_to_string(dir.path().join("particles.md")).unwrap();
        assert!(md.contains("| particles | position MAE (m) |"), "{md}");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("particles.json")).unwrap(),
        )
        .unwrap();
        let scores = json["scores"].as_array().unwrap();
        assert_eq!(scores.len(), 2);
        assert_eq!(scores[0]["particles"], 20);
        assert_eq!(scores[0]["runs"], 3);
        let chosen = json["chosen"].as_u64().unwrap();
        assert!(chosen == 20 || chosen == 200);
    }
}

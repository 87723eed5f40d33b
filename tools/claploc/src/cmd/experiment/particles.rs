//! `claploc experiment particles`: CLAP's accuracy against the particle
//! filter's particle count (`fusion.particles`) on a simulated suite, and
//! the smallest count whose accuracy stays within a tolerance of the
//! largest count's.

use super::runner;
use super::suite::{self, Kind, Noise, PAPER_TRAJECTORIES, Spec};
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

/// One run's scores.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunScore {
    /// Particles.
    pub particles: usize,
    /// The scenario's false-detection ratio, % (the group it is averaged in).
    pub ratio_pct: i64,
    /// Position MAE, m.
    pub pos_mae_m: f64,
    /// Heading MAE, deg.
    pub heading_mae_deg: f64,
    /// Divergence, %.
    pub divergence_pct: f64,
}

/// CLAP's accuracy with one particle count on the scenarios of one
/// false-detection ratio, averaged over trajectories and fusion seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupScore {
    /// False-detection ratio, %.
    pub ratio_pct: i64,
    /// Mean position MAE, m.
    pub pos_mae_m: f64,
    /// Mean heading MAE, deg.
    pub heading_mae_deg: f64,
    /// Mean divergence, %.
    pub divergence_pct: f64,
    /// Runs averaged.
    pub runs: usize,
}

/// CLAP's accuracy with one particle count, per ratio (ascending).
#[derive(Debug, Clone, PartialEq)]
pub struct CountScore {
    /// Particles.
    pub particles: usize,
    /// One score per ratio, ascending.
    pub groups: Vec<GroupScore>,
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
    /// The largest relative excess of `s` over the reference, over every
    /// ratio group and both position and heading MAE (negative: better).
    pub fn excess(&self, s: &CountScore) -> f64 {
        let r = &self.scores[self.reference];
        s.groups
            .iter()
            .zip(&r.groups)
            .flat_map(|(g, rg)| {
                [
                    g.pos_mae_m / rg.pos_mae_m - 1.0,
                    g.heading_mae_deg / rg.heading_mae_deg - 1.0,
                ]
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `s` is within the tolerance of the reference in position
    /// and heading MAE on every ratio group (being better counts as within;
    /// a group average alone would let the common-mode error of the
    /// outlier runs hide the clean runs' loss).
    pub fn within(&self, s: &CountScore) -> bool {
        self.excess(s) <= self.tolerance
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

/// Averages run scores per count and ratio. `None` without runs, or when
/// some count lacks a ratio that another has.
pub fn aggregate(runs: &[RunScore], tolerance: f64) -> Option<Sweep> {
    let mut counts: Vec<usize> = runs.iter().map(|r| r.particles).collect();
    counts.sort_unstable();
    counts.dedup();
    let mut ratios: Vec<i64> = runs.iter().map(|r| r.ratio_pct).collect();
    ratios.sort_unstable();
    ratios.dedup();
    let mut scores = Vec::with_capacity(counts.len());
    for &n in &counts {
        let mut groups = Vec::with_capacity(ratios.len());
        for &r in &ratios {
            let mine: Vec<&RunScore> = runs
                .iter()
                .filter(|x| x.particles == n && x.ratio_pct == r)
                .collect();
            if mine.is_empty() {
                return None;
            }
            let k = mine.len() as f64;
            let mean = |f: fn(&RunScore) -> f64| mine.iter().map(|x| f(x)).sum::<f64>() / k;
            groups.push(GroupScore {
                ratio_pct: r,
                pos_mae_m: mean(|x| x.pos_mae_m),
                heading_mae_deg: mean(|x| x.heading_mae_deg),
                divergence_pct: mean(|x| x.divergence_pct),
                runs: mine.len(),
            });
        }
        scores.push(CountScore {
            particles: n,
            groups,
        });
    }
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
    let mut s = String::from("| particles |");
    let mut rule = String::from("|---:|");
    for g in &r.groups {
        let _ = write!(
            s,
            " position MAE at {0} % (m) | heading MAE at {0} % (deg) | divergence at {0} % |",
            g.ratio_pct
        );
        rule.push_str("---:|---:|---:|");
    }
    let _ = writeln!(
        s,
        " worst vs {} | within {} % |",
        r.particles,
        super::report::num(100.0 * sweep.tolerance, 0)
    );
    rule.push_str("---:|:-:|\n");
    s.push_str(&rule);
    for c in &sweep.scores {
        let _ = write!(s, "| {} |", c.particles);
        for g in &c.groups {
            let _ = write!(
                s,
                " {:.4} | {:.3} | {:.2} % |",
                g.pos_mae_m, g.heading_mae_deg, g.divergence_pct
            );
        }
        let _ = writeln!(
            s,
            " {:+.1} % | {} |",
            100.0 * sweep.excess(c),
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
    let mut configs = a.common.configs()?;
    if !configs.paper_real.localize.particle_filter {
        return Err(
            "the config turns the particle filter off (localize.particle_filter = false): \
                    the particle count has no effect"
                .into(),
        );
    }
    let threads = a.common.run.threads()?;
    a.common.run.create_out()?;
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
    // as in the robustness experiment: CLAP sees every appended false detection
    let localizer_cap = super::robustness::raise_landmark_cap(&mut configs, &specs);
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
        Ok(RunScore {
            particles: n,
            ratio_pct: suite::percent(specs[i].outlier_ratio),
            pos_mae_m: m.pos_mae_m,
            heading_mae_deg: m.heading_mae_deg,
            divergence_pct: m.divergence_pct,
        })
    })?;
    pb.finish_and_clear();
    let sweep = aggregate(&runs, a.tolerance_pct / 100.0)
        .ok_or_else(|| "no runs to aggregate".to_string())?;
    let default = rt_config::Config::default().fusion.particles;
    let scenario_list: Vec<String> = specs.iter().map(Spec::id).collect();
    let mut md = format!(
        "# Particle count of the fusion stage\n\nMade by `{}`. CLAP (the config's values, \
         `fusion.particles` overridden, fusion seeds 1..={}, `clap.max_landmarks` raised to {} \
         so that it sees every appended false detection) on {} simulated scenarios of {} s \
         ({}); MAE averaged over the runs.\n\n",
        command_line(),
        a.fusion_seeds,
        localizer_cap,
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
    write_file(&a.common.run.out.join("particles.md"), &md)?;
    let json = serde_json::json!({
        "command": command_line(),
        "duration_s": a.duration,
        "ratios": ratios,
        "fusion_seeds": a.fusion_seeds,
        "scenarios": scenario_list,
        "tolerance_pct": a.tolerance_pct,
        "scores": sweep.scores.iter().map(|c| serde_json::json!({
            "particles": c.particles,
            "worst_excess": sweep.excess(c),
            "within": sweep.within(c),
            "by_ratio": c.groups.iter().map(|g| serde_json::json!({
                "ratio_pct": g.ratio_pct,
                "pos_mae_m": g.pos_mae_m,
                "heading_mae_deg": g.heading_mae_deg,
                "divergence_pct": g.divergence_pct,
                "runs": g.runs,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "chosen": chosen,
        "default": default,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| format!("particles.json: {e}"))?;
    write_file(&a.common.run.out.join("particles.json"), &(text + "\n"))?;
    print!("{}", table(&sweep));
    println!(
        "\nsmallest count within {} %: {chosen} (default {default}); wrote {} in {:.1} s",
        a.tolerance_pct,
        a.common.run.out.join("particles.md").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_choice_is_the_smallest_count_from_which_on_all_are_within() {
        let run = |particles, ratio_pct, pos, head| RunScore {
            particles,
            ratio_pct,
            pos_mae_m: pos,
            heading_mae_deg: head,
            divergence_pct: 0.0,
        };
        let runs = vec![
            run(50, 0, 0.060, 1.00),
            run(50, 120, 0.060, 1.00),
            run(100, 0, 0.0400, 0.80), // within by luck
            run(100, 120, 0.0400, 0.80),
            run(200, 0, 0.0400, 0.90), // heading 12.5 % worse on clean data
            run(200, 120, 0.0400, 0.70),
            run(300, 0, 0.0415, 0.81),
            run(300, 0, 0.0405, 0.83), // two seeds: mean 0.041, 0.82
            run(300, 120, 0.0400, 0.80),
            run(1000, 0, 0.0400, 0.80),
            run(1000, 120, 0.0400, 0.80),
        ];
        let s = aggregate(&runs, 0.05).unwrap();
        assert_eq!(s.scores.len(), 5);
        assert_eq!(s.scores[3].groups[0].runs, 2);
        assert!((s.scores[3].groups[0].pos_mae_m - 0.041).abs() < 1e-12);
        assert!(s.within(&s.scores[1]));
        // the average over both groups (0.8 deg) would hide it
        assert!(!s.within(&s.scores[2]));
        assert!((s.excess(&s.scores[2]) - 0.125).abs() < 1e-12);
        assert_eq!(s.chosen(), 300);
        let t = table(&s);
        assert!(
            t.starts_with("| particles | position MAE at 0 % (m) |"),
            "{t}"
        );
        assert!(
            t.contains(
                "| 300 | 0.0410 | 0.820 | 0.00 % | 0.0400 | 0.800 | 0.00 % | +2.5 % | yes |"
            ),
            "{t}"
        );
        assert!(t.contains("| +12.5 % | no |"), "{t}");
        assert!(aggregate(&[], 0.05).is_none());
        // a count without one of the ratios cannot be compared
        assert!(aggregate(&runs[..3], 0.05).is_none());
    }
}

#[cfg(test)]
mod run_tests {
    use super::*;
    use crate::cmd::parse_args;

    #[test]
    fn a_tiny_sweep_writes_its_table_and_choice() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap();
        let a = parse_args::<Args>(&[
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
        .unwrap();
        run(a).unwrap();
        let md = std::fs::read_to_string(dir.path().join("particles.md")).unwrap();
        assert!(
            md.contains("| particles | position MAE at 0 % (m) |"),
            "{md}"
        );
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("particles.json")).unwrap(),
        )
        .unwrap();
        let scores = json["scores"].as_array().unwrap();
        assert_eq!(scores.len(), 2);
        assert_eq!(scores[0]["particles"], 20);
        assert_eq!(scores[0]["by_ratio"][0]["runs"], 3);
        let chosen = json["chosen"].as_u64().unwrap();
        assert!(chosen == 20 || chosen == 200);
    }
}

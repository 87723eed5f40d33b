//! `claploc experiment robustness`: every method on the simulated suite,
//! evaluated, written as report.md, results.json and SVG figures.

use super::report::{self, Context, Outcome, figures};
use super::runner::{self, TRACK_PERIOD_S};
use super::suite::{self, Kind, Noise, PAPER_RATIOS, PAPER_TRAJECTORIES};
use super::{Common, command_line, sweep_ratios, write_file};
use crate::methods::Method;
use crate::progress;
use scenario::PoseRow;
use std::path::Path;

/// Scenario length of the full run, s (the paper's runs took 272-363 s).
pub const FULL_DURATION_S: f64 = 300.0;
/// Scenario length with `--quick`, s.
pub const QUICK_DURATION_S: f64 = 60.0;

/// Arguments of `claploc experiment robustness`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// 60 s scenarios instead of 300 s.
    #[arg(long)]
    quick: bool,
    /// Scenario length, s (overrides the 300 s, and --quick's 60 s).
    #[arg(long)]
    duration: Option<f64>,
    /// False-detection ratios of the sweep, comma separated (the extras run at the highest).
    #[arg(long, value_delimiter = ',', default_values_t = PAPER_RATIOS)]
    ratios: Vec<f64>,
    /// Also write every generated scenario to OUT/scenarios/ID.jsonl.
    #[arg(long)]
    keep_scenarios: bool,
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let started = std::time::Instant::now();
    let duration = a.duration.unwrap_or(if a.quick {
        QUICK_DURATION_S
    } else {
        FULL_DURATION_S
    });
    let ratios = sweep_ratios(a.ratios)?;
    let mut configs = a.common.configs()?;
    let threads = a.common.run.threads()?;
    let out = &a.common.run.out;
    a.common.run.create_out()?;
    let scenario_dir = out.join("scenarios");
    if a.keep_scenarios {
        std::fs::create_dir_all(&scenario_dir)
            .map_err(|e| format!("cannot create {}: {e}", scenario_dir.display()))?;
    }
    let specs = suite::robustness(duration, &ratios, a.common.seed);
    let localizer_cap = raise_landmark_cap(&mut configs, &specs);
    let pb = progress::bar("experiment robustness");
    pb.set_length((specs.len() * Method::ALL.len()) as u64);
    let outcomes = runner::parallel_map(&specs, threads, |spec| {
        let id = spec.id();
        let s = claploc_sim::generate(&spec.sim_options()).map_err(|e| format!("{id}: {e}"))?;
        if a.keep_scenarios {
            let p = scenario_dir.join(format!("{id}.jsonl"));
            s.save(&p)
                .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
        let odometry = runner::record_odometry(&s).map_err(|e| format!("{id}: {e}"))?;
        let config = match spec.noise {
            _ if spec.kind == Kind::PaperSim => &configs.paper_sim,
            Noise::PaperReal => &configs.paper_real,
            Noise::Uniform => &configs.uniform,
        };
        let mut runs = Vec::with_capacity(Method::ALL.len());
        for m in Method::ALL {
            runs.push(
                runner::run_method(m, config, &s, &odometry, spec.plot)
                    .map_err(|e| format!("{id}: {e}"))?,
            );
            pb.inc(1);
        }
        let truth = spec.plot.then(|| {
            let rows: Vec<PoseRow> = s
                .truth
                .iter()
                .map(|p| PoseRow {
                    t: p.t,
                    pose: p.pose,
                    localized: true,
                })
                .collect();
            runner::thin(&rows, TRACK_PERIOD_S)
        });
        Ok(Outcome {
            spec: spec.clone(),
            field: s.header.field,
            minutes: runner::truth_minutes(&s),
            runs,
            truth,
        })
    })?;
    pb.finish_and_clear();
    let ctx = Context {
        command: command_line(),
        duration_s: duration,
        ratios,
        seed: a.common.seed,
        localizer_cap,
        odometry_scale_error: odometry_scale_error(&specs)?,
    };
    write_outputs(out, &ctx, &outcomes)?;
    println!("Position MAE ± std (m), 0 % false detections:\n");
    print!("{}", report::accuracy_table(&outcomes, false));
    println!("\nHeading MAE ± std (deg), 0 % false detections:\n");
    print!("{}", report::accuracy_table(&outcomes, true));
    let failed: Vec<report::Check> = report::checks(&outcomes)
        .into_iter()
        .filter(|c| !c.pass)
        .collect();
    println!(
        "\n{} of the issue's targets not met{}",
        failed.len(),
        if failed.is_empty() { "." } else { ":" }
    );
    for c in &failed {
        println!("  {}: {}", c.target, c.measured);
    }
    println!(
        "\nwrote {} ({} scenarios x {} methods in {:.1} s on {threads} threads)",
        out.join("report.md").display(),
        outcomes.len(),
        Method::ALL.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Raises every method's `clap.max_landmarks` so that it holds the largest
/// frame of the suite: the paper appends the false detections to the
/// observations after the detector's cap of 7, so a localizer that cut the
/// frame back to 7 would not run the paper's test (real detections pushed
/// out, the ratio lowered). Frames without false detections have at most the
/// simulator's 7, so this changes nothing at 0 %. Returns the cap used.
pub(super) fn raise_landmark_cap(configs: &mut super::Configs, specs: &[suite::Spec]) -> usize {
    let frame = specs
        .iter()
        .map(|s| s.sim_options().max_frame_detections())
        .max()
        .unwrap_or(0);
    for c in [
        &mut configs.paper_real,
        &mut configs.uniform,
        &mut configs.paper_sim,
    ] {
        c.clap.max_landmarks = c.clap.max_landmarks.max(frame);
    }
    configs.paper_real.clap.max_landmarks
}

/// The odometry scale error of the suite's scenarios (one seed: one draw).
fn odometry_scale_error(specs: &[suite::Spec]) -> Result<f64, String> {
    match specs.first() {
        Some(s) => claploc_sim::Simulator::new(s.sim_options())
            .map(|sim| sim.odometry_scale_error())
            .map_err(|e| e.to_string()),
        None => Ok(0.0),
    }
}

/// Writes report.md, results.json and the figures into `out`.
pub fn write_outputs(out: &Path, ctx: &Context, outcomes: &[Outcome]) -> Result<(), String> {
    let svg = |name: &str, text: Result<String, claploc_plot::PlotError>| {
        let text = text.map_err(|e| format!("{name}: {e}"))?;
        claploc_plot::write_svg(&out.join(name), &text).map_err(|e| e.to_string())
    };
    for t in PAPER_TRAJECTORIES {
        svg(
            &figures::divergence(t),
            claploc_plot::line_chart(
                &format!("Divergence, trajectory {}", t.name()),
                "false detections per real detection (%)",
                "poses diverged (%)",
                &report::ratio_series(outcomes, t, report::divergence),
            ),
        )?;
        svg(
            &figures::jumps(t),
            claploc_plot::line_chart(
                &format!("Velocity jumps, trajectory {}", t.name()),
                "false detections per real detection (%)",
                "jumps per minute (> 16 m/s and > 4 rad/s)",
                &report::ratio_series(outcomes, t, report::jumps),
            ),
        )?;
    }
    for o in outcomes.iter().filter(|o| o.spec.plot) {
        let Some(truth) = &o.truth else { continue };
        for methods in figures::plotted(&o.spec) {
            let tracks: Vec<(&str, &[scenario::TimedPose])> = methods
                .iter()
                .filter_map(|&m| {
                    let r = o.runs.iter().find(|r| r.method == m)?;
                    Some((m.name(), r.track.as_deref()?))
                })
                .collect();
            let names: Vec<&str> = tracks.iter().map(|(n, _)| *n).collect();
            svg(
                &figures::trajectory(&o.spec, methods[0]),
                claploc_plot::estimate_vs_truth(
                    &o.field,
                    &format!("{}: {} against truth", o.spec.title(), names.join(", ")),
                    truth,
                    &tracks,
                ),
            )?;
        }
    }
    write_file(&out.join("report.md"), &report::markdown(ctx, outcomes))?;
    let json = serde_json::to_string_pretty(&report::json(ctx, outcomes))
        .map_err(|e| format!("results.json: {e}"))?;
    write_file(&out.join("results.json"), &(json + "\n"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::parse_args;

    #[test]
    fn a_tiny_run_writes_the_report_the_figures_and_parsable_json() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("results");
        let out_s = out.to_str().unwrap();
        let a = parse_args::<Args>(&[
            "robustness",
            "--out",
            out_s,
            "--duration",
            "10",
            "--ratios",
            "1.2,0",
            "--keep-scenarios",
            "--jobs",
            "2",
        ])
        .unwrap();
        run(a).unwrap();
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(md.contains("## Accuracy without false detections (Table I layout)"));
        assert!(md.contains("| method | 0 % | 120 % |"));
        for t in ["c", "x", "zigzag"] {
            for name in [
                format!("divergence-{t}.svg"),
                format!("jumps-{t}.svg"),
                format!("trajectory-{t}-paper-real-120-clap.svg"),
                format!("trajectory-{t}-paper-real-120-amcl.svg"),
            ] {
                assert!(md.contains(&format!("({name})")), "report links {name}");
                let svg = std::fs::read_to_string(out.join(&name)).unwrap();
                assert!(svg.starts_with("<svg") && svg.contains("</svg>"), "{name}");
            }
        }
        assert!(out.join("trajectory-box-uniform-0-clap.svg").exists());
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap())
                .unwrap();
        let scenarios = json["scenarios"].as_array().unwrap();
        // 3 trajectories x 2 ratios, the paper's simulation, 3 neighbour
        // fields, 2 kidnaps; real odometry: 4 trajectories x 2 ratios, a kidnap
        assert_eq!(scenarios.len(), 21);
        for s in scenarios {
            for m in ["odometry", "amcl", "ilm", "ilm-ransac", "clap"] {
                let mae = s["methods"][m]["pos_mae_m"].as_f64();
                assert!(mae.is_some_and(|x| x >= 0.0), "{} {m}", s["id"]);
            }
        }
        let kidnap = scenarios
            .iter()
            .find(|s| s["id"] == "kidnap-same-half-0")
            .unwrap();
        assert_eq!(kidnap["methods"]["clap"]["kidnaps"], 1);
        assert!(out.join("scenarios/kidnap-same-half-0.jsonl").exists());
        assert!(json["checks"].as_array().is_some_and(|c| !c.is_empty()));
        // the methods see every appended false detection
        assert!(md.contains("`clap.max_landmarks` raised to 16"), "{md}");
        let s = scenario::Scenario::load(&out.join("scenarios/x-paper-real-120.jsonl")).unwrap();
        let most = s.landmarks.iter().map(|f| f.observations.len()).max();
        assert!(most.is_some_and(|n| n > 7 && n <= 16), "{most:?}");
    }

    #[test]
    fn the_methods_cap_holds_the_largest_frame_of_the_suite() {
        let mut configs = Common::defaults().configs().unwrap();
        let specs = suite::robustness(10.0, &[0.0, 1.2], 1);
        // 7 real detections, ceil(1.2 x 7) = 9 false ones
        assert_eq!(raise_landmark_cap(&mut configs, &specs), 16);
        assert_eq!(configs.uniform.clap.max_landmarks, 16);
        let mut configs = Common::defaults().configs().unwrap();
        let clean = suite::robustness(10.0, &[0.0], 1);
        assert_eq!(
            raise_landmark_cap(&mut configs, &clean),
            7,
            "unchanged at 0 %"
        );
    }
}

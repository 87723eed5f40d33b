//! The robustness experiment's report: Markdown tables in the paper's
//! layouts, the chart series, the checks against the targets, and
//! the JSON with every metric. Pure functions of the outcomes.

mod checks;
mod tables;
#[cfg(test)]
mod tests;

pub use checks::{Check, checks};
pub use tables::{accuracy_table, divergence, jumps, num, ratio_series};
use tables::{checks_table, extras_table, jumps_any, ratio_table};

use super::runner::MethodRun;
use super::suite::{Kind, PAPER_TRAJECTORIES, Spec, percent};
use crate::methods::Method;
use claploc_eval::Metrics;
use claploc_sim::TrajectoryKind;
use scenario::TimedPose;
use std::fmt::Write as _;

/// The baselines CLAP is compared with (the paper's Table I and Figs. 10-11).
pub const BASELINES: [Method; 3] = [Method::Amcl, Method::Ilm, Method::IlmRansac];

/// The methods drawn in the charts and trajectory plots (odometry is not
/// affected by false detections and would be a flat line).
pub const CHARTED: [Method; 4] = [Method::Amcl, Method::Ilm, Method::IlmRansac, Method::Clap];

/// Everything one scenario produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The scenario.
    pub spec: Spec,
    /// Its field.
    pub field: rt_config::FieldDimensions,
    /// Minutes of truth (for rates per minute).
    pub minutes: f64,
    /// One run per method, in [`Method::ALL`] order.
    pub runs: Vec<MethodRun>,
    /// The truth thinned like the tracks, when the spec asks for plots.
    pub truth: Option<Vec<TimedPose>>,
}

impl Outcome {
    /// The scores of `method`, if it ran.
    pub fn metrics(&self, method: Method) -> Option<&Metrics> {
        self.runs
            .iter()
            .find(|r| r.method == method)
            .map(|r| &r.metrics)
    }

    /// Velocity jumps per minute of `method` by the paper's definition
    /// (more than 16 m/s and more than 4 rad/s at once).
    pub fn jumps_per_min(&self, method: Method) -> f64 {
        self.per_min(self.metrics(method).map(|m| m.jumps_both))
    }

    /// Velocity jumps per minute of `method`, either speed over its limit.
    pub fn jumps_any_per_min(&self, method: Method) -> f64 {
        self.per_min(self.metrics(method).map(|m| m.jumps_any))
    }

    fn per_min(&self, n: Option<usize>) -> f64 {
        match n {
            Some(n) if self.minutes > 0.0 => n as f64 / self.minutes,
            _ => f64::NAN,
        }
    }
}

/// How the report was made (printed at its top).
#[derive(Debug, Clone, PartialEq)]
pub struct Context {
    /// The command line that made it.
    pub command: String,
    /// Scenario length, s.
    pub duration_s: f64,
    /// The sweep's outlier ratios.
    pub ratios: Vec<f64>,
    /// Simulator seed.
    pub seed: u64,
    /// The methods' `clap.max_landmarks` (raised to the largest frame).
    pub localizer_cap: usize,
    /// The odometry scale error the seed draws (the same for every scenario).
    pub odometry_scale_error: f64,
}

/// File names of the figures the report links.
pub mod figures {
    use super::*;

    /// Divergence against the ratio on trajectory `t` (Fig. 11 style).
    pub fn divergence(t: TrajectoryKind) -> String {
        format!("divergence-{}.svg", t.name())
    }

    /// Velocity jumps against the ratio on trajectory `t` (Fig. 10 style).
    pub fn jumps(t: TrajectoryKind) -> String {
        format!("jumps-{}.svg", t.name())
    }

    /// One method's estimate against the truth on a scenario (Figs. 7-9 style).
    pub fn trajectory(spec: &Spec, method: Method) -> String {
        format!("trajectory-{}-{}.svg", spec.id(), method.name())
    }

    /// The methods drawn for a plotted scenario: every charted method on
    /// the sweep; CLAP against odometry on the paper's simulation (its
    /// Fig. 6a); CLAP alone elsewhere.
    pub fn plotted(spec: &Spec) -> Vec<Vec<Method>> {
        match spec.kind {
            Kind::Sweep => CHARTED.iter().map(|&m| vec![m]).collect(),
            Kind::PaperSim => vec![vec![Method::Clap, Method::Odometry]],
            Kind::NeighbourField
            | Kind::KidnapSameHalf
            | Kind::RealOdometry
            | Kind::KidnapRealOdometry => vec![vec![Method::Clap]],
        }
    }
}

/// The Markdown report; figures are linked by their file names (written
/// beside it).
pub fn markdown(ctx: &Context, outcomes: &[Outcome]) -> String {
    let mut s = String::new();
    let ratio_list: Vec<String> = ctx
        .ratios
        .iter()
        .map(|r| format!("{} %", percent(*r)))
        .collect();
    let _ = writeln!(s, "# Robustness experiment on simulated data\n");
    let _ = writeln!(
        s,
        "Made by `{}`. Every scenario is simulated in memory by `claploc-sim` (seed {}, {} s each, \
         adult-size field, 40 Hz camera with 110 degree view and at most 7 real detections per \
         frame, the false ones appended after that cap as in the paper, every method's \
         `clap.max_landmarks` raised to {} so that it sees them all; odometry records with \
         0.002 rad/s yaw drift and a scale error drawn from the seed, 1.5-4.5 % either way: \
         {:+.2} % here), every method runs \
         through the offline runner of `claploc localize` and is scored by the evaluator of \
         `claploc eval`. Sweep: trajectories c, x and zigzag with the paper's range-dependent \
         noise (`--noise paper-real`) at false-detection ratios {}; the paper's simulation: box \
         with uniform +-0.5 m noise, frames at the paper's 250 Hz, and the paper's odometry \
         noise (uniform +-0.02 m and +-0.02 rad every 10 ms; run with the vision error model, \
         the matching motion noise, particles, output smoothing, intake rate and camera \
         calibration switch (off: an exact camera) of `config/sim-paper.toml`, and ILM's per-frame gain at the same time constant as \
         at 40 Hz); real odometry: c, x, zigzag and tour, and the same-half \
         kidnap, with a real humanoid's proprioception errors in the odometry records (foot \
         slip, leg scale, gyro scale and bias walk: `claploc sim --realistic-odometry`, \
         docs/simulator-effects.md) instead of the drift. Divergence: error above 0.5 m or 0.15 rad; a velocity jump: \
         consecutive poses implying more than 16 m/s and more than 4 rad/s (the paper's \
         definitions).\n",
        ctx.command,
        ctx.seed,
        ctx.duration_s,
        ctx.localizer_cap,
        100.0 * ctx.odometry_scale_error,
        ratio_list.join(", ")
    );

    let _ = writeln!(s, "## Accuracy without false detections (Table I layout)\n");
    let _ = writeln!(s, "Position MAE ± std (m):\n");
    s.push_str(&accuracy_table(outcomes, false));
    let _ = writeln!(s, "\nHeading MAE ± std (deg):\n");
    s.push_str(&accuracy_table(outcomes, true));

    let _ = writeln!(
        s,
        "\n## Divergence against the false-detection ratio (Fig. 11)\n"
    );
    for t in PAPER_TRAJECTORIES {
        let _ = writeln!(s, "Trajectory {}, % of poses diverged:\n", t.name());
        s.push_str(&ratio_table(outcomes, t, divergence, 2));
        let _ = writeln!(
            s,
            "\n![divergence, {0}]({1})\n",
            t.name(),
            figures::divergence(t)
        );
    }

    let _ = writeln!(
        s,
        "## Velocity jumps against the false-detection ratio (Fig. 10)\n"
    );
    for t in PAPER_TRAJECTORIES {
        let _ = writeln!(
            s,
            "Trajectory {}, jumps per minute (> 16 m/s and > 4 rad/s):\n",
            t.name()
        );
        s.push_str(&ratio_table(outcomes, t, jumps, 2));
        let _ = writeln!(s, "\n![jumps, {0}]({1})\n", t.name(), figures::jumps(t));
        let _ = writeln!(
            s,
            "Trajectory {}, jumps per minute with either limit exceeded (> 16 m/s or > 4 rad/s):\n",
            t.name()
        );
        s.push_str(&ratio_table(outcomes, t, jumps_any, 2));
        s.push('\n');
    }

    let _ = writeln!(s, "## Trajectories (Figs. 7-9)\n");
    let _ = writeln!(
        s,
        "Estimate (blue) against truth (red), the whole run, one pose per {} s.\n",
        super::runner::TRACK_PERIOD_S
    );
    for o in outcomes.iter().filter(|o| o.spec.plot) {
        let _ = writeln!(s, "{}:\n", o.spec.title());
        for methods in figures::plotted(&o.spec) {
            let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
            let _ = writeln!(
                s,
                "![{}: {}]({})",
                o.spec.id(),
                names.join(", "),
                figures::trajectory(&o.spec, methods[0])
            );
        }
        s.push('\n');
    }

    let _ = writeln!(s, "## Robustness extras\n");
    s.push_str(&extras_table(outcomes));

    let _ = writeln!(s, "\n## The issue's targets\n");
    s.push_str(&checks_table(&checks(outcomes)));
    s
}

/// Every metric of every run, with the scenario's description, as JSON.
pub fn json(ctx: &Context, outcomes: &[Outcome]) -> serde_json::Value {
    let scenarios: Vec<serde_json::Value> = outcomes
        .iter()
        .map(|o| {
            let mut methods = serde_json::Map::new();
            for r in &o.runs {
                let mut m = serde_json::to_value(&r.metrics).unwrap_or(serde_json::Value::Null);
                if let serde_json::Value::Object(obj) = &mut m {
                    obj.insert(
                        "jumps_per_min".into(),
                        finite_or_null(o.jumps_per_min(r.method)),
                    );
                    obj.insert(
                        "jumps_any_per_min".into(),
                        finite_or_null(o.jumps_any_per_min(r.method)),
                    );
                }
                methods.insert(r.method.name().to_string(), m);
            }
            serde_json::json!({
                "id": o.spec.id(),
                "title": o.spec.title(),
                "trajectory": o.spec.trajectory.name(),
                "noise": o.spec.noise.name(),
                "outlier_ratio": o.spec.outlier_ratio,
                "neighbour_field": o.spec.kind == Kind::NeighbourField,
                "kidnap_same_half": matches!(o.spec.kind, Kind::KidnapSameHalf | Kind::KidnapRealOdometry),
                "real_odometry": matches!(o.spec.kind, Kind::RealOdometry | Kind::KidnapRealOdometry),
                "duration_s": o.spec.duration,
                "seed": o.spec.seed,
                "minutes_scored": o.minutes,
                "methods": methods,
            })
        })
        .collect();
    let checks: Vec<serde_json::Value> = checks(outcomes)
        .into_iter()
        .map(|c| serde_json::json!({"target": c.target, "measured": c.measured, "pass": c.pass}))
        .collect();
    serde_json::json!({
        "command": ctx.command,
        "duration_s": ctx.duration_s,
        "ratios": ctx.ratios,
        "seed": ctx.seed,
        "scenarios": scenarios,
        "checks": checks,
    })
}

fn finite_or_null(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

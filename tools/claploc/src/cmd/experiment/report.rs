//! The robustness experiment's report: Markdown tables in the paper's
//! layouts, the chart series, the checks against the targets, and
//! the JSON with every metric. Pure functions of the outcomes.

use super::runner::MethodRun;
use super::suite::{Kind, Noise, PAPER_TRAJECTORIES, Spec, percent};
use crate::methods::Method;
use claploc_eval::Metrics;
use claploc_plot::LineSeries;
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

/// `x` with `prec` decimals, `-` when not finite.
pub fn num(x: f64, prec: usize) -> String {
    if x.is_finite() {
        format!("{x:.prec$}")
    } else {
        "-".to_string()
    }
}

fn pm(mae: f64, std: f64, prec: usize) -> String {
    format!("{} ± {}", num(mae, prec), num(std, prec))
}

fn header_row(first: &str, columns: &[String]) -> String {
    let mut s = format!("| {first} |");
    for c in columns {
        let _ = write!(s, " {c} |");
    }
    s.push('\n');
    s.push_str("|---|");
    for _ in columns {
        s.push_str("---:|");
    }
    s.push('\n');
    s
}

fn method_columns(methods: &[Method]) -> Vec<String> {
    methods.iter().map(|m| m.name().to_string()).collect()
}

/// The scenarios of the accuracy table: the sweep at 0 % on each paper
/// trajectory, then the paper's simulation.
fn accuracy_rows(outcomes: &[Outcome]) -> Vec<&Outcome> {
    let mut rows: Vec<&Outcome> = PAPER_TRAJECTORIES
        .iter()
        .filter_map(|&t| sweep(outcomes, t, 0.0))
        .collect();
    rows.extend(outcomes.iter().filter(|o| o.spec.kind == Kind::PaperSim));
    rows
}

fn row_name(o: &Outcome) -> String {
    format!("{} ({})", o.spec.trajectory.name(), o.spec.noise.name())
}

/// The sweep scenario of trajectory `t` at `ratio`.
pub fn sweep(outcomes: &[Outcome], t: TrajectoryKind, ratio: f64) -> Option<&Outcome> {
    outcomes.iter().find(|o| {
        o.spec.kind == Kind::Sweep
            && o.spec.trajectory == t
            && percent(o.spec.outlier_ratio) == percent(ratio)
    })
}

/// The paper's Table I: position (`heading == false`, m) or heading (deg)
/// MAE +- std per trajectory (rows) and method (columns) at 0 % false detections.
pub fn accuracy_table(outcomes: &[Outcome], heading: bool) -> String {
    let mut s = header_row("trajectory (noise)", &method_columns(&Method::ALL));
    for o in accuracy_rows(outcomes) {
        let _ = write!(s, "| {} |", row_name(o));
        for m in Method::ALL {
            let cell = o.metrics(m).map_or("-".to_string(), |x| {
                if heading {
                    pm(x.heading_mae_deg, x.heading_std_deg, 2)
                } else {
                    pm(x.pos_mae_m, x.pos_std_m, 3)
                }
            });
            let _ = write!(s, " {cell} |");
        }
        s.push('\n');
    }
    s
}

/// A metric of a method on a scenario, for the ratio tables and charts.
pub type Value = fn(&Outcome, Method) -> f64;

/// Divergence, % of scored poses (the paper's Fig. 11).
pub fn divergence(o: &Outcome, m: Method) -> f64 {
    o.metrics(m).map_or(f64::NAN, |x| x.divergence_pct)
}

/// Velocity jumps per minute, the paper's definition (its Fig. 10).
pub fn jumps(o: &Outcome, m: Method) -> f64 {
    o.jumps_per_min(m)
}

/// Velocity jumps per minute, either limit exceeded.
pub fn jumps_any(o: &Outcome, m: Method) -> f64 {
    o.jumps_any_per_min(m)
}

/// The sweep's ratios present in the outcomes, ascending.
pub fn ratios(outcomes: &[Outcome]) -> Vec<f64> {
    let mut r: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.spec.kind == Kind::Sweep)
        .map(|o| o.spec.outlier_ratio)
        .collect();
    r.sort_by(f64::total_cmp);
    r.dedup_by(|a, b| percent(*a) == percent(*b));
    r
}

/// One trajectory's metric against the outlier ratio: methods (rows) by
/// ratio (columns).
pub fn ratio_table(outcomes: &[Outcome], t: TrajectoryKind, value: Value, prec: usize) -> String {
    let rs = ratios(outcomes);
    let cols: Vec<String> = rs.iter().map(|&r| format!("{} %", percent(r))).collect();
    let mut s = header_row("method", &cols);
    for m in Method::ALL {
        let _ = write!(s, "| {} |", m.name());
        for &r in &rs {
            let cell = sweep(outcomes, t, r).map_or("-".to_string(), |o| num(value(o, m), prec));
            let _ = write!(s, " {cell} |");
        }
        s.push('\n');
    }
    s
}

/// The chart series of one trajectory's metric against the ratio (in %),
/// one line per charted method; points with no value are left out.
pub fn ratio_series(outcomes: &[Outcome], t: TrajectoryKind, value: Value) -> Vec<LineSeries> {
    CHARTED
        .iter()
        .map(|&m| LineSeries {
            label: m.name().to_string(),
            points: ratios(outcomes)
                .iter()
                .filter_map(|&r| {
                    let v = value(sweep(outcomes, t, r)?, m);
                    v.is_finite().then_some((percent(r) as f64, v))
                })
                .collect(),
        })
        .collect()
}

/// The extras (neighbouring field, kidnap): every method's scores.
pub fn extras_table(outcomes: &[Outcome]) -> String {
    let cols: Vec<String> = [
        "method",
        "position MAE (m)",
        "heading MAE (deg)",
        "divergence (%)",
        "jumps/min",
        "kidnap recovery (s)",
    ]
    .iter()
    .map(|c| c.to_string())
    .collect();
    let mut s = header_row("scenario", &cols);
    for o in outcomes.iter().filter(|o| {
        matches!(
            o.spec.kind,
            Kind::NeighbourField
                | Kind::KidnapSameHalf
                | Kind::RealOdometry
                | Kind::KidnapRealOdometry
        )
    }) {
        for r in &o.runs {
            let x = &r.metrics;
            let recovery = if x.kidnaps == 0 {
                "-".to_string()
            } else {
                x.recovery_s.map_or("never".to_string(), |v| num(v, 2))
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                o.spec.title(),
                r.method.name(),
                num(x.pos_mae_m, 3),
                num(x.heading_mae_deg, 2),
                num(x.divergence_pct, 2),
                num(o.jumps_per_min(r.method), 2),
                recovery
            );
        }
    }
    s
}

/// One target of the issue, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What is asked.
    pub target: String,
    /// What was measured.
    pub measured: String,
    /// Whether it is met.
    pub pass: bool,
}

/// The numbers to reach, checked against the outcomes (only those
/// the outcomes can answer).
pub fn checks(outcomes: &[Outcome]) -> Vec<Check> {
    let mut v = Vec::new();
    let max = ratios(outcomes).last().copied().unwrap_or(0.0);
    let maxp = percent(max);
    for o in accuracy_rows(outcomes) {
        let Some(c) = o.metrics(Method::Clap) else {
            continue;
        };
        let (pos, head) = if o.spec.noise == Noise::Uniform {
            (0.08, 1.0)
        } else {
            (0.06, 1.0)
        };
        v.push(Check {
            target: format!(
                "CLAP on {}: position MAE < {pos} m, heading MAE < {head} deg",
                row_name(o)
            ),
            measured: format!(
                "{} m, {} deg",
                num(c.pos_mae_m, 3),
                num(c.heading_mae_deg, 2)
            ),
            pass: c.pos_mae_m < pos && c.heading_mae_deg < head,
        });
    }
    if maxp == 0 {
        return v;
    }
    let at_max: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| percent(o.spec.outlier_ratio) == maxp)
        .collect();
    for o in &at_max {
        let Some(c) = o.metrics(Method::Clap) else {
            continue;
        };
        v.push(Check {
            target: format!("CLAP on {}: divergence < 1 %", o.spec.title()),
            measured: format!("{} %", num(c.divergence_pct, 2)),
            pass: c.divergence_pct < 1.0,
        });
        let j = o.jumps_per_min(Method::Clap);
        let ja = o.jumps_any_per_min(Method::Clap);
        v.push(Check {
            target: format!(
                "CLAP on {}: at most 1 velocity jump per minute (paper definition: > 16 m/s and > 4 rad/s)",
                o.spec.title()
            ),
            measured: format!("{} /min (either limit: {} /min)", num(j, 2), num(ja, 2)),
            pass: j <= 1.0,
        });
    }
    // no worse than any baseline at any ratio, better than each at the highest
    for t in PAPER_TRAJECTORIES {
        let mut worse = Vec::new();
        for r in ratios(outcomes) {
            let Some(o) = sweep(outcomes, t, r) else {
                continue;
            };
            let c = divergence(o, Method::Clap);
            for b in BASELINES {
                let d = divergence(o, b);
                // NaN (nothing scored) compares false: counted as worse
                if c.partial_cmp(&d).is_none_or(|o| o.is_gt()) {
                    worse.push(format!(
                        "{} % vs {} at {} %",
                        num(c, 2),
                        b.name(),
                        percent(r)
                    ));
                }
            }
        }
        v.push(Check {
            target: format!(
                "{}: CLAP's divergence no worse than any baseline's at any ratio",
                t.name()
            ),
            measured: if worse.is_empty() {
                "yes".to_string()
            } else {
                format!("worse: {}", worse.join("; "))
            },
            pass: worse.is_empty(),
        });
    }
    for o in &at_max {
        let c = divergence(o, Method::Clap);
        let not_better: Vec<String> = BASELINES
            .iter()
            .filter(|&&b| c.partial_cmp(&divergence(o, b)).is_none_or(|o| o.is_ge()))
            .map(|b| format!("{} {} %", b.name(), num(divergence(o, *b), 2)))
            .collect();
        v.push(Check {
            target: format!(
                "{}: CLAP's divergence better than each baseline's",
                o.spec.title()
            ),
            measured: if not_better.is_empty() {
                format!("CLAP {} %, better than all", num(c, 2))
            } else {
                format!(
                    "CLAP {} %, not better than: {}",
                    num(c, 2),
                    not_better.join(", ")
                )
            },
            pass: not_better.is_empty(),
        });
    }
    // real odometry: the accuracy targets, and no baseline diverges less
    for o in outcomes
        .iter()
        .filter(|o| o.spec.kind == Kind::RealOdometry)
    {
        let Some(c) = o.metrics(Method::Clap) else {
            continue;
        };
        v.push(Check {
            target: format!(
                "CLAP on {}: divergence < 1 %, position MAE <= 0.05 m, heading MAE <= 1 deg",
                o.spec.title()
            ),
            measured: format!(
                "{} %, {} m, {} deg",
                num(c.divergence_pct, 2),
                num(c.pos_mae_m, 3),
                num(c.heading_mae_deg, 2)
            ),
            pass: c.divergence_pct < 1.0 && c.pos_mae_m <= 0.05 && c.heading_mae_deg <= 1.0,
        });
        let cd = divergence(o, Method::Clap);
        let worse: Vec<String> = BASELINES
            .iter()
            .filter(|&&b| cd.partial_cmp(&divergence(o, b)).is_none_or(|o| o.is_gt()))
            .map(|b| format!("{} {} %", b.name(), num(divergence(o, *b), 2)))
            .collect();
        v.push(Check {
            target: format!(
                "{}: CLAP's divergence no worse than any baseline's",
                o.spec.title()
            ),
            measured: if worse.is_empty() {
                format!("CLAP {} %: yes", num(cd, 2))
            } else {
                format!("CLAP {} %, worse than: {}", num(cd, 2), worse.join(", "))
            },
            pass: worse.is_empty(),
        });
    }
    for o in outcomes
        .iter()
        .filter(|o| matches!(o.spec.kind, Kind::KidnapSameHalf | Kind::KidnapRealOdometry))
    {
        let Some(c) = o.metrics(Method::Clap) else {
            continue;
        };
        // with real odometry the target is the real-odometry issue's 2 s
        let limit = if o.spec.kind == Kind::KidnapRealOdometry {
            2.0
        } else {
            3.0
        };
        v.push(Check {
            target: format!(
                "CLAP on {}: back under 0.5 m / 0.15 rad within {limit} s",
                o.spec.title()
            ),
            measured: match c.recovery_s {
                Some(r) if c.recovered => format!("{} s", num(r, 2)),
                _ => "never recovered".to_string(),
            },
            pass: c.recovered && c.recovery_s.is_some_and(|r| r <= limit),
        });
    }
    v
}

fn checks_table(checks: &[Check]) -> String {
    let mut s = String::from("| target | measured | met |\n|---|---|:-:|\n");
    for c in checks {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            c.target,
            c.measured,
            if c.pass { "yes" } else { "**no**" }
        );
    }
    s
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
         with uniform +-0.5 m noise and the paper's odometry noise (uniform +-0.02 m and \
         +-0.02 rad every 10 ms; scored with the vision error model of \
         `config/sim-uniform.toml`); real odometry: c, x, zigzag and tour, and the same-half \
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

#[cfg(test)]
mod tests {
    use super::super::suite::Spec;
    use super::*;

    fn metrics(pos: f64, head: f64, div: f64, jumps: usize) -> Metrics {
        Metrics {
            poses: 1000,
            scored: 1000,
            output_hz: 100.0,
            coverage: 1.0,
            pos_mae_m: pos,
            pos_std_m: pos / 2.0,
            heading_mae_deg: head,
            heading_std_deg: head / 2.0,
            pos_p95_m: 2.0 * pos,
            pos_max_m: 3.0 * pos,
            divergence_pct: div,
            jumps_any: 2 * jumps,
            jumps_both: jumps,
            kidnaps: 0,
            recovery_s: None,
            recovered: true,
        }
    }

    /// A sweep outcome on trajectory `t` at `ratio`; CLAP and aMCL with the
    /// given (pos, heading, divergence, jumps), the rest poor.
    fn outcome(t: TrajectoryKind, ratio: f64, clap: Metrics, amcl: Metrics) -> Outcome {
        let runs = Method::ALL
            .iter()
            .map(|&m| MethodRun {
                method: m,
                metrics: match m {
                    Method::Clap => clap.clone(),
                    Method::Amcl => amcl.clone(),
                    _ => metrics(0.5, 5.0, 40.0, 30),
                },
                track: None,
            })
            .collect();
        Outcome {
            spec: Spec {
                kind: Kind::Sweep,
                trajectory: t,
                noise: Noise::PaperReal,
                outlier_ratio: ratio,
                duration: 120.0,
                seed: 1,
                plot: false,
            },
            field: rt_config::FieldDimensions::preset("adult-size").unwrap(),
            minutes: 2.0,
            runs,
            truth: None,
        }
    }

    fn fake() -> Vec<Outcome> {
        let mut v = Vec::new();
        for t in PAPER_TRAJECTORIES {
            v.push(outcome(
                t,
                0.0,
                metrics(0.032, 0.42, 0.0, 0),
                metrics(0.03, 0.4, 0.0, 0),
            ));
            v.push(outcome(
                t,
                1.2,
                metrics(0.05, 0.8, 0.5, 1),
                metrics(0.2, 2.0, 12.5, 120),
            ));
        }
        // CLAP diverges more than aMCL on zigzag at 0 %
        v[4].runs[4].metrics.divergence_pct = 0.3;
        v
    }

    #[test]
    fn the_accuracy_table_has_the_paper_layout() {
        let o = fake();
        let pos = accuracy_table(&o, false);
        let lines: Vec<&str> = pos.lines().collect();
        assert_eq!(
            lines[0],
            "| trajectory (noise) | odometry | amcl | ilm | ilm-ransac | clap |"
        );
        assert_eq!(lines.len(), 2 + 3, "{pos}");
        assert_eq!(
            lines[2],
            "| c (paper-real) | 0.500 ± 0.250 | 0.030 ± 0.015 | 0.500 ± 0.250 | 0.500 ± 0.250 | 0.032 ± 0.016 |"
        );
        let head = accuracy_table(&o, true);
        assert!(
            head.contains("| x (paper-real) | 5.00 ± 2.50 | 0.40 ± 0.20 |"),
            "{head}"
        );
    }

    #[test]
    fn ratio_tables_and_series_follow_the_ratios() {
        let o = fake();
        assert_eq!(ratios(&o), vec![0.0, 1.2]);
        let d = ratio_table(&o, TrajectoryKind::X, divergence, 2);
        assert!(d.starts_with("| method | 0 % | 120 % |\n"), "{d}");
        assert!(d.contains("| amcl | 0.00 | 12.50 |"), "{d}");
        // 1 jump in 2 minutes
        let j = ratio_table(&o, TrajectoryKind::C, jumps, 2);
        assert!(j.contains("| clap | 0.00 | 0.50 |"), "{j}");
        assert!(j.contains("| amcl | 0.00 | 60.00 |"), "{j}");
        let s = ratio_series(&o, TrajectoryKind::C, divergence);
        assert_eq!(s.len(), CHARTED.len());
        let clap = s.iter().find(|l| l.label == "clap").unwrap();
        assert_eq!(clap.points, vec![(0.0, 0.0), (120.0, 0.5)]);
    }

    #[test]
    fn checks_pass_and_fail_where_the_numbers_say() {
        let c = checks(&fake());
        let find = |s: &str| {
            c.iter()
                .find(|x| x.target.contains(s))
                .unwrap_or_else(|| panic!("no check {s:?} in {c:#?}"))
        };
        assert!(find("CLAP on c (paper-real): position MAE < 0.06 m").pass);
        assert!(find("CLAP on x, paper-real noise, 120 % false: divergence < 1 %").pass);
        assert!(find("CLAP on x, paper-real noise, 120 % false: at most 1 velocity jump").pass);
        assert!(find("c: CLAP's divergence no worse").pass);
        let z = find("zigzag: CLAP's divergence no worse");
        assert!(!z.pass);
        assert!(z.measured.contains("amcl at 0 %"), "{}", z.measured);
        assert!(find("x, paper-real noise, 120 % false: CLAP's divergence better").pass);
        let m = markdown(
            &Context {
                command: "claploc experiment robustness".into(),
                duration_s: 120.0,
                ratios: vec![0.0, 1.2],
                seed: 1,
                localizer_cap: 16,
                odometry_scale_error: -0.03,
            },
            &fake(),
        );
        assert!(
            m.contains("| zigzag: CLAP's divergence no worse than any baseline's at any ratio |")
        );
        assert!(m.contains("**no**"));
        assert!(m.contains("![divergence, zigzag](divergence-zigzag.svg)"));
    }
}

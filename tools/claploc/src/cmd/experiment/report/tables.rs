//! The report's Markdown tables and chart series, and the values they show.

use super::super::suite::{Kind, PAPER_TRAJECTORIES, percent};
use super::{CHARTED, Check, Outcome};
use crate::methods::Method;
use claploc_plot::LineSeries;
use claploc_sim::TrajectoryKind;
use std::fmt::Write as _;

/// `x` with `prec` decimals, `-` when not finite.
pub fn num(x: f64, prec: usize) -> String {
    if x.is_finite() {
        format!("{x:.prec$}")
    } else {
        "-".to_string()
    }
}

pub(super) fn pm(mae: f64, std: f64, prec: usize) -> String {
    format!("{} ± {}", num(mae, prec), num(std, prec))
}

pub(super) fn header_row(first: &str, columns: &[String]) -> String {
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

pub(super) fn method_columns(methods: &[Method]) -> Vec<String> {
    methods.iter().map(|m| m.name().to_string()).collect()
}

/// The scenarios of the accuracy table: the sweep at 0 % on each paper
/// trajectory, then the paper's simulation.
pub(super) fn accuracy_rows(outcomes: &[Outcome]) -> Vec<&Outcome> {
    let mut rows: Vec<&Outcome> = PAPER_TRAJECTORIES
        .iter()
        .filter_map(|&t| sweep(outcomes, t, 0.0))
        .collect();
    rows.extend(outcomes.iter().filter(|o| o.spec.kind == Kind::PaperSim));
    rows
}

pub(super) fn row_name(o: &Outcome) -> String {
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

pub(super) fn checks_table(checks: &[Check]) -> String {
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

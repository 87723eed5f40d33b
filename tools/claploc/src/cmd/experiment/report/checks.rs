//! The targets, checked against the outcomes.

use super::super::suite::{Kind, Noise, PAPER_TRAJECTORIES, percent};
use super::tables::{accuracy_rows, divergence, num, ratios, row_name, sweep};
use super::{BASELINES, Outcome};
use crate::methods::Method;
use std::cmp::Ordering;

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
        let not_better = baselines_by_divergence(o, |c| c.is_none_or(|c| c.is_ge()));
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
        let worse = baselines_by_divergence(o, |c| c.is_none_or(|c| c.is_gt()));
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

/// The baselines, each with its divergence ("amcl 1.20 %"), for which
/// `keep` holds of CLAP's divergence compared with theirs (`None`: one of
/// them is not a number).
fn baselines_by_divergence(o: &Outcome, keep: impl Fn(Option<Ordering>) -> bool) -> Vec<String> {
    let c = divergence(o, Method::Clap);
    BASELINES
        .iter()
        .filter(|&&b| keep(c.partial_cmp(&divergence(o, b))))
        .map(|b| format!("{} {} %", b.name(), num(divergence(o, *b), 2)))
        .collect()
}

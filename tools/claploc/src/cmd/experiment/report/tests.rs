use super::super::suite::{Noise, Spec};
use super::tables::ratios;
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
    assert!(m.contains("| zigzag: CLAP's divergence no worse than any baseline's at any ratio |"));
    assert!(m.contains("**no**"));
    assert!(m.contains("![divergence, zigzag](divergence-zigzag.svg)"));
}

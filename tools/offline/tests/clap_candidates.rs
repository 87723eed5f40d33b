//! The offline CLAP pipeline after a reset to two candidate poses, as after
//! a penalty return: the robot is at one of two poses mirrored across the
//! field's long axis (the two sidelines at the penalty mark). The reset
//! comes where it is hardest: where a pose prior at the wrong candidate
//! would pick the mirror image (the field's point symmetry) of the true
//! pose. Whichever candidate comes first (the first is the fused pose until
//! the landmarks decide), the pose ends up at the robot and is never the
//! mirror image of where it is.

use claploc_geometry::{Pose, PoseMetric};
use claploc_offline::{ClapLocalizer, OdometryChoice, odometry_stream, run_rows};
use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise, generate};
use rt_config::Config;
use scenario::Scenario;
use shared_types::{Pose2d, ResetRequest};

/// The pose reflected across the x axis: the other sideline's candidate.
fn across(p: &Pose) -> Pose {
    Pose::new(p.x, -p.y, -p.theta)
}

fn truth_at(s: &Scenario, t: f64) -> Pose {
    let i = s.truth.partition_point(|r| r.t < t).min(s.truth.len() - 1);
    s.truth[i].pose
}

/// Runs `s` from `t0` on after a reset to `candidates` at `t0`; the time
/// of the last row not within 0.3 m / 0.15 rad of the truth (after `t0`),
/// and the closest any row came to the mirrored truth in the clustering
/// metric, m (the wrong candidate may share the mirror image's position,
/// never its heading).
fn run(s: &Scenario, config: &Config, t0: f64, candidates: [Pose; 2]) -> (f64, f64) {
    let metric = PoseMetric {
        heading_scale: config.clap.heading_scale,
    };
    let (_, odometry) = odometry_stream(s, OdometryChoice::Records, &config.inekf).unwrap();
    let odometry: Vec<_> = odometry.into_iter().filter(|o| o.t >= t0).collect();
    let landmarks: Vec<_> = s.landmarks.iter().filter(|l| l.t >= t0).cloned().collect();
    let mut clap = ClapLocalizer::new(config, None).unwrap();
    let r = ResetRequest::candidates(&candidates.map(Pose2d::from), [0.0; 3]);
    assert!(clap.reset(&r));
    let rows = run_rows(&mut clap, &odometry, &landmarks, config.localize.output_hz).unwrap();
    let mut last_off = 0.0;
    let mut nearest_mirror = f64::INFINITY;
    for row in &rows {
        let truth = truth_at(s, row.t);
        if row.pose.distance(&truth) > 0.3 || row.pose.heading_error(&truth) > 0.15 {
            last_off = row.t - t0;
        }
        nearest_mirror = nearest_mirror.min(metric.distance(&row.pose, &truth.mirrored()));
    }
    (last_off, nearest_mirror)
}

#[test]
fn a_reset_to_two_sidelines_ends_at_the_robot_never_mirrored() {
    // (seed, false-detection ratio, the bound on the time to the truth):
    // in heavy clutter the verifier's centroids take longer to be supported
    // next to a candidate (4.76 s here at 120 %; until then the pose is the
    // likeliest candidate, flagged CANDIDATES)
    for (seed, ratio, bound) in [(1, 0.0, 1.0), (2, 0.0, 1.0), (2, 1.2, 8.0)] {
        let s = generate(&SimOptions {
            seed,
            trajectory: TrajectoryKind::Tour,
            duration: Some(60.0),
            noise: VisionNoise::PaperReal,
            outlier_ratio: ratio,
            raw_imu: false,
            ..SimOptions::default()
        })
        .unwrap();
        let config = Config {
            field: rt_config::FieldConfig::from_dimensions(&s.header.field),
            ..Config::default()
        };
        let metric = PoseMetric {
            heading_scale: config.clap.heading_scale,
        };
        // the first time the wrong candidate is nearer the mirror image
        // than the truth, with the candidates at least 2 m apart
        let hard = s
            .truth
            .iter()
            .find(|r| {
                let wrong = across(&r.pose);
                r.t > 1.0
                    && r.pose.y.abs() > 1.0
                    && metric.distance(&wrong, &r.pose.mirrored()) + 1.0
                        < metric.distance(&wrong, &r.pose)
            })
            .expect("the tour has a pose where a pose prior would pick the mirror");
        let (t0, start) = (hard.t, hard.pose);
        for candidates in [[across(&start), start], [start, across(&start)]] {
            let (last_off, nearest_mirror) = run(&s, &config, t0, candidates);
            assert!(
                last_off < bound,
                "seed {seed}, ratio {ratio}, {candidates:?} at {t0:.2} s: off the truth until {last_off:.2} s later"
            );
            assert!(
                nearest_mirror > 1.0,
                "seed {seed}, ratio {ratio}, {candidates:?} at {t0:.2} s: {nearest_mirror:.2} m from the mirrored truth"
            );
            eprintln!(
                "seed {seed}, ratio {ratio}, reset at {t0:.2} s to {candidates:?}: at the truth {last_off:.2} s later, never nearer than {nearest_mirror:.2} m to its mirror image"
            );
        }
    }
}

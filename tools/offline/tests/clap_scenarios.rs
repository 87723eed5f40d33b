//! The offline CLAP pipeline on simulated scenarios: deterministic output,
//! recovery after a fall with a heading change, bootstrapping on the own half.

use claploc_offline::{ClapLocalizer, OdometryChoice, PoseWriter, odometry_stream, run};
use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise, generate};
use scenario::{PoseRow, Scenario};

fn localize(s: &Scenario, choice: OdometryChoice) -> (Vec<u8>, Vec<PoseRow>) {
    let config = claploc_offline::config_for(&Default::default(), &s.header);
    let (_, odometry) = odometry_stream(s, choice, &config.inekf).unwrap();
    let mut clap = ClapLocalizer::new(&config, s.header.initial_pose).unwrap();
    let mut w = PoseWriter::new(Vec::new()).unwrap();
    let mut rows = Vec::new();
    run(
        &mut clap,
        &odometry,
        &s.landmarks,
        config.localize.output_hz,
        |r| {
            rows.push(r.pose_row());
            w.write(r)
        },
        |_| {},
    )
    .unwrap();
    (w.finish().unwrap(), rows)
}

fn options(trajectory: TrajectoryKind, duration: f64) -> SimOptions {
    SimOptions {
        trajectory,
        duration: Some(duration),
        noise: VisionNoise::PaperReal,
        ..SimOptions::default()
    }
}

#[test]
fn output_is_byte_identical_for_the_same_input() {
    let mut o = options(TrajectoryKind::X, 20.0);
    o.outlier_ratio = 1.2;
    o.raw_imu = false;
    let s = generate(&o).unwrap();
    let (a, rows) = localize(&s, OdometryChoice::Records);
    let (b, _) = localize(&s, OdometryChoice::Records);
    assert_eq!(a, b);
    let m = claploc_eval::evaluate(&s.truth, &rows);
    assert!(m.pos_mae_m < 0.06, "{m:?}");
    assert_eq!(m.divergence_pct, 0.0, "{m:?}");
}

#[test]
fn recovers_the_heading_after_a_fall() {
    let mut o = options(TrajectoryKind::C, 40.0);
    o.fall_at = Some(15.0);
    o.fall_heading_change = 1.2;
    let s = generate(&o).unwrap();
    let (_, rows) = localize(&s, OdometryChoice::Inekf);
    // the last 8 s, well after getting up: back on track
    let t_end = rows.last().unwrap().t;
    let tail: Vec<PoseRow> = rows.iter().filter(|r| r.t > t_end - 8.0).copied().collect();
    let m = claploc_eval::evaluate(&s.truth, &tail);
    assert!(
        m.pos_mae_m < 0.1 && m.heading_mae_deg < 2.0,
        "after the fall: {m:?}"
    );
    assert_eq!(m.divergence_pct, 0.0, "after the fall: {m:?}");
    // and odometry alone does not recover (the slip is not in the IMU)
    let mut dead = claploc_offline::DeadReckoning::new(s.header.initial_pose);
    let (_, odo) = odometry_stream(
        &s,
        OdometryChoice::Inekf,
        &rt_config::InekfConfig::default(),
    )
    .unwrap();
    let mut dr_rows = Vec::new();
    run(
        &mut dead,
        &odo,
        &[],
        rt_config::LocalizeConfig::default().output_hz,
        |r| {
            if r.t > t_end - 8.0 {
                dr_rows.push(PoseRow {
                    t: r.t,
                    pose: r.out.pose,
                    localized: true,
                });
            }
            Ok(())
        },
        |_| {},
    )
    .unwrap();
    let d = claploc_eval::evaluate(&s.truth, &dr_rows);
    assert!(
        d.heading_mae_deg > 30.0,
        "dead reckoning should keep the slip: {d:?}"
    );
}

#[test]
fn bootstraps_on_the_own_half_without_an_initial_pose() {
    let mut o = options(TrajectoryKind::Tour, 30.0);
    o.initial_pose = false;
    o.raw_imu = false;
    let s = generate(&o).unwrap();
    assert!(s.header.initial_pose.is_none());
    let (_, rows) = localize(&s, OdometryChoice::Records);
    let first = rows
        .iter()
        .find(|r| r.localized)
        .expect("localized at some point");
    let first_frame = s.landmarks.first().unwrap().t;
    assert!(
        first.t - first_frame < 5.0,
        "localized {} s after the first frame",
        first.t - first_frame
    );
    let m = claploc_eval::evaluate(&s.truth, &rows);
    assert_eq!(m.divergence_pct, 0.0, "never on the mirrored side: {m:?}");
}

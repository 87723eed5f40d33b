//! `run_scenario_with` (the odometry source feeding the localizer as it
//! goes, the InEKF on its own thread) gives the rows of `odometry_stream`
//! then `run`, byte for byte, and stops cleanly on an output error.

use claploc_offline::{
    ClapLocalizer, DeadReckoning, Localizer, OdometryChoice, OdometrySource, PoseWriter, RunError,
    choose_source, odometry_stream, run, run_scenario_with,
};
use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise, generate};
use scenario::Scenario;
use std::io;

fn config(s: &Scenario) -> rt_config::Config {
    claploc_offline::config_for(&Default::default(), &s.header)
}

/// A run's poses CSV bytes and progress calls.
type Output = (Vec<u8>, Vec<f64>);

/// Both ways of running.
fn both_ways(
    s: &Scenario,
    choice: OdometryChoice,
    make: impl Fn() -> Box<dyn Localizer>,
) -> (Output, Output) {
    let cfg = config(s);
    let (_, odometry) = odometry_stream(s, choice, &cfg.inekf).unwrap();
    let mut w = PoseWriter::new(Vec::new()).unwrap();
    let mut shares = Vec::new();
    run(
        make().as_mut(),
        &odometry,
        &s.landmarks,
        cfg.localize.output_hz,
        |r| w.write(r),
        |f| shares.push(f),
    )
    .unwrap();
    let before = (w.finish().unwrap(), shares);
    let mut w = PoseWriter::new(Vec::new()).unwrap();
    let mut shares = Vec::new();
    run_scenario_with(
        s,
        choice,
        &cfg.inekf,
        cfg.localize.output_hz,
        make().as_mut(),
        |r| w.write(r),
        |f| shares.push(f),
    )
    .unwrap();
    (before, (w.finish().unwrap(), shares))
}

fn scenario(duration: f64) -> Scenario {
    generate(&SimOptions {
        trajectory: TrajectoryKind::Tour,
        duration: Some(duration),
        noise: VisionNoise::PaperReal,
        ..SimOptions::default()
    })
    .unwrap()
}

#[test]
fn same_rows_as_odometry_stream_then_run() {
    // 40 s at 500 Hz: 20,001 InEKF samples, more than the chunks in flight hold
    let s = scenario(40.0);
    assert!(!s.imu.is_empty() && !s.odometry.is_empty());
    let cfg = config(&s);
    for choice in [
        OdometryChoice::Auto,
        OdometryChoice::Inekf,
        OdometryChoice::Records,
    ] {
        let (before, after) = both_ways(&s, choice, || {
            Box::new(ClapLocalizer::new(&cfg, s.header.initial_pose).unwrap())
        });
        assert!(before.0.len() > 100_000, "{}", before.0.len());
        assert!(before.0 == after.0, "{choice:?}: the CSVs differ");
        assert_eq!(before.1, after.1, "{choice:?}: progress");
        let (before, after) = both_ways(&s, choice, || {
            Box::new(DeadReckoning::new(s.header.initial_pose))
        });
        assert!(
            before.0 == after.0,
            "{choice:?}: dead reckoning CSVs differ"
        );
    }
}

#[test]
fn an_output_error_stops_the_run() {
    let s = scenario(40.0);
    let cfg = config(&s);
    for choice in [OdometryChoice::Inekf, OdometryChoice::Records] {
        let mut dead = DeadReckoning::new(s.header.initial_pose);
        let mut rows = 0;
        let e = run_scenario_with(
            &s,
            choice,
            &cfg.inekf,
            cfg.localize.output_hz,
            &mut dead,
            |_| {
                rows += 1;
                if rows == 10 {
                    Err(io::Error::other("disk full"))
                } else {
                    Ok(())
                }
            },
            |_| {},
        )
        .unwrap_err();
        assert!(
            matches!(&e, RunError::Output(io) if io.to_string() == "disk full"),
            "{e:?}"
        );
        assert_eq!(rows, 10, "{choice:?}: no row after the error");
    }
}

#[test]
fn a_missing_source_is_an_error_before_any_row() {
    let mut s = scenario(2.0);
    s.kinematics.clear();
    let cfg = config(&s);
    let e = choose_source(&s, OdometryChoice::Inekf).unwrap_err();
    assert!(e.contains("no imu and kinematics records"), "{e}");
    assert_eq!(
        choose_source(&s, OdometryChoice::Auto),
        Ok(OdometrySource::Records)
    );
    s.odometry.clear();
    let mut dead = DeadReckoning::new(None);
    let mut rows = 0;
    let e = run_scenario_with(
        &s,
        OdometryChoice::Auto,
        &cfg.inekf,
        cfg.localize.output_hz,
        &mut dead,
        |_| {
            rows += 1;
            Ok(())
        },
        |_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("no odometry records"), "{e}");
    assert_eq!(rows, 0);
}

#[test]
fn ten_hz_odometry_records_give_rows_at_the_output_rate() {
    // the 100 Hz records thinned to every tenth: 10 Hz odometry
    let mut s = scenario(20.0);
    s.imu.clear();
    s.odometry = s.odometry.iter().step_by(10).copied().collect();
    let mut cfg = config(&s);
    for hz in [100.0, 200.0] {
        cfg.localize.output_hz = hz;
        for clap in [false, true] {
            let mut localizer: Box<dyn Localizer> = if clap {
                Box::new(ClapLocalizer::new(&cfg, s.header.initial_pose).unwrap())
            } else {
                Box::new(DeadReckoning::new(s.header.initial_pose))
            };
            let mut rows = Vec::new();
            run_scenario_with(
                &s,
                OdometryChoice::Records,
                &cfg.inekf,
                hz,
                localizer.as_mut(),
                |r| {
                    rows.push(r.pose_row());
                    Ok(())
                },
                |_| {},
            )
            .unwrap();
            let span = s.odometry.last().unwrap().t - s.odometry[0].t;
            assert_eq!(rows.len(), (span * hz).round() as usize + 1, "{hz} Hz");
            assert!(
                rows.windows(2)
                    .all(|w| w[1].t > w[0].t && w[1].t - w[0].t < 1.0 / hz + 1e-6),
                "{hz} Hz"
            );
            let m = claploc_eval::evaluate(&s.truth, &rows);
            assert!((m.output_hz - hz).abs() < 0.5, "{hz} Hz: {m:?}");
            assert!(m.pos_mae_m.is_finite(), "{m:?}");
        }
    }
}

//! Reset records of a scenario in the offline run (`claploc localize`'s
//! path, `run_scenario_with`): each goes to the CLAP pipeline's fusion and
//! verifier nodes as the live processes take `claploc/reset`, at its own
//! time: a `set_pose` puts the fused pose there (counted in `resets`),
//! an `own_half` re-initialises it (in the own half); without the records the same run is
//! untouched. The records survive a save and a load.

use claploc_geometry::Pose;
use claploc_offline::{ClapLocalizer, OdometryChoice, Row, run_scenario_with};
use claploc_sim::{SimOptions, TrajectoryKind, generate};
use rt_config::Config;
use scenario::{Record, Scenario};
use shared_types::{Pose2d, ResetRequest, reset_kind};

fn rows(s: &Scenario, config: &Config) -> Vec<Row> {
    let mut clap = ClapLocalizer::new(config, s.header.initial_pose).unwrap();
    let mut out = Vec::new();
    run_scenario_with(
        s,
        OdometryChoice::Records,
        &config.inekf,
        config.localize.output_hz,
        &mut clap,
        |r| {
            out.push(*r);
            Ok(())
        },
        |_| {},
    )
    .unwrap();
    out
}

fn with_resets(s: &Scenario, resets: &[(f64, ResetRequest)]) -> Scenario {
    let mut out = Scenario::new(s.header.clone());
    let mut records = s.records();
    for (t, request) in resets {
        let at = records.partition_point(|r| r.t() <= *t);
        records.insert(
            at,
            Record::Reset {
                t: *t,
                request: *request,
            },
        );
    }
    for r in records {
        out.push(r);
    }
    out
}

#[test]
fn reset_records_move_the_offline_pose_at_their_time() {
    let s = generate(&SimOptions {
        seed: 4,
        trajectory: TrajectoryKind::Tour,
        duration: Some(12.0),
        raw_imu: false,
        ..SimOptions::default()
    })
    .unwrap();
    let config = Config {
        field: rt_config::FieldConfig::from_dimensions(&s.header.field),
        ..Config::default()
    };
    let placed = Pose::new(-2.0, 1.5, 0.5);
    let t0 = 5.0;
    let t1 = 9.0;
    let with = with_resets(
        &s,
        &[
            (
                t0,
                ResetRequest::set_pose(Pose2d::from(placed), [0.01, 0.01, 0.01]),
            ),
            (t1, ResetRequest::of_kind(reset_kind::OWN_HALF)),
        ],
    );
    assert_eq!(with.resets.len(), 2);
    // through a file: the records are read back as written
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("resets.jsonl");
    with.save(&path).unwrap();
    let loaded = Scenario::load(&path).unwrap();
    assert_eq!(loaded, with);

    let plain = rows(&s, &config);
    let reset = rows(&loaded, &config);
    assert_eq!(plain.len(), reset.len());
    // before the first reset: the same rows, bit for bit
    let before = plain.iter().take_while(|r| r.t < t0).count();
    assert!(before > 100);
    assert_eq!(plain[..before], reset[..before]);
    assert!(plain.iter().all(|r| r.out.resets == 0));
    // the first row at the reset: at the placed pose, counted
    let first = &reset[before];
    assert!(
        first.out.pose.distance(&placed) < 0.1,
        "{:?} after a reset to {placed:?}",
        first.out.pose
    );
    assert_eq!(first.out.resets, 1, "{first:?}");
    assert!(
        plain[before].out.pose.distance(&placed) > 1.0,
        "the run without the record is elsewhere"
    );
    // the own-half reset at t1: counted, bootstrapped again in the own half
    let at_t1 = reset.iter().find(|r| r.t >= t1).unwrap();
    assert_eq!(at_t1.out.resets, 2, "{at_t1:?}");
    assert!(at_t1.out.pose.x < 0.0, "{at_t1:?}");
}

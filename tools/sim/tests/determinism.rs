//! Same seed, same bytes; the real-time stepping API equals the file writer.

use claploc_sim::{SimOptions, Simulator, TrajectoryKind};
use scenario::{Record, Scenario};

fn bytes(opts: &SimOptions) -> Vec<u8> {
    let sim = Simulator::new(opts.clone()).unwrap();
    claploc_sim::write_scenario(sim, Vec::new()).unwrap()
}

fn busy() -> SimOptions {
    SimOptions {
        trajectory: TrajectoryKind::Kidnap,
        duration: Some(40.0),
        outlier_ratio: 0.8,
        neighbour_field: true,
        bystanders: 4,
        fall_at: Some(30.0),
        fall_heading_change: 0.4,
        ..SimOptions::default()
    }
}

/// The busy scenario with every real-robot effect on.
fn realistic() -> SimOptions {
    SimOptions {
        outlier_ratio: 0.2,
        ..busy().realistic()
    }
}

#[test]
fn same_seed_gives_a_byte_identical_file() {
    for opts in [busy(), realistic()] {
        let a = bytes(&opts);
        assert_eq!(a, bytes(&opts));
        let other = bytes(&SimOptions { seed: 2, ..opts });
        assert_ne!(a, other);
    }
}

#[test]
fn the_effects_change_the_file_and_only_the_records_they_model() {
    let plain = claploc_sim::generate(&busy()).unwrap();
    let camera = claploc_sim::generate(&busy().realistic_camera()).unwrap();
    let odometry = claploc_sim::generate(&busy().realistic_odometry()).unwrap();
    // camera effects: no change to the legs; odometry effects: none to the camera
    assert_eq!(camera.kinematics.len(), plain.kinematics.len());
    assert!(camera.landmarks != plain.landmarks);
    assert!(odometry.landmarks == plain.landmarks && odometry.truth == plain.truth);
    assert!(odometry.imu != plain.imu && odometry.kinematics != plain.kinematics);
    assert!(odometry.odometry != plain.odometry);
}

#[test]
fn stepping_in_real_time_gives_the_file_records() {
    stepping_matches_the_file(busy());
    stepping_matches_the_file(realistic());
}

fn stepping_matches_the_file(opts: SimOptions) {
    let file = Scenario::from_reader(&bytes(&opts)[..], "mem").unwrap();
    let mut sim = Simulator::new(opts).unwrap();
    let mut records: Vec<Record> = Vec::new();
    // uneven wall-clock steps, as a live loop would call it
    let mut t = 0.0;
    let mut i = 0u32;
    while !sim.finished() {
        t += [0.0013, 0.01, 0.0371, 0.002][(i % 4) as usize];
        i += 1;
        let before = records.len();
        sim.advance_to(t, &mut |r| records.push(r.clone()));
        assert!(records[before..].iter().all(|r| r.t() <= t));
    }
    assert!(records.windows(2).all(|w| w[0].t() <= w[1].t()));
    let from_file = file.records();
    assert_eq!(records.len(), from_file.len());
    if let Some(i) = (0..records.len()).find(|&i| records[i] != from_file[i]) {
        panic!(
            "record {i} differs:\n stepped {:?}\n file    {:?}",
            records[i], from_file[i]
        );
    }
    assert_eq!(sim.header(), file.header);
}

#[test]
fn header_carries_field_pose_and_description() {
    let s = claploc_sim::generate(&SimOptions {
        field: "kid-size".into(),
        duration: Some(3.0),
        ..SimOptions::default()
    })
    .unwrap();
    assert_eq!(s.header.field_name, "kid-size");
    let p = s.header.initial_pose.unwrap();
    assert_eq!(p, s.truth[0].pose);
    assert!(s.header.description.contains("trajectory box"));
    assert_eq!(s.odometry[0].pose, claploc_geometry::Pose::IDENTITY);
    let s = claploc_sim::generate(&SimOptions {
        initial_pose: false,
        raw_imu: false,
        duration: Some(3.0),
        ..SimOptions::default()
    })
    .unwrap();
    assert!(s.header.initial_pose.is_none() && s.imu.is_empty() && s.kinematics.is_empty());
    assert_eq!(s.truth.len(), 301);
    assert_eq!(s.odometry.len(), 301);
}

#[test]
fn bad_options_are_clear_errors() {
    let e = Simulator::new(SimOptions {
        speed: -1.0,
        ..SimOptions::default()
    })
    .err()
    .unwrap();
    assert_eq!(e.option, "speed");
    let e = Simulator::new(SimOptions {
        field: "mini".into(),
        ..SimOptions::default()
    })
    .err()
    .unwrap();
    assert!(e.to_string().contains("unknown field"));
    let e = Simulator::new(SimOptions {
        truth_hz: 300,
        ..SimOptions::default()
    })
    .err()
    .unwrap();
    assert!(e.to_string().contains("divide"));
}

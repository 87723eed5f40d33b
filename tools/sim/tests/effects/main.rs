//! The real-robot effects (docs/simulator-effects.md) each do what their
//! model says: measured on the records, against the same run without them.

use claploc_geometry::{Pose, wrap_angle};
use claploc_sim::{GyroScale, SimOptions, Simulator, TrajectoryKind};
use scenario::{Observation, Scenario};

mod camera;
/// Noiseless, truth at every tick.
fn exact(kind: TrajectoryKind, duration: f64) -> SimOptions {
    SimOptions {
        trajectory: kind,
        duration: Some(duration),
        truth_hz: 500,
        ..SimOptions::default()
    }
    .noiseless()
}

fn run(opts: &SimOptions) -> Scenario {
    claploc_sim::generate(opts).unwrap()
}

fn truth_at(s: &Scenario, t: f64) -> Pose {
    let i = s.truth.partition_point(|p| p.t < t - 1e-9);
    assert!((s.truth[i].t - t).abs() < 1e-9, "no truth at {t}");
    s.truth[i].pose
}

/// Planar distance walked by the truth.
fn truth_distance(s: &Scenario) -> f64 {
    s.truth
        .windows(2)
        .map(|w| (w[1].pose.x - w[0].pose.x).hypot(w[1].pose.y - w[0].pose.y))
        .sum()
}

/// Leg odometry: the body's planar travel between ticks from the feet in
/// contact at both (the true heading rotates them into the world, so
/// only what the legs measure enters), mean over those feet.
fn leg_distance(s: &Scenario) -> f64 {
    let mut total = 0.0;
    for (w, tr) in s.kinematics.windows(2).zip(s.truth.windows(2)) {
        assert!((w[0].t - tr[0].t).abs() < 1e-9);
        let (a, b) = (tr[0].pose.theta, tr[1].pose.theta);
        let mut sum = [0.0; 2];
        let mut n = 0.0;
        for f0 in w[0].feet.iter().filter(|f| f.contact) {
            if let Some(f1) = w[1].feet.iter().find(|f| f.id == f0.id && f.contact) {
                let p0 = Pose::new(0.0, 0.0, a).transform_point([f0.pos[0], f0.pos[1]]);
                let p1 = Pose::new(0.0, 0.0, b).transform_point([f1.pos[0], f1.pos[1]]);
                sum[0] += p0[0] - p1[0];
                sum[1] += p0[1] - p1[1];
                n += 1.0;
            }
        }
        if n > 0.0 {
            total += (sum[0] / n).hypot(sum[1] / n);
        }
    }
    total
}

fn odometry_distance(s: &Scenario) -> f64 {
    s.odometry
        .windows(2)
        .map(|w| (w[1].pose.x - w[0].pose.x).hypot(w[1].pose.y - w[0].pose.y))
        .sum()
}

/// Total heading change of a pose series, unwrapped.
fn turned(poses: impl Iterator<Item = Pose>) -> f64 {
    let mut last: Option<f64> = None;
    let mut total = 0.0;
    for p in poses {
        if let Some(l) = last {
            total += wrap_angle(p.theta - l);
        }
        last = Some(p.theta);
    }
    total
}

#[test]
fn systematic_slip_makes_leg_odometry_over_read_by_its_share_and_leaves_truth_and_imu() {
    let base = exact(TrajectoryKind::C, 90.0);
    let clean = run(&base);
    let f = 0.05;
    let slip = run(&SimOptions {
        slip_backward: f,
        ..base.clone()
    });
    // the truth and the IMU do not know about the feet
    assert!(slip.truth == clean.truth && slip.imu == clean.imu);
    assert!(slip.kinematics != clean.kinematics);
    let truth = truth_distance(&clean);
    let clean_legs = leg_distance(&clean) / truth;
    assert!((clean_legs - 1.0).abs() < 1e-3, "without slip {clean_legs}");
    let ratio = leg_distance(&slip) / truth;
    assert!(
        (ratio - (1.0 + f)).abs() < 0.003,
        "legs read {ratio} x the distance, expected {}",
        1.0 + f
    );
    // the odometry records carry the same error
    let odom = odometry_distance(&slip) / truth_distance(&slip);
    assert!((odom - (1.0 + f)).abs() < 0.003, "odometry {odom}");
    assert!((odometry_distance(&clean) / truth - 1.0).abs() < 1e-3);
}

#[test]
fn random_slip_moves_each_stance_foot_by_its_sigma_in_the_world() {
    let sigma = 0.01;
    let s = run(&SimOptions {
        slip_random: sigma,
        ..exact(TrajectoryKind::Zigzag, 200.0)
    });
    // world position of each contact foot from landing to lift-off
    let mut slides: Vec<[f64; 2]> = Vec::new();
    for id in 0..2u8 {
        let mut start: Option<[f64; 2]> = None;
        let mut last = [0.0; 2];
        for (k, tr) in s.kinematics.iter().zip(&s.truth) {
            let f = k.feet.iter().find(|f| f.id == id).unwrap();
            let w = tr.pose.transform_point([f.pos[0], f.pos[1]]);
            match (f.contact, start) {
                (true, None) => start = Some(w),
                (true, Some(_)) => last = w,
                (false, Some(s0)) => {
                    slides.push([last[0] - s0[0], last[1] - s0[1]]);
                    start = None;
                }
                (false, None) => {}
            }
        }
    }
    assert!(slides.len() > 350, "{} stances", slides.len());
    let n = slides.len() as f64;
    for axis in 0..2 {
        let rms = (slides.iter().map(|d| d[axis] * d[axis]).sum::<f64>() / n).sqrt();
        assert!(
            (rms / sigma - 1.0).abs() < 0.12,
            "axis {axis}: rms slide {rms} m, sigma {sigma}"
        );
    }
}

#[test]
fn leg_scale_error_scales_every_reported_foot() {
    let base = exact(TrajectoryKind::Box, 20.0);
    let clean = run(&base);
    let e = 0.02;
    let scaled = run(&SimOptions {
        kinematics_scale_error: e,
        ..base
    });
    assert!(scaled.imu == clean.imu);
    for (a, b) in scaled.kinematics.iter().zip(&clean.kinematics) {
        for (fa, fb) in a.feet.iter().zip(&b.feet) {
            assert_eq!(fa.contact, fb.contact);
            for i in 0..3 {
                assert!((fa.pos[i] - (1.0 + e) * fb.pos[i]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn gyro_scale_error_scales_the_integrated_rate_on_each_axis() {
    let base = SimOptions {
        sway_roll: 3f64.to_radians(),
        sway_pitch: 2f64.to_radians(),
        ..exact(TrajectoryKind::Tour, 120.0)
    };
    let clean = run(&base);
    let s = [0.01, -0.02, 0.03];
    let opts = SimOptions {
        gyro_scale_error: GyroScale::PerAxis(s),
        ..base.clone()
    };
    let scaled = run(&opts);
    for (i, si) in s.iter().enumerate() {
        let a: f64 = scaled.imu.iter().map(|r| r.gyro[i].abs()).sum();
        let b: f64 = clean.imu.iter().map(|r| r.gyro[i].abs()).sum();
        assert!(b > 1.0, "axis {i} hardly turns");
        assert!(((a / b) - (1.0 + si)).abs() < 1e-9, "axis {i}: {}", a / b);
    }
    // against the truth: the integrated yaw rate is (1 + s_z) times the heading change
    let yaw: f64 = scaled.imu.iter().map(|r| r.gyro[2] * 0.002).sum();
    let truth = turned(scaled.truth.iter().map(|p| p.pose));
    assert!(truth.abs() > 6.0, "tour turns {truth} rad");
    assert!((yaw / truth - (1.0 + s[2])).abs() < 2e-3, "{}", yaw / truth);
    // the odometry records turn the same way
    let odom = turned(scaled.odometry.iter().map(|p| p.pose));
    assert!(
        (odom / truth - (1.0 + s[2])).abs() < 2e-3,
        "{}",
        odom / truth
    );
    // drawn from the seed: per axis, within +-50 % of the typical magnitude
    let drawn = |seed| {
        Simulator::new(SimOptions {
            seed,
            gyro_scale_error: GyroScale::Typical(0.01),
            ..base.clone()
        })
        .unwrap()
        .gyro_scale_error()
    };
    let d = drawn(1);
    assert_eq!(d, drawn(1));
    assert_ne!(d, drawn(2));
    assert!(
        d.iter().all(|x| (0.005..=0.015).contains(&x.abs())),
        "{d:?}"
    );
    assert!(d[0] != d[1] && d[1] != d[2]);
}

/// The bias walk's per-tick increments on the z axis (the gyro minus the
/// same run's without the walk), with their times.
fn walk_increments(opts: &SimOptions) -> Vec<(f64, f64)> {
    let clean = run(&SimOptions {
        gyro_bias_walk: 0.0,
        ..opts.clone()
    });
    let walked = run(opts);
    let b: Vec<f64> = walked
        .imu
        .iter()
        .zip(&clean.imu)
        .map(|(a, c)| a.gyro[2] - c.gyro[2])
        .collect();
    b.windows(2)
        .zip(&walked.imu)
        .map(|(w, r)| (r.t, w[1] - w[0]))
        .collect()
}

fn rms(x: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for v in x {
        s += v * v;
        n += 1.0;
    }
    (s / n).sqrt()
}

#[test]
fn gyro_bias_walks_at_its_rate_and_faster_after_impacts_and_while_warming_up() {
    let q = 1e-3;
    let base = SimOptions {
        gyro_bias_walk: q,
        ..exact(TrajectoryKind::Box, 60.0)
    };
    // no boost: increments of q sqrt(dt)
    let inc = walk_increments(&base);
    let r = rms(inc.iter().map(|x| x.1)) / (q * 0.002f64.sqrt());
    assert!((r - 1.0).abs() < 0.03, "{r}");
    // boosted 5x for 0.1 s after each foot strike, for the first 10 s, and
    // through a fall (1 s of falling) until 0.1 s after the ground hit
    let opts = SimOptions {
        gyro_bias_walk_boost: 5.0,
        gyro_bias_walk_boost_time: 0.1,
        imu_warmup: 10.0,
        fall_at: Some(30.0),
        ..base
    };
    let s = run(&opts);
    let mut landings: Vec<f64> = Vec::new();
    for w in s.kinematics.windows(2) {
        for f in &w[1].feet {
            let before = w[0].feet.iter().find(|g| g.id == f.id).unwrap();
            if f.contact && !before.contact {
                landings.push(w[1].t);
            }
        }
    }
    assert!(landings.len() > 50, "{} landings", landings.len());
    // the fall: the first tick with no foot on the ground (limp)
    let fall = s
        .kinematics
        .iter()
        .find(|k| k.feet.iter().all(|f| !f.contact))
        .map(|k| k.t)
        .unwrap();
    let falling = |t: f64| t >= fall && t < fall + 1.05;
    let inc = walk_increments(&opts);
    let after_strike = |t: f64| {
        landings
            .iter()
            .any(|&l| t >= l - 1e-9 && t < l + 0.1 - 1e-9)
            || (t > fall - 0.01 && t < fall + 1.2)
    };
    let sd = q * 0.002f64.sqrt();
    let warm = rms(inc.iter().filter(|x| x.0 < 10.0).map(|x| x.1)) / sd;
    let strikes = rms(inc
        .iter()
        .filter(|x| x.0 > 10.0 && after_strike(x.0))
        .map(|x| x.1))
        / sd;
    let quiet = rms(inc
        .iter()
        .filter(|x| x.0 > 10.0 && !after_strike(x.0))
        .map(|x| x.1))
        / sd;
    assert!((warm / 5.0 - 1.0).abs() < 0.05, "warm-up {warm}");
    let fallen = rms(inc.iter().filter(|x| falling(x.0)).map(|x| x.1)) / sd;
    assert!((fallen / 5.0 - 1.0).abs() < 0.12, "falling {fallen}");
    assert!(
        (strikes / 5.0 - 1.0).abs() < 0.08,
        "after strikes {strikes}"
    );
    assert!((quiet - 1.0).abs() < 0.05, "quiet {quiet}");
}

#[test]
fn realistic_turns_every_effect_on_and_noiseless_turns_them_off() {
    let r = SimOptions::default().realistic();
    assert!(r.walking_errors());
    assert!(r.slip_random > 0.0 && r.slip_backward > 0.0);
    assert!(r.kinematics_scale_error != 0.0 && !r.gyro_scale_error.is_none());
    assert!(r.gyro_bias_walk > 0.0 && r.gyro_bias_walk_boost > 1.0 && r.imu_warmup > 0.0);
    assert!(r.frame_latency > 0.0 && r.frame_latency_jitter > 0.0);
    assert!(r.range_scale_error != 0.0 && r.bearing_offset != 0.0);
    assert!(r.correlated_noise > 0.0 && r.sway_roll > 0.0 && r.sway_pitch > 0.0);
    assert!(r.other_robots > 0);
    assert_eq!((r.odom_scale_error, r.odom_yaw_drift), (0.0, 0.0));
    r.validate().unwrap();
    let n = r.noiseless();
    assert!(!n.walking_errors());
    assert_eq!(n.other_robots, 0);
    assert_eq!(n.correlated_noise, 0.0);
    let d = SimOptions::default();
    assert!(!d.walking_errors());
    // the header says which effects are on
    let s = Simulator::new(SimOptions {
        duration: Some(1.0),
        ..SimOptions::default().realistic()
    })
    .unwrap();
    let text = s.header().description;
    for word in [
        "foot slip",
        "gyro bias walk",
        "frame latency",
        "other robots",
    ] {
        assert!(text.contains(word), "{word}: {text}");
    }
}

#[test]
fn bad_effect_options_name_the_option() {
    let bad = |o: SimOptions| Simulator::new(o).err().unwrap().option;
    let d = SimOptions::default;
    assert_eq!(
        bad(SimOptions {
            frame_latency_jitter: 0.03,
            ..d()
        }),
        "frame_latency_jitter"
    );
    assert_eq!(
        bad(SimOptions {
            gyro_bias_walk_boost: 0.5,
            ..d()
        }),
        "gyro_bias_walk_boost"
    );
    assert_eq!(
        bad(SimOptions {
            gyro_scale_error: GyroScale::PerAxis([0.0, f64::NAN, 0.0]),
            ..d()
        }),
        "gyro_scale_error"
    );
    assert_eq!(
        bad(SimOptions {
            slip_random: -0.1,
            ..d()
        }),
        "slip_random"
    );
}

#[test]
fn other_robots_change_no_random_draw_of_what_stays_in_view() {
    // noise, misses and correlated noise on: every detection of the frame
    // without robots is either hidden or the same to the bit
    let base = SimOptions {
        duration: Some(120.0),
        trajectory: TrajectoryKind::Tour,
        max_landmarks: 100,
        correlated_noise: 0.02,
        ..SimOptions::default()
    };
    let clean = run(&base);
    let s = run(&SimOptions {
        other_robots: 4,
        robot_false_detection: 0.5,
        ..base
    });
    let (mut same, mut hidden, mut extra) = (0, 0, 0);
    for (a, b) in s.landmarks.iter().zip(&clean.landmarks) {
        for o in &b.observations {
            if a.observations.contains(o) {
                same += 1;
            } else {
                hidden += 1;
            }
        }
        let new: Vec<&Observation> = a
            .observations
            .iter()
            .filter(|o| !b.observations.contains(o))
            .collect();
        assert!(new.len() <= 4, "t {}: {} new detections", a.t, new.len());
        assert!(
            new.iter()
                .all(|o| matches!(o.label, shared_types::Label::X | shared_types::Label::T))
        );
        extra += new.len();
    }
    assert!(same > 10 * hidden, "same {same}, hidden {hidden}");
    assert!(
        hidden > 0 && extra > 50,
        "hidden {hidden}, robots' feet {extra}"
    );
}

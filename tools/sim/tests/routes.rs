//! The routes go where their names say, and the odometry errs as configured.

use claploc_geometry::{Pose, angle_diff};
use claploc_sim::{ODOMETRY_SCALE_SPREAD, SimOptions, Simulator, TrajectoryKind};
use rt_config::FieldDimensions;
use scenario::Scenario;

const D: FieldDimensions = FieldDimensions::ADULT_SIZE;

/// One lap, exact data, no raw IMU.
fn one_lap(kind: TrajectoryKind) -> Scenario {
    claploc_sim::generate(
        &SimOptions {
            trajectory: kind,
            laps: 1,
            raw_imu: false,
            ..SimOptions::default()
        }
        .noiseless(),
    )
    .unwrap()
}

fn bounds(s: &Scenario) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in &s.truth {
        for (i, v) in [p.pose.x, p.pose.y].into_iter().enumerate() {
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    (lo, hi)
}

#[test]
fn c_x_and_zigzag_stay_in_the_right_half() {
    let (hl, hw) = (D.length / 2.0, D.width / 2.0);
    for kind in [TrajectoryKind::C, TrajectoryKind::X, TrajectoryKind::Zigzag] {
        let s = one_lap(kind);
        let (lo, hi) = bounds(&s);
        assert!(lo[0] >= 0.0, "{kind:?} enters the left half: x {}", lo[0]);
        assert!(
            hi[0] <= hl && lo[1] >= -hw && hi[1] <= hw,
            "{kind:?}: {lo:?} {hi:?}"
        );
        // and uses it: over half its length and most of its width
        assert!(hi[0] - lo[0] > 0.5 * hl, "{kind:?}: {lo:?} {hi:?}");
        assert!(hi[1] - lo[1] > 0.5 * hw, "{kind:?}: {lo:?} {hi:?}");
        // a whole lap: back where it started
        let (first, last) = (s.truth[0].pose, s.truth.last().unwrap().pose);
        assert!(
            first.distance(&last) < 1e-3,
            "{kind:?}: {first:?} -> {last:?}"
        );
    }
}

#[test]
fn the_tour_covers_both_halves() {
    let s = one_lap(TrajectoryKind::Tour);
    let (lo, hi) = bounds(&s);
    let (hl, hw) = (D.length / 2.0, D.width / 2.0);
    assert!(lo[0] < -0.5 * hl && hi[0] > 0.5 * hl, "{lo:?} {hi:?}");
    assert!(lo[1] < -0.5 * hw && hi[1] > 0.5 * hw, "{lo:?} {hi:?}");
    let left = s.truth.iter().filter(|p| p.pose.x < 0.0).count();
    let share = left as f64 / s.truth.len() as f64;
    assert!(
        (0.3..0.7).contains(&share),
        "{share} of the time in the left half"
    );
}

#[test]
fn the_spin_turns_in_place_at_the_corners_of_its_square() {
    let s = one_lap(TrajectoryKind::Spin);
    let (lo, hi) = bounds(&s);
    let (hl, hw) = (D.length / 2.0, D.width / 2.0);
    // the square x in [0.3, 0.75] hl, |y| <= 0.4 hw (rounded corners inside it)
    let eps = 1e-3;
    assert!(
        lo[0] >= 0.3 * hl - eps && hi[0] <= 0.75 * hl + eps,
        "{lo:?} {hi:?}"
    );
    assert!(
        lo[1] >= -0.4 * hw - eps && hi[1] <= 0.4 * hw + eps,
        "{lo:?} {hi:?}"
    );
    // the heading sweeps a full turn plus the corner at each of 4 corners,
    // standing on its spot while it does
    let mut turned = 0.0;
    let mut spot: Option<Pose> = None;
    let mut spots = 0;
    for w in s.truth.windows(2) {
        let dtheta = angle_diff(w[1].pose.theta, w[0].pose.theta).abs();
        let moved = w[0].pose.distance(&w[1].pose);
        if dtheta > 1e-4 && moved < 1e-9 {
            turned += dtheta;
            match spot {
                Some(p) => assert!(p.distance(&w[1].pose) < 1e-9, "drifts while turning"),
                None => {
                    spot = Some(w[0].pose);
                    spots += 1;
                }
            }
        } else if moved > 1e-6 {
            spot = None;
        }
    }
    let want = 4.0 * (std::f64::consts::TAU + std::f64::consts::FRAC_PI_2);
    assert!(
        (turned - want).abs() < 0.05,
        "turned {turned} in place, want {want}"
    );
    assert_eq!(spots, 4, "turns in place at {spots} spots");
}

/// Path lengths of the odometry and the truth.
fn path_lengths(s: &Scenario) -> (f64, f64) {
    let len = |poses: &mut dyn Iterator<Item = Pose>| {
        let v: Vec<Pose> = poses.collect();
        v.windows(2).map(|w| w[0].distance(&w[1])).sum::<f64>()
    };
    (
        len(&mut s.odometry.iter().map(|o| o.pose)),
        len(&mut s.truth.iter().map(|t| t.pose)),
    )
}

#[test]
fn odometry_scale_error_is_drawn_per_seed_around_the_configured_one() {
    let typical = SimOptions::default().odom_scale_error;
    assert_eq!(typical, 0.03);
    let mut drawn = Vec::new();
    for seed in 1..=8 {
        let opts = SimOptions {
            seed,
            trajectory: TrajectoryKind::C,
            duration: Some(40.0),
            raw_imu: false,
            // only the scale error: no drift, misses or noise elsewhere
            ..SimOptions::default().noiseless()
        };
        let opts = SimOptions {
            odom_scale_error: typical,
            ..opts
        };
        let e = Simulator::new(opts.clone()).unwrap().odometry_scale_error();
        let s = claploc_sim::generate(&opts).unwrap();
        let (odo, truth) = path_lengths(&s);
        assert!(truth > 8.0, "{truth}");
        let ratio = odo / truth;
        // the odometry reports 1 + e times the distance, for this run's e
        assert!(
            (ratio - 1.0 - e).abs() < 1e-9,
            "seed {seed}: {ratio} vs 1 + {e}"
        );
        let (lo, hi) = (
            (1.0 - ODOMETRY_SCALE_SPREAD) * typical,
            (1.0 + ODOMETRY_SCALE_SPREAD) * typical,
        );
        assert!((lo..=hi).contains(&e.abs()), "seed {seed}: {e}");
        assert!(s.header.description.contains(&format!("{e:+.5}")));
        drawn.push(e);
    }
    assert!(drawn.iter().any(|e| *e > 0.0) && drawn.iter().any(|e| *e < 0.0));
    let mean_magnitude = drawn.iter().map(|e| e.abs()).sum::<f64>() / drawn.len() as f64;
    assert!((mean_magnitude - typical).abs() < 0.01, "{drawn:?}");
    assert!(
        drawn.windows(2).all(|w| w[0] != w[1]),
        "a fixed error: {drawn:?}"
    );
    // 0 is no scale error on every seed; the same seed draws the same error
    for seed in [1, 2] {
        let none = SimOptions {
            seed,
            odom_scale_error: 0.0,
            ..SimOptions::default()
        };
        assert_eq!(Simulator::new(none).unwrap().odometry_scale_error(), 0.0);
    }
    let again = Simulator::new(SimOptions::default()).unwrap();
    assert_eq!(again.odometry_scale_error(), drawn[0]);
}

#[test]
fn odometry_heading_drifts_at_the_configured_rate() {
    let drift = 0.002;
    let s = claploc_sim::generate(&SimOptions {
        trajectory: TrajectoryKind::Zigzag,
        duration: Some(120.0),
        raw_imu: false,
        odom_yaw_drift: drift,
        ..SimOptions::default().noiseless()
    })
    .unwrap();
    let first = s.header.initial_pose.unwrap().theta;
    // truth and odometry both at 100 Hz from t = 0: the heading error is
    // the drift times the time, growing, and nothing else
    let mut unwrapped = 0.0;
    let mut last = 0.0;
    for (o, t) in s.odometry.iter().zip(&s.truth) {
        assert!((o.t - t.t).abs() < 1e-12);
        let err = angle_diff(o.pose.theta + first, t.pose.theta);
        unwrapped += angle_diff(err, last);
        last = err;
        assert!(
            (unwrapped - drift * o.t).abs() < 1e-6,
            "t {}: heading error {unwrapped}, want {}",
            o.t,
            drift * o.t
        );
    }
    assert!(unwrapped > 0.2, "{unwrapped}");
}

/// The first truth record after the kidnap's jump, and the scenario.
fn kidnap(kidnap_at: Option<f64>, duration: Option<f64>) -> (f64, Scenario) {
    let s = claploc_sim::generate(
        &SimOptions {
            trajectory: TrajectoryKind::Kidnap,
            kidnap_at,
            duration,
            raw_imu: false,
            ..SimOptions::default()
        }
        .noiseless(),
    )
    .unwrap();
    let w = s
        .truth
        .windows(2)
        .find(|w| w[0].pose.distance(&w[1].pose) > 0.5)
        .expect("a kidnap");
    // picked up standing: still for the second before
    let before: Vec<_> = s
        .truth
        .iter()
        .filter(|p| p.t > w[0].t - 1.0 && p.t <= w[0].t)
        .collect();
    assert!(before.len() >= 100);
    assert!(before.iter().all(|p| p.pose.distance(&w[0].pose) < 1e-9));
    (w[1].t, s)
}

#[test]
fn the_kidnap_happens_at_kidnap_at_and_the_header_says_when() {
    for at in [1.0, 12.3, 30.0, 47.0] {
        let (t, s) = kidnap(Some(at), Some(80.0));
        assert!(
            t >= at - 1e-9 && t < at + 0.0101,
            "--kidnap-at {at}: jump at {t}"
        );
        assert!(
            s.header.description.contains(&format!("kidnap at {at} s")),
            "{}",
            s.header.description
        );
    }
    // default with a duration: half of it
    let (t, s) = kidnap(None, Some(80.0));
    assert!((40.0..40.0101).contains(&t), "{t}");
    assert!(
        s.header
            .description
            .contains("kidnap at 40 s (half the duration)")
    );
    // without: 1 s after the laps (the laps end at rest)
    let (t, s) = kidnap(None, None);
    assert!(s.header.description.contains("1 s after the 3 box laps"));
    let one_lap = SimOptions {
        laps: 3,
        duration: None,
        raw_imu: false,
        ..SimOptions::default()
    }
    .noiseless();
    let boxed = claploc_sim::generate(&one_lap).unwrap();
    // a box run ends with 1 s standing after its laps
    let laps_end = boxed.truth.last().unwrap().t - 1.0;
    assert!(
        (t - (laps_end + 1.0)).abs() < 0.0101,
        "{t} vs laps to {laps_end}"
    );
}

#[test]
fn the_box_passes_inside_the_penalty_area_corners_by_the_rounding() {
    let s = one_lap(TrajectoryKind::Box);
    let r = SimOptions::default().corner_radius;
    let want = r * (2f64.sqrt() - 1.0);
    let hl = D.length / 2.0;
    let (x0, y0) = (hl - D.penalty_area_length, D.penalty_area_width / 2.0);
    for corner in [[hl, -y0], [hl, y0], [x0, y0], [x0, -y0]] {
        let closest = s
            .truth
            .iter()
            .map(|p| (p.pose.x - corner[0]).hypot(p.pose.y - corner[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (closest - want).abs() < 2e-3,
            "{corner:?}: {closest} m, want {want}"
        );
    }
}

/// The truth at `t` (the record at or just after it).
fn truth_at(s: &Scenario, t: f64) -> Pose {
    s.truth.iter().find(|p| p.t >= t - 1e-9).unwrap().pose
}

#[test]
fn the_game_announces_its_resets_where_the_robot_is() {
    use shared_types::reset_kind;
    let opts = SimOptions {
        trajectory: TrajectoryKind::Game,
        raw_imu: false,
        resets: true,
        ..SimOptions::default()
    }
    .noiseless();
    let s = claploc_sim::generate(&opts).unwrap();
    let (hl, hw) = (D.length / 2.0, D.width / 2.0);
    let r = &s.resets;
    let kinds: Vec<(u32, u32)> = r
        .iter()
        .map(|r| (r.request.kind, r.request.count))
        .collect();
    assert_eq!(
        kinds,
        [
            (reset_kind::OWN_HALF, 0),
            (reset_kind::SET_POSE, 1),
            (reset_kind::SET_POSE, 2),
            (reset_kind::OWN_HALF, 0)
        ]
    );
    // INITIAL and after half time: standing on the own half's sidelines
    let first = truth_at(&s, r[0].t);
    let second = truth_at(&s, r[3].t);
    assert!(first.x < 0.0 && (first.y + hw).abs() < 1e-6, "{first:?}");
    assert!(second.x < 0.0 && (second.y - hw).abs() < 1e-6, "{second:?}");
    // SET: at the announced kickoff pose
    let kick = truth_at(&s, r[1].t);
    let k = r[1].request.poses[0];
    assert!(
        kick.distance(&Pose::new(k.x, k.y, k.theta)) < 1e-3,
        "{kick:?} {k:?}"
    );
    assert!(angle_diff(kick.theta, k.theta).abs() < 1e-3);
    // the penalty's end: at one of its two candidates, beside the own
    // penalty mark; the truth jumped there (the penalty) before
    let back = truth_at(&s, r[2].t);
    let x = -(hl - D.penalty_mark_distance);
    assert!(
        r[2].request
            .poses()
            .iter()
            .any(|c| back.distance(&Pose::new(c.x, c.y, c.theta)) < 1e-6
                && angle_diff(back.theta, c.theta).abs() < 1e-6),
        "{back:?} {:?}",
        r[2].request.poses()
    );
    assert!(
        r[2].request
            .poses()
            .iter()
            .all(|c| c.x == x && c.y.abs() == hw)
    );
    // the robot went into the opponent half while playing
    let (_, hi) = bounds(&s);
    assert!(hi[0] > 0.1 * hl, "{hi:?}");
    // without --resets: none
    let quiet = claploc_sim::generate(&SimOptions {
        resets: false,
        ..opts.clone()
    })
    .unwrap();
    assert!(quiet.resets.is_empty());
    assert_eq!(quiet.truth, s.truth);
}

#[test]
fn an_announced_kidnap_places_the_robot_where_it_is_put_down() {
    let s = claploc_sim::generate(
        &SimOptions {
            trajectory: TrajectoryKind::Kidnap,
            duration: Some(20.0),
            raw_imu: false,
            resets: true,
            ..SimOptions::default()
        }
        .noiseless(),
    )
    .unwrap();
    assert_eq!(s.resets.len(), 1);
    let r = &s.resets[0];
    let at = truth_at(&s, r.t);
    let p = r.request.poses[0];
    assert_eq!(r.request.count, 1);
    assert!(
        at.distance(&Pose::new(p.x, p.y, p.theta)) < 1e-6,
        "{at:?} {p:?}"
    );
    // the truth jumped at that tick
    let before = s.truth.iter().rev().find(|q| q.t < r.t).unwrap().pose;
    assert!(before.distance(&at) > 1.0);
}

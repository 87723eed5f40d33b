use super::*;
use claploc_geometry::frame::OdometryPose;

fn filter() -> ParticleFilter {
    ParticleFilter::new(&FusionConfig::default())
}

/// `n` 40 Hz estimates while standing (500 Hz odometry held between them);
/// each update must be taken.
fn standing(f: &mut ParticleFilter, t: &mut f64, n: usize, m: impl Fn(usize) -> Measurement) {
    for i in 0..n {
        for _ in 0..12 {
            *t += 0.002;
            f.predict(*t, &OdometryPose::origin());
        }
        assert!(f.update(&m(i)));
    }
}

/// 40 Hz estimates at `pose` while standing (odometry held), `n` of them.
fn estimates_at(f: &mut ParticleFilter, t: &mut f64, pose: impl Fn(usize) -> Pose, n: usize) {
    standing(f, t, n, |i| Measurement {
        pose: pose(i),
        cov: [0.0025, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0004],
        support: 20,
    });
}

#[test]
fn a_tight_set_off_the_truth_is_reset_by_consistent_estimates() {
    // an odometry error carried a tight set 0.5 m and 0.2 rad away
    let truth = Pose::new(1.0, 1.0, 0.3);
    let mut without = ParticleFilter::new(&FusionConfig {
        sensor_reset_after: 0,
        ..FusionConfig::default()
    });
    let mut with = filter();
    let mut t = 0.0;
    for f in [&mut without, &mut with] {
        f.reset(&Pose::new(1.4, 0.7, 0.1), Some((0.02, 0.005)));
        f.predict(0.0, &OdometryPose::origin());
        estimates_at(f, &mut t, |_| truth, 30);
    }
    // the robust likelihood alone takes every correct estimate for an outlier
    assert!(without.estimate().pose.distance(&truth) > 0.4);
    assert_eq!(without.sensor_resets(), 0);
    // sensor resetting brings it back within 0.75 s (the run must span
    // `sensor_reset_min_s`, 0.5 s)
    let e = with.estimate().pose;
    assert!(
        e.distance(&truth) < 0.05 && e.heading_error(&truth) < 0.03,
        "{e:?}"
    );
    assert!(with.sensor_resets() >= 1);
}

#[test]
fn flickering_wrong_estimates_do_not_reset_the_set() {
    // estimates that jump between two wrong poses (a wrong pile seen on
    // and off) are not alike from one to the next: no sensor reset
    let truth = Pose::new(1.0, 1.0, 0.3);
    let mut f = filter();
    f.reset(&truth, Some((0.02, 0.005)));
    f.predict(0.0, &OdometryPose::origin());
    let mut t = 0.0;
    let wrong = [Pose::new(2.0, 1.0, 0.3), Pose::new(1.0, 0.0, 0.9)];
    estimates_at(&mut f, &mut t, |i| wrong[i % 2], 20);
    assert_eq!(f.sensor_resets(), 0);
    assert!(f.estimate().pose.distance(&truth) < 0.05);
}

#[test]
fn errors_in_the_gaits_rhythm_do_not_reset_the_set() {
    // a torso pitching with each 0.5 s step, seen through a monocular
    // ground projection: every fix is 0.3 m off one way for a quarter of a
    // second, then the other way; such runs never span
    // `sensor_reset_min_s`, while the same offset held for 0.6 s does
    let truth = Pose::new(1.0, 1.0, 0.3);
    let run = |hold: usize, n: usize| {
        let mut f = filter();
        f.reset(&truth, Some((0.02, 0.005)));
        f.predict(0.0, &OdometryPose::origin());
        let mut t = 0.0;
        estimates_at(
            &mut f,
            &mut t,
            |i| {
                let side = if (i / hold).is_multiple_of(2) {
                    0.3
                } else {
                    -0.3
                };
                Pose::new(truth.x + side, truth.y, truth.theta)
            },
            n,
        );
        f
    };
    let gait = run(10, 80);
    assert_eq!(gait.sensor_resets(), 0);
    assert!(gait.estimate().pose.distance(&truth) < 0.05);
    assert!(run(24, 24).sensor_resets() >= 1);
}

#[test]
fn a_run_of_one_pair_estimates_does_not_reset_the_set() {
    // two landmarks, one pair: a false pile can repeat for a few frames
    // (a mis-association that the next frames keep); it is not trusted
    // over the whole set, while the same run with a real pile's support is
    let truth = Pose::new(1.0, 1.0, 0.3);
    let wrong = Pose::new(1.0, 0.8, 0.0);
    let run = |support: u32| {
        let mut f = filter();
        f.reset(&truth, Some((0.02, 0.005)));
        f.predict(0.0, &OdometryPose::origin());
        let mut t = 0.0;
        standing(&mut f, &mut t, 24, |_| Measurement {
            pose: wrong,
            cov: [0.0025, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0004],
            support,
        });
        f
    };
    let few = run(1);
    assert_eq!(few.sensor_resets(), 0);
    assert!(few.estimate().pose.distance(&truth) < 0.05);
    assert!(run(3).sensor_resets() >= 1);
}

#[test]
fn follows_odometry_after_a_reset() {
    let mut f = filter();
    f.reset(&Pose::new(1.0, 2.0, 0.5), Some((1e-9, 1e-9)));
    let mut odo = OdometryPose::new(10.0, 10.0, -1.0);
    f.predict(0.0, &odo);
    for k in 1..=100 {
        odo = odo * Motion::from_pose(Pose::new(0.01, 0.0, 0.0));
        f.predict(k as f64 * 0.01, &odo);
    }
    let e = f.estimate();
    let expect = Pose::new(1.0, 2.0, 0.5).compose(&Pose::new(1.0, 0.0, 0.0));
    assert!(e.pose.distance(&expect) < 0.05, "{:?}", e.pose);
    assert!(e.cov[0] > 0.0 && e.cov[8] > 0.0);
}

#[test]
fn measurements_pull_the_estimate_and_outliers_do_not_wipe_it() {
    let mut f = filter();
    f.reset(&Pose::new(0.0, 0.0, 0.0), Some((0.5, 0.2)));
    let truth = Pose::new(0.3, -0.2, 0.1);
    let m = Measurement {
        pose: truth,
        cov: [0.0025, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0004],
        support: 20,
    };
    // standing still: 40 Hz estimates between 500 Hz odometry samples
    standing(&mut f, &mut 0.0, 20, |_| m);
    let e = f.estimate();
    assert!(
        e.pose.distance(&truth) < 0.05 && e.pose.heading_error(&truth) < 0.02,
        "{:?}",
        e.pose
    );
    // one wild estimate does not move it far
    let wild = Measurement {
        pose: Pose::new(5.0, 3.0, 2.0),
        ..m
    };
    f.update(&wild);
    assert!(f.estimate().pose.distance(&truth) < 0.1);
    // non-finite input is refused
    let bad = Measurement {
        pose: Pose {
            x: f64::NAN,
            y: 0.0,
            theta: 0.0,
        },
        ..m
    };
    assert!(!f.update(&bad));
    assert!(f.estimate().pose.is_finite());
}

#[test]
fn deterministic_for_a_seed() {
    let run = || {
        let mut f = filter();
        f.reset(&Pose::new(1.0, 1.0, 1.0), None);
        let mut o = OdometryPose::origin();
        for k in 0..50 {
            o = o * Motion::new(0.01, 0.001, 0.01);
            f.predict(k as f64 * 0.002, &o);
            if k % 10 == 0 {
                f.update(&Measurement {
                    pose: Pose::new(1.1, 1.0, 1.0),
                    cov: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
                    support: 5,
                });
            }
        }
        f.estimate()
    };
    assert_eq!(run(), run());
}

#[test]
fn widening_the_heading_after_a_fall() {
    let mut f = filter();
    f.reset(&Pose::new(0.0, 0.0, 0.0), Some((0.01, 0.01)));
    let before = f.estimate().cov[8];
    f.widen_heading();
    assert!(f.estimate().cov[8] > 10.0 * before);
}

/// The penalty return of a kid-size field: the sidelines beside the own
/// penalty mark, facing the field.
fn sidelines() -> [Pose; 2] {
    let h = core::f64::consts::FRAC_PI_2;
    [Pose::new(-3.0, 3.0, -h), Pose::new(-3.0, -3.0, h)]
}

#[test]
fn a_reset_to_candidates_reports_one_of_them_until_estimates_decide() {
    let mut f = filter();
    let c = sidelines();
    f.reset_to_candidates(&c, Some((0.05, 0.02)));
    assert_eq!(f.modes(), 2);
    // half the particles around each; the estimate is one candidate,
    // not the middle of the field between them
    let w = f.mode_weights();
    assert!((w[0] - 0.5).abs() < 1e-9 && (w[1] - 0.5).abs() < 1e-9);
    let e = f.estimate().pose;
    assert!(e.distance(&c[0]) < 0.05, "{e:?}");
    assert!(f.estimate().cov[4] < 0.01, "{:?}", f.estimate().cov);
    // the robot is at the second: its estimates decide for it
    f.predict(0.0, &OdometryPose::origin());
    let mut t = 0.0;
    estimates_at(&mut f, &mut t, |_| c[1], 3);
    assert_eq!(f.modes(), 1);
    let e = f.estimate().pose;
    assert!(
        e.distance(&c[1]) < 0.05 && e.heading_error(&c[1]) < 0.05,
        "{e:?}"
    );
    // every particle is there now: a fresh single reset is not needed
    assert!(f.particles.iter().all(|p| p.mode == 0));
    assert!(
        f.particles
            .iter()
            .all(|p| Pose::new(p.x, p.y, p.theta).distance(&c[1]) < 0.5)
    );
}

#[test]
fn one_candidate_is_a_plain_reset_and_none_changes_nothing() {
    let mut a = filter();
    let mut b = filter();
    let p = Pose::new(1.0, -1.0, 0.5);
    a.reset(&p, None);
    b.reset_to_candidates(&[p], None);
    assert_eq!(a.estimate(), b.estimate());
    assert_eq!(b.modes(), 1);
    b.reset_to_candidates(&[], None);
    assert_eq!(a.estimate(), b.estimate());
    // more than MAX_MODES: the first MAX_MODES
    let many = [Pose::new(0.0, 0.0, 0.0); MAX_MODES + 2];
    b.reset_to_candidates(&many, None);
    assert_eq!(b.modes(), MAX_MODES);
}

#[test]
fn not_initialized_ignores_input() {
    let mut f = filter();
    f.predict(0.0, &OdometryPose::origin());
    f.predict(0.1, &OdometryPose::new(1.0, 0.0, 0.0));
    assert!(!f.update(&Measurement {
        pose: Pose::IDENTITY,
        cov: [0.01; 9],
        support: 3
    }));
    assert!(!f.initialized());
}

#[test]
fn information_inverts_a_positive_definite_covariance_and_refuses_others() {
    // a fit's covariance: the heading correlated with y (lever arm)
    let c = [0.004, 0.001, -0.0005, 0.009, 0.002, 0.0009];
    let i = information(c).expect("positive definite");
    let full = |u: [f64; 6]| [[u[0], u[1], u[2]], [u[1], u[3], u[4]], [u[2], u[4], u[5]]];
    let (a, b) = (full(c), full(i));
    for (r, row) in a.iter().enumerate() {
        for k in 0..3 {
            let p: f64 = row.iter().zip(&b).map(|(x, col)| x * col[k]).sum();
            let want = if r == k { 1.0 } else { 0.0 };
            assert!((p - want).abs() < 1e-9, "({r},{k}) {p}");
        }
    }
    // indefinite (correlation above 1), singular, negative, non-finite
    assert!(information([1.0, 2.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    assert!(information([1.0, 1.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    assert!(information([-1.0, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    assert!(information([f64::NAN, 0.0, 0.0, 1.0, 0.0, 1.0]).is_none());
}

#[test]
fn a_correlated_estimate_pulls_along_its_correlation() {
    // y and heading strongly correlated: a particle off in both, along the
    // correlation, fits better than one off in y alone
    let mut f = filter();
    f.reset(&Pose::new(0.0, 0.0, 0.0), Some((0.3, 0.1)));
    let m = Measurement {
        pose: Pose::new(0.0, 0.0, 0.0),
        cov: [0.001, 0.0, 0.0, 0.0, 0.01, 0.0019, 0.0, 0.0019, 0.0004],
        support: 20,
    };
    standing(&mut f, &mut 0.0, 20, |_| m);
    // the set takes on the estimate's correlation (0.95; a diagonal
    // likelihood would leave it near 0)
    let e = f.estimate();
    let r = e.cov[5] / (e.cov[4] * e.cov[8]).sqrt();
    assert!(r > 0.5, "correlation {r}: {:?}", e.cov);
}

/// A walk along +x at 0.3 m/s for `seconds`: 40 Hz estimates with seeded
/// Gaussian errors (3 cm, 0.5 deg) around the truth, 500 Hz odometry that
/// reads the truth plus, when `lagging`, a sideways velocity error of
/// 0.1 m/s changing sign every 2 s (a leg odometry thrown off by a fast
/// wandering gyro bias). Returns the filter and its mean position error
/// over the second half.
fn walk_with_estimates(cfg: FusionConfig, lagging: bool, seconds: f64) -> (ParticleFilter, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut f = ParticleFilter::new(&cfg);
    let truth = |t: f64| Pose::new(1.0 + 0.3 * t, 2.0, 0.0);
    f.reset(&truth(0.0), Some((0.02, 0.005)));
    f.predict(0.0, &OdometryPose::origin());
    let (mut side, mut err_sum, mut err_n) = (0.0, 0.0, 0);
    let n = (seconds * 500.0) as usize;
    for i in 1..=n {
        let t = i as f64 * 0.002;
        if lagging {
            let sign = if (t / 2.0).floor() as i64 % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            side += sign * 0.1 * 0.002;
        }
        f.predict(t, &OdometryPose::new(0.3 * t, side, 0.0));
        if i % 25 == 0 {
            let p = truth(t);
            let m = Measurement {
                pose: Pose::new(
                    p.x + 0.03 * normal(&mut rng),
                    p.y + 0.03 * normal(&mut rng),
                    0.0087 * normal(&mut rng),
                ),
                cov: [9e-4, 0.0, 0.0, 0.0, 9e-4, 0.0, 0.0, 0.0, 7.6e-5],
                support: 20,
            };
            assert!(f.update(&m));
            if t > seconds / 2.0 {
                err_sum += f.estimate().pose.distance(&p);
                err_n += 1;
            }
        }
    }
    (f, err_sum / err_n as f64)
}

#[test]
fn the_motion_noise_stays_put_on_an_exact_odometry() {
    let (f, err) = walk_with_estimates(FusionConfig::default(), false, 60.0);
    assert!(f.mean_motion_scale() < 1.15, "{}", f.mean_motion_scale());
    assert!(err < 0.02, "{err}");
}

#[test]
fn the_motion_noise_grows_when_the_estimates_keep_pulling_one_way() {
    let off = FusionConfig {
        motion_adapt_s: 0.0,
        ..FusionConfig::default()
    };
    let (fixed, err_fixed) = walk_with_estimates(off, true, 60.0);
    assert_eq!(fixed.mean_motion_scale(), 1.0);
    let (adapted, err) = walk_with_estimates(FusionConfig::default(), true, 60.0);
    assert!(
        adapted.mean_motion_scale() > 1.3,
        "{}",
        adapted.mean_motion_scale()
    );
    assert!(
        adapted.motion_scale() <= FusionConfig::default().motion_adapt_max,
        "{}",
        adapted.motion_scale()
    );
    assert!(err < 0.9 * err_fixed, "{err} against {err_fixed}");
    // a reset starts the test again at factor 1
    let mut f = adapted;
    f.reset(&Pose::new(0.0, 0.0, 0.0), None);
    assert_eq!(f.motion_scale(), 1.0);
}

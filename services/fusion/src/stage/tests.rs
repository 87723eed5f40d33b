use super::*;
use claploc_geometry::frame::OdometryPose;

fn global_at(p: Pose, support: u32) -> GlobalResult {
    GlobalResult {
        centroids: [p, p.mirrored()],
        support: [support, support],
        chosen: 0,
        pooled: 500,
    }
}

fn measurement(p: Pose) -> Measurement {
    Measurement {
        pose: p,
        cov: [0.0009, 0.0, 0.0, 0.0, 0.0009, 0.0, 0.0, 0.0, 0.0001],
        support: 20,
    }
}

#[test]
fn bootstraps_from_a_supported_centroid_only() {
    let cfg = Config::default();
    let mut s = FusionStage::new(&cfg, None);
    assert_eq!(s.prior(), Prior::OwnHalf);
    assert!(s.output().status & pose_status::NOT_LOCALIZED != 0);
    let p = Pose::new(-3.0, 1.0, 0.2);
    assert_eq!(
        s.global(&global_at(p, 5), 0, &OdometryPose::origin()),
        Decision::WeakGlobal
    );
    assert!(s.pose().is_none());
    assert_eq!(
        s.global(&global_at(p, 100), 0, &OdometryPose::origin()),
        Decision::Reset(p)
    );
    let q = s.pose().unwrap();
    assert!(q.distance(&p) < 0.1);
    assert!(s.output().status & pose_status::LOCALIZED != 0);
}

/// Drives `s` over 2 s of odometry (continuing from `odo`) and local
/// estimates of a robot walking from `start`; the outputs along the
/// way and the last odometry pose.
fn drive(
    s: &mut FusionStage,
    t0: f64,
    odo: OdometryPose,
    start: &Pose,
) -> (Vec<StageOutput>, OdometryPose) {
    let (mut odo, mut truth) = (odo, *start);
    let step = Pose::new(0.0006, 0.0, 0.0004);
    let mut out = Vec::new();
    for k in 1..=1000 {
        let t = t0 + k as f64 * 0.002;
        odo = odo * Motion::from_pose(step);
        truth = truth.compose(&step);
        s.odometry(t, &odo, false);
        if k % 25 == 0 {
            s.local(
                t,
                &measurement(Pose::new(truth.x + 0.02, truth.y - 0.01, truth.theta)),
            );
        }
        out.push(s.output());
    }
    (out, odo)
}

#[test]
fn a_placement_starts_over_with_the_same_random_stream() {
    let cfg = Config::default();
    let start = Pose::new(-2.0, 1.0, 0.3);
    let odo0 = OdometryPose::new(3.0, -1.0, 0.5);
    let mut fresh = FusionStage::new(&cfg, None);
    fresh.odometry(0.0, &odo0, false);
    fresh.set_pose(&start, None);
    let (first, _) = drive(&mut fresh, 0.0, odo0, &start);
    // a stage that ran elsewhere first, then is placed at the same pose
    let mut used = FusionStage::new(&cfg, None);
    let elsewhere = Pose::new(4.0, 2.0, -1.0);
    used.odometry(0.0, &odo0, false);
    used.set_pose(&elsewhere, None);
    let (_, odo) = drive(&mut used, 0.0, odo0, &elsewhere);
    used.set_pose(&start, None);
    let (again, _) = drive(&mut used, 2.0, odo, &start);
    // the same up to the rounding of increments in another odometry frame
    for (a, b) in first.iter().zip(&again) {
        assert!(
            a.pose.distance(&b.pose) < 1e-9,
            "{:?} vs {:?}",
            a.pose,
            b.pose
        );
        assert!(a.pose.heading_error(&b.pose) < 1e-9);
    }
    // without the reseed the random streams differ, and so do the poses
    let mut unseeded = FusionStage::new(&cfg, None);
    unseeded.odometry(0.0, &odo0, false);
    unseeded.set_pose(&elsewhere, None);
    let (_, odo) = drive(&mut unseeded, 0.0, odo0, &elsewhere);
    unseeded.reset_to(&start, None);
    let (other, _) = drive(&mut unseeded, 2.0, odo, &start);
    assert!(
        first
            .iter()
            .zip(&other)
            .any(|(a, b)| a.pose.distance(&b.pose) > 1e-6)
    );
}

#[test]
fn without_a_start_prior_the_tie_is_not_broken() {
    let mut cfg = Config::default();
    cfg.localize.start_prior = StartPrior::None;
    let mut s = FusionStage::new(&cfg, None);
    let p = Pose::new(-3.0, 1.0, 0.2);
    s.global(&global_at(p, 500), 0, &OdometryPose::origin());
    assert!(s.pose().is_none());
}

#[test]
fn merge_needs_confirmation_and_a_fall_bypasses_it() {
    let cfg = Config::default();
    let here = Pose::new(2.0, 1.0, 0.0);
    let mut s = FusionStage::new(&cfg, Some(here));
    let far = Pose::new(4.0, -1.0, 0.5);
    let odo = OdometryPose::origin();
    assert_eq!(
        s.global(&global_at(far, 100), 0, &odo),
        Decision::Pending(far)
    );
    assert_eq!(
        s.global(&global_at(far, 100), 0, &odo),
        Decision::Reset(far)
    );
    assert_eq!(s.output().resets, 1);
    // a fall: the heading is lost, the next supported answer resets at once,
    // chosen by position
    assert!(!s.odometry(1.0, &odo, false));
    assert!(s.odometry(1.1, &odo, true));
    assert!(s.recovering());
    assert!(matches!(s.prior(), Prior::Position(_)));
    assert!(s.output().status & pose_status::FALLEN != 0);
    let turned = Pose::new(4.0, -1.0, 2.0);
    // still down: no reset
    assert_eq!(
        s.global(&global_at(turned, 100), 0, &odo),
        Decision::WeakGlobal
    );
    s.odometry(3.0, &odo, false);
    assert_eq!(
        s.global(&global_at(turned, 100), 0, &odo),
        Decision::Reset(turned)
    );
    assert!(!s.recovering());
    assert_eq!(s.output().resets, 2);
}

#[test]
fn local_estimates_pull_and_odometry_only_is_flagged() {
    let cfg = Config::default();
    let mut s = FusionStage::new(&cfg, Some(Pose::new(0.0, 0.0, 0.0)));
    let truth = Pose::new(0.1, 0.05, 0.02);
    let mut t = 0.0;
    for k in 0..200 {
        t = k as f64 * 0.002;
        s.odometry(t, &OdometryPose::origin(), false);
        if k % 12 == 0 {
            s.local(t, &measurement(truth));
        }
    }
    let o = s.output();
    assert!(o.pose.distance(&truth) < 0.03, "{:?}", o.pose);
    assert!(o.status & pose_status::ODOMETRY_ONLY == 0);
    s.odometry(t + 1.0, &OdometryPose::origin(), false);
    assert!(s.output().status & pose_status::ODOMETRY_ONLY != 0);
}

#[test]
fn external_resets() {
    let cfg = Config::default();
    let mut s = FusionStage::new(&cfg, None);
    let p = Pose::new(-1.0, -2.0, 1.0);
    s.set_pose(&p, Some((0.01, 0.01)));
    assert!(s.pose().unwrap().distance(&p) < 0.01);
    s.reinitialize(StartPrior::OwnHalf);
    assert!(s.pose().is_none());
    assert_eq!(s.prior(), Prior::OwnHalf);
}

fn sidelines() -> [Pose; 2] {
    let h = core::f64::consts::FRAC_PI_2;
    [Pose::new(-3.0, 3.0, -h), Pose::new(-3.0, -3.0, h)]
}

#[test]
fn candidates_are_decided_by_the_centroid_near_one_never_by_the_mirror() {
    let cfg = Config::default();
    let mut s = FusionStage::new(&cfg, Some(Pose::new(2.0, 0.0, 0.0)));
    let odo0 = OdometryPose::new(5.0, 5.0, 1.0);
    s.odometry(0.0, &odo0, false);
    let c = sidelines();
    s.set_candidates(&c, None);
    assert!(s.undecided());
    let o = s.output();
    assert!(o.status & pose_status::CANDIDATES != 0 && o.status & pose_status::LOCALIZED != 0);
    assert_eq!(o.resets, 1);
    // the robot walks 0.5 m into the field from the second candidate
    let step = Pose::new(0.5, 0.0, 0.0);
    let odo = odo0 * Motion::from_pose(step);
    s.odometry(1.0, &odo, false);
    let truth = c[1].compose(&step);
    let Prior::Candidates(p, 2) = s.prior() else {
        panic!("{:?}", s.prior())
    };
    assert!(p[1].distance(&truth) < 1e-9);
    // the verifier's centroids: the truth and its mirror image; with
    // the likeliest candidate (the first) as a pose prior the mirror
    // would be nearer
    let g = GlobalResult {
        centroids: [truth.mirrored(), truth],
        support: [200, 200],
        chosen: 0,
        pooled: 500,
    };
    let metric = PoseMetric {
        heading_scale: cfg.clap.heading_scale,
    };
    assert!(metric.distance_sq(&truth.mirrored(), &c[0]) < metric.distance_sq(&truth, &c[0]));
    // too little support: undecided
    let weak = GlobalResult {
        support: [200, 3],
        ..g
    };
    assert_eq!(s.global(&weak, 0, &odo), Decision::WeakGlobal);
    assert!(s.undecided());
    assert_eq!(s.global(&g, 0, &odo), Decision::Reset(truth));
    assert!(!s.undecided());
    assert!(s.pose().unwrap().distance(&truth) < 0.3);
    let o = s.output();
    assert!(o.status & pose_status::CANDIDATES == 0);
    assert_eq!(o.resets, 2);
    assert!(matches!(s.prior(), Prior::Pose(_)));
}

#[test]
fn candidates_far_from_every_centroid_stay_undecided() {
    let cfg = Config::default();
    let mut s = FusionStage::new(&cfg, None);
    s.odometry(0.0, &OdometryPose::origin(), false);
    s.set_candidates(&sidelines(), None);
    let elsewhere = Pose::new(2.0, 0.5, 0.3);
    assert_eq!(
        s.global(&global_at(elsewhere, 300), 0, &OdometryPose::origin()),
        Decision::WeakGlobal
    );
    assert!(s.undecided());
    // a placement ends it
    s.set_pose(&elsewhere, None);
    assert!(!s.undecided());
}

#[test]
fn direct_track_replaces_the_pose() {
    let mut cfg = Config::default();
    cfg.localize.particle_filter = false;
    let mut s = FusionStage::new(&cfg, Some(Pose::IDENTITY));
    let p = Pose::new(0.3, 0.1, 0.05);
    s.local(0.0, &measurement(p));
    assert_eq!(s.pose(), Some(p));
    s.odometry(0.0, &OdometryPose::origin(), false);
    s.odometry(0.1, &OdometryPose::new(0.1, 0.0, 0.0), false);
    assert!((s.pose().unwrap().x - (p.x + 0.1 * p.theta.cos())).abs() < 1e-9);
}

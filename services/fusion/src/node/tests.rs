use super::*;

/// Turning in place-and-forward: 0.3 m/s, 0.6 rad/s; odometry = truth.
fn truth(t: f64) -> Pose {
    let w = 0.6;
    let v = 0.3;
    Pose::new(v / w * (w * t).sin(), v / w * (1.0 - (w * t).cos()), w * t)
}

fn odometry_at(k: u64) -> Odometry {
    let t = k as f64 * 0.002;
    let mut o = Odometry {
        planar: Pose2d::from(truth(t)),
        status: odometry_status::VALID,
        ..Odometry::default()
    };
    o.header.stamp_ns = k * 2_000_000;
    o
}

fn estimate_at(t_ns: u64) -> LocalEstimate {
    let mut e = LocalEstimate {
        pose: Pose2d::from(truth(t_ns as f64 * 1e-9)),
        cov: [4e-4, 0.0, 0.0, 0.0, 4e-4, 0.0, 0.0, 0.0, 1e-4],
        support: 20,
        total: 40,
        valid: 1,
        ..LocalEstimate::default()
    };
    e.header.stamp_ns = t_ns;
    e
}

/// Plays odometry samples `0..=last` with the estimate delivered after
/// odometry sample `deliver_after`; returns the final pose.
fn play(deliver_after: u64, last: u64, estimate: &LocalEstimate) -> (Pose, RejectCounters) {
    let mut s = FusionNode::new(&rt_config::Config::default(), Some(Pose::IDENTITY));
    let mut published = 0;
    let mut publish = |_: &FusedPose| published += 1;
    for k in 0..=last {
        if s.odometry(&odometry_at(k)) {
            publish(&s.out);
        }
        s.apply_pending(&mut publish);
        if k == deliver_after && s.local(estimate) {
            publish(&s.out);
        }
    }
    (s.stage.output().pose, s.counters)
}

#[test]
fn reason_codes_and_names_are_the_published_ones() {
    // an interface (health reports, docs/inputs.md): may grow at the
    // end, never change
    let names = [
        "odometry_non_finite",
        "odometry_out_of_order",
        "odometry_not_valid",
        "local_non_finite",
        "local_out_of_order",
        "local_from_future",
        "global_invalid",
        "global_out_of_order",
        "reset_unknown_kind",
        "reset_invalid_pose",
        "odometry_reinitialised",
        "pending_dropped",
        "reset_bad_count",
    ];
    assert_eq!(RejectReason::ALL.map(RejectReason::name), names);
    assert_eq!(RejectReason::PendingDropped.code(), 11);
    assert_eq!(RejectReason::ResetBadCount.code(), 12);
}

#[test]
fn an_estimate_ahead_of_the_odometry_waits_for_it() {
    // frame at 1.0 s, while turning; the odometry is 0.2 s behind when
    // the estimate arrives (the backlog after a stall)
    let e = estimate_at(1_000_000_000);
    let (in_order, _) = play(500, 650, &e);
    let (early, health) = play(400, 650, &e);
    let end = truth(1.3);
    assert!(
        in_order.distance(&end) < 0.03 && in_order.heading_error(&end) < 0.02,
        "{in_order:?} vs {end:?}"
    );
    // the same as delivered in order: the motion 0.8 -> 1.0 s is not
    // counted twice (taken as it was, the pose came out 4 mm off here:
    // the filter takes the displaced estimate mostly as an outlier)
    assert!(
        early.distance(&in_order) < 1e-9 && early.heading_error(&in_order) < 1e-9,
        "{early:?} vs {in_order:?}"
    );
    assert_eq!(health.get(RejectReason::PendingDropped), 0);
}

#[test]
fn hostile_resets_are_rejected_and_counted_and_change_nothing() {
    let mut s = FusionNode::new(&rt_config::Config::default(), Some(Pose::IDENTITY));
    assert!(s.odometry(&odometry_at(0)));
    let before = *s.out();
    let good = Pose2d {
        x: 1.0,
        y: 1.0,
        theta: 0.0,
    };
    let nan = Pose2d {
        x: f64::NAN,
        ..good
    };
    let mut none = ResetRequest::set_pose(good, [0.0; 3]);
    none.count = 0;
    let mut over = ResetRequest::candidates(&[good; 4], [0.0; 3]);
    over.count = 5;
    let bad_candidate = ResetRequest::candidates(&[good, nan], [0.0; 3]);
    let bad_spread = ResetRequest::set_pose(good, [-1.0, 0.0, 0.0]);
    let unknown = ResetRequest::of_kind(99);
    for r in [none, over, bad_candidate, bad_spread, unknown] {
        assert!(!s.reset(&r), "{r:?}");
    }
    assert_eq!(s.counters.get(RejectReason::ResetBadCount), 2);
    assert_eq!(s.counters.get(RejectReason::ResetInvalidPose), 2);
    assert_eq!(s.counters.get(RejectReason::ResetUnknownKind), 1);
    assert!(s.odometry(&odometry_at(1)));
    assert_eq!(s.out().resets, before.resets);
    assert!(s.out().pose.x.abs() < 0.1);
    // two candidates: taken, undecided
    let two = ResetRequest::candidates(
        &[
            good,
            Pose2d {
                x: 1.0,
                y: -1.0,
                theta: 0.0,
            },
        ],
        [0.0; 3],
    );
    assert!(s.reset(&two));
    assert!(s.out().status & pose_status::CANDIDATES != 0);
    assert!(s.out().status & pose_status::RESET != 0);
    assert_eq!(s.out().resets, before.resets + 1);
}

#[test]
fn particles_come_at_their_rate_and_leave_the_pose_unchanged() {
    let config = rt_config::Config::default();
    let period = (1e9 / config.fusion.particles_hz) as u64;
    let mut with = FusionNode::new(&config, Some(Pose::new(1.0, 2.0, 0.5)));
    let mut without = FusionNode::new(&config, Some(Pose::new(1.0, 2.0, 0.5)));
    let mut stamps = Vec::new();
    // 1 s of odometry at 500 Hz, an estimate every 25 ms
    for k in 0..500u64 {
        let o = odometry_at(k);
        assert!(with.odometry(&o) && without.odometry(&o));
        if let Some(p) = with.particles_due() {
            stamps.push(p.header.stamp_ns);
            assert_eq!(p.total as usize, config.fusion.particles);
            assert_eq!(p.samples().len(), config.fusion.particles.min(128));
            let w: f64 = p.samples().iter().map(|s| s.weight).sum();
            assert!((w - 1.0).abs() < 1e-9, "{w}");
            // around the pose, which the odometry moved
            let mean_x = p.samples().iter().map(|s| s.pose.x * s.weight).sum::<f64>();
            assert!((mean_x - with.out().pose.x).abs() < 0.1, "{mean_x}");
        }
        if k % 12 == 6 {
            let e = estimate_at(k * 2_000_000);
            let mut e = e;
            e.pose.x += 1.0;
            e.pose.y += 2.0;
            assert_eq!(with.local(&e), without.local(&e));
        }
        assert_eq!(with.out(), without.out(), "sample {k}");
    }
    assert_eq!(stamps.len(), 10, "{stamps:?}");
    assert!(
        stamps.windows(2).all(|w| w[1] - w[0] == period),
        "{stamps:?}"
    );
    // turned off
    let mut off = config.clone();
    off.fusion.particles_hz = 0.0;
    let mut n = FusionNode::new(&off, Some(Pose::IDENTITY));
    assert!(n.odometry(&odometry_at(0)));
    assert!(n.particles_due().is_none());
}

#[test]
fn waiting_estimates_are_bounded_and_dropped_by_a_reset() {
    let mut s = FusionNode::new(&rt_config::Config::default(), Some(Pose::IDENTITY));
    assert!(s.odometry(&odometry_at(0)));
    for i in 1..=(PENDING as u64 + 2) {
        assert!(!s.local(&estimate_at(i * 10_000_000)));
    }
    assert_eq!(s.pending_locals.len(), PENDING);
    assert_eq!(s.counters.get(RejectReason::PendingDropped), 2);
    // the oldest went: the first waiting one is the third estimate
    assert_eq!(s.pending_locals.as_slice()[0].header.stamp_ns, 30_000_000);
    let mut place = ResetRequest::set_pose(Pose2d::default(), [0.0; 3]);
    place.header.stamp_ns = 1;
    assert!(s.reset(&place));
    assert_eq!(s.pending_locals.len(), 0);
}

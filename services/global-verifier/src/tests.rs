//! Tests of the verifier on hypotheses from the local path.

use super::*;
use clap_local::{ClapLocal, RawObservation};
use rt_config::MapLandmark;

fn observe(pose: &Pose, landmarks: &[MapLandmark]) -> Vec<RawObservation> {
    landmarks
        .iter()
        .map(|l| RawObservation::seen_from(pose, l))
        .collect()
}

fn visible(pose: &Pose, map: &[MapLandmark]) -> Vec<MapLandmark> {
    map.iter()
        .filter(|l| pose.sees([l.x, l.y], 8.0, 55f64.to_radians()))
        .copied()
        .collect()
}

fn setup(max_landmarks: usize) -> (Config, ClapLocal, KMeansVerifier) {
    let mut cfg = Config::default();
    if max_landmarks > 16 {
        // noiseless tolerances, so that the full field's hypotheses fit the capacity
        cfg.vision.error_bands.iter_mut().for_each(|b| b[1] = 0.0);
        cfg.vision.error_beyond = 0.0;
        cfg.vision.sigma_floor = 1e-3;
    }
    cfg.clap.max_landmarks = max_landmarks;
    let clap = ClapLocal::new(&cfg).unwrap();
    let ver = KMeansVerifier::new(&cfg).unwrap();
    (cfg, clap, ver)
}

fn push(clap: &mut ClapLocal, ver: &mut KMeansVerifier, odom: &Pose, obs: Vec<RawObservation>) {
    clap.set_observations(obs);
    clap.generate();
    ver.push_frame(odom, clap.hypotheses().iter().map(|h| (h.pose, h.weight)));
}

#[test]
fn full_field_finds_truth_and_mirror_with_equal_support() {
    let (_, mut clap, mut ver) = setup(31);
    let truth = Pose::new(-2.0, 1.5, 2.2);
    let map = clap.map().to_vec();
    push(&mut clap, &mut ver, &Pose::IDENTITY, observe(&truth, &map));
    let near = Pose::new(-1.6, 1.2, 2.0);
    let g = ver.step(&Pose::IDENTITY, Prior::Pose(near)).unwrap();
    let chosen = g.chosen_pose();
    assert!(
        chosen.distance(&truth) < 1e-9 && chosen.heading_error(&truth) < 1e-9,
        "{chosen:?}"
    );
    let other = g.centroids[1 - g.chosen];
    assert!(other.distance(&truth.mirrored()) < 1e-9);
    // the symmetric tie, up to hypotheses exactly on the window border
    assert!(
        g.support[0].abs_diff(g.support[1]) <= 2,
        "the symmetric tie: {:?}",
        g.support
    );
    assert!(g.chosen_support() >= 465);
    // the own-half prior picks x < 0; a prior near the mirror picks the mirror
    assert!(
        ver.step(&Pose::IDENTITY, Prior::OwnHalf)
            .unwrap()
            .chosen_pose()
            .x
            < 0.0
    );
    let m = ver
        .step(&Pose::IDENTITY, Prior::Pose(truth.mirrored()))
        .unwrap()
        .chosen_pose();
    assert!(m.distance(&truth.mirrored()) < 1e-9);
}

#[test]
fn pooled_frames_are_carried_with_odometry() {
    let (_, mut clap, mut ver) = setup(7);
    let map = clap.map().to_vec();
    // the odometry frame is offset and rotated against the field
    let field_from_odom = Pose::new(3.0, -2.0, 1.0);
    let start = Pose::new(4.0, -1.0, 0.3);
    let mut truth = start;
    for _ in 0..15 {
        truth = truth.compose(&Pose::new(0.03, 0.0, 0.02));
        let odom = field_from_odom.inverse().compose(&truth);
        push(
            &mut clap,
            &mut ver,
            &odom,
            observe(&truth, &visible(&truth, &map)),
        );
    }
    // 0.2 s later, no new frame
    truth = truth.compose(&Pose::new(0.06, 0.0, 0.04));
    let odom_now = field_from_odom.inverse().compose(&truth);
    let g = ver.step(&odom_now, Prior::Pose(truth)).unwrap();
    assert!(
        g.chosen_pose().distance(&truth) < 1e-6,
        "{:?} vs {truth:?}",
        g.chosen_pose()
    );
    assert!(g.chosen_pose().heading_error(&truth) < 1e-6);
    assert_eq!(ver.support_near(&g.chosen_pose()), g.chosen_support());
}

#[test]
fn noise_and_false_detections_keep_the_centroid_close() {
    use rand::{Rng, SeedableRng};
    let (_, mut clap, mut ver) = setup(7);
    let map = clap.map().to_vec();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let truth = Pose::new(5.0, 1.0, -0.4);
    for _ in 0..20 {
        let mut obs: Vec<RawObservation> = observe(&truth, &visible(&truth, &map))
            .into_iter()
            .map(|o| {
                let r = o.x.hypot(o.y);
                RawObservation {
                    x: o.x + rng.gen_range(-0.05..0.05) * r,
                    y: o.y + rng.gen_range(-0.05..0.05) * r,
                    ..o
                }
            })
            .collect();
        let n = obs.len();
        for _ in 0..n {
            obs.push(RawObservation {
                label: rng.gen_range(0..4),
                x: rng.gen_range(0.5..7.0),
                y: rng.gen_range(-3.0..3.0),
            });
        }
        push(&mut clap, &mut ver, &Pose::IDENTITY, obs);
    }
    let g = ver.step(&Pose::IDENTITY, Prior::OwnHalf).unwrap();
    let best = g
        .centroids
        .iter()
        .map(|c| c.distance(&truth))
        .fold(f64::INFINITY, f64::min);
    assert!(best < 0.15, "centroid {best} m from the truth: {g:?}");
}

#[test]
fn too_few_hypotheses_no_answer_and_clear_forgets() {
    let (_, mut clap, mut ver) = setup(7);
    assert!(ver.step(&Pose::IDENTITY, Prior::None).is_none());
    let map = clap.map().to_vec();
    let truth = Pose::new(1.0, 1.0, 0.0);
    push(
        &mut clap,
        &mut ver,
        &Pose::IDENTITY,
        observe(&truth, &visible(&truth, &map)),
    );
    assert!(ver.pooled() > 0);
    ver.clear();
    assert_eq!(ver.pooled(), 0);
    assert!(ver.step(&Pose::IDENTITY, Prior::None).is_none());
}

#[test]
fn non_finite_hypotheses_are_not_pooled() {
    let (_, _, mut ver) = setup(7);
    let bad = [
        (
            Pose {
                x: f64::NAN,
                y: 0.0,
                theta: 0.0,
            },
            1.0,
        ),
        (Pose::IDENTITY, f64::INFINITY),
        (Pose::IDENTITY, -1.0),
    ];
    ver.push_frame(&Pose::IDENTITY, bad);
    assert_eq!(ver.pooled(), 0);
}

#[test]
fn reason_codes_and_names_are_the_published_ones() {
    // an interface (health reports, docs/inputs.md): may grow at the end,
    // never change
    use crate::node::RejectReason;
    let names = [
        "count_over_capacity",
        "non_finite_odometry",
        "bad_hypothesis",
        "out_of_order",
        "bad_stream_sample",
        "odometry_reinitialised",
    ];
    assert_eq!(RejectReason::ALL.map(RejectReason::name), names);
}

#[test]
fn the_candidates_prior_picks_the_centroid_near_a_candidate() {
    let metric = PoseMetric { heading_scale: 1.5 };
    let h = core::f64::consts::FRAC_PI_2;
    let c = [Pose::new(-3.0, 3.0, -h), Pose::new(-3.0, -3.0, h)];
    let truth = Pose::new(-2.9, -2.8, h + 0.1);
    for centroids in [[truth, truth.mirrored()], [truth.mirrored(), truth]] {
        let (k, d2) = nearest_to_candidates(&centroids, &c, &metric);
        assert_eq!(centroids[k], truth);
        assert!(d2 < 0.1);
    }
    assert!(matches!(Prior::candidates(&[]), Prior::None));
    assert!(matches!(Prior::candidates(&c), Prior::Candidates(_, 2)));
}

#[test]
fn a_kidnap_makes_the_pool_stale_and_it_refills_from_the_new_frames() {
    let (cfg, mut clap, mut ver) = setup(7);
    let map = clap.map().to_vec();
    let m = cfg.verifier.change_frames;
    assert!(m > 1);
    // the robot stands at `here` for a full pool; its own pile is never stale
    let here = Pose::new(3.0, 1.0, 0.3);
    let here_seen = visible(&here, &map);
    let odom = Pose::IDENTITY;
    for _ in 0..cfg.verifier.pool_frames {
        push(&mut clap, &mut ver, &odom, observe(&here, &here_seen));
        assert!(!ver.check_stale(&odom, &here));
    }
    let before = ver.pooled();
    // picked up and put down elsewhere; the odometry did not see it and the
    // fused pose is still `here`
    let there = Pose::new(-1.5, -1.0, 2.0);
    let seen = visible(&there, &map);
    assert!(seen.len() >= 5, "{} landmarks in view", seen.len());
    for k in 1..=m {
        push(&mut clap, &mut ver, &odom, observe(&there, &seen));
        let stale = ver.check_stale(&odom, &here);
        // fewer new frames than `change_frames`: the old pile is still in them
        assert_eq!(stale, k == m, "after {k} new frames");
    }
    assert_eq!(ver.stale_pools(), 1);
    assert!(ver.refilling());
    // only the new frames are pooled: the verifier's answer is the new pile
    assert!(ver.pooled() < before);
    let g = ver.step(&odom, Prior::Pose(here)).unwrap();
    let chosen = g.chosen_pose();
    assert!(
        chosen.distance(&there) < 1e-6 || chosen.distance(&there.mirrored()) < 1e-6,
        "{chosen:?}"
    );
    assert!(g.chosen_support() as usize >= cfg.verifier.change_min_support);
    assert!(
        (ver.support_near(&here) as f64) * cfg.verifier.change_ratio < g.chosen_support() as f64,
        "{} near the old pose, {}",
        ver.support_near(&here),
        g.chosen_support()
    );
    // while the pool refills the check is off; after `pool_frames` frames it is on again
    for _ in 0..cfg.verifier.pool_frames - 1 {
        push(&mut clap, &mut ver, &odom, observe(&there, &seen));
        assert!(ver.refilling());
        assert!(!ver.check_stale(&odom, &here));
    }
    push(&mut clap, &mut ver, &odom, observe(&there, &seen));
    assert!(!ver.refilling());
    assert!(ver.check_stale(&odom, &here));
    assert!(!ver.check_stale(&odom, &there));

    // switched off, or with too little support in the new frames: never
    for (frames, min_support) in [(0, cfg.verifier.change_min_support), (m, 100_000)] {
        let mut c = cfg.clone();
        c.verifier.change_frames = frames;
        c.verifier.change_min_support = min_support;
        let mut ver = KMeansVerifier::new(&c).unwrap();
        for (at, seen) in [(here, &here_seen), (there, &seen)] {
            for _ in 0..cfg.verifier.pool_frames {
                push(&mut clap, &mut ver, &odom, observe(&at, seen));
                assert!(!ver.check_stale(&odom, &here));
            }
        }
        assert_eq!(ver.stale_pools(), 0);
    }
}

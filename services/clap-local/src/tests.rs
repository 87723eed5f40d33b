//! Tests of the paper's claims about pair hypotheses and the local cluster.

use super::*;
use core::f64::consts::PI;
use proptest::prelude::*;

fn config_all(max_landmarks: usize) -> Config {
    let mut c = noiseless_config();
    c.clap.max_landmarks = max_landmarks;
    c
}

/// The vision error model of noiseless observations: matching tolerances
/// only as wide as numerical error, so each pair matches only map pairs of
/// (nearly) the same distance.
fn noiseless_config() -> Config {
    let mut c = Config::default();
    c.vision.error_bands.iter_mut().for_each(|b| b[1] = 0.0);
    c.vision.error_beyond = 0.0;
    c.vision.sigma_floor = 1e-3;
    c
}

fn observe(pose: &Pose, landmarks: &[MapLandmark]) -> Vec<RawObservation> {
    landmarks
        .iter()
        .map(|l| RawObservation::seen_from(pose, l))
        .collect()
}

/// Groups coincident hypotheses; returns (pose, count), densest first.
fn piles(hyps: &[PairHypothesis]) -> Vec<(Pose, usize)> {
    let mut piles: Vec<(Pose, usize)> = Vec::new();
    for h in hyps {
        match piles
            .iter_mut()
            .find(|(p, _)| p.distance(&h.pose) < 1e-6 && p.heading_error(&h.pose) < 1e-6)
        {
            Some(p) => p.1 += 1,
            None => piles.push((h.pose, 1)),
        }
    }
    piles.sort_by_key(|p| std::cmp::Reverse(p.1));
    piles
}

#[test]
fn all_31_landmarks_give_two_piles_of_c_31_2() {
    let cfg = config_all(31);
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let truth = Pose::new(2.3, -1.1, 0.7);
    let obs = observe(&truth, clap.map());
    assert_eq!(obs.len(), 31);
    clap.set_observations(obs);
    clap.generate();
    assert!(!clap.truncated());
    let p = piles(clap.hypotheses());
    let c31_2 = 31 * 30 / 2;
    assert_eq!(p[0].1, c31_2, "densest pile");
    assert_eq!(p[1].1, c31_2, "second pile");
    assert!(p[2].1 < c31_2);
    let mirror = truth.mirrored();
    let is = |q: &Pose, r: &Pose| q.distance(r) < 1e-6 && q.heading_error(r) < 1e-6;
    assert!(
        (is(&p[0].0, &truth) && is(&p[1].0, &mirror))
            || (is(&p[1].0, &truth) && is(&p[0].0, &mirror)),
        "piles at {:?} and {:?}",
        p[0].0,
        p[1].0
    );
}

/// A map whose pair distances are all distinct (nothing but the true pair matches).
fn irregular_map(labels: &[Label]) -> Vec<MapLandmark> {
    let spots = [
        (0.0, 0.0),
        (3.1, 0.4),
        (1.3, 2.6),
        (-2.3, 1.7),
        (4.4, -2.6),
        (-1.1, -3.7),
    ];
    labels
        .iter()
        .zip(spots)
        .map(|(&label, (x, y))| MapLandmark { label, x, y })
        .collect()
}

fn local_for(map: Vec<MapLandmark>) -> ClapLocal {
    let cfg = noiseless_config();
    ClapLocal::with_map(&cfg.clap, &cfg.vision, map)
}

#[test]
fn unique_labels_give_l_choose_2_hypotheses_eq_2() {
    // four unique labels: l(l-1)/2 = 6
    let map = irregular_map(&[Label::L, Label::T, Label::X, Label::G]);
    let mut clap = local_for(map.clone());
    let truth = Pose::new(0.5, 0.2, 0.3);
    clap.set_observations(observe(&truth, &map));
    clap.generate();
    assert_eq!(clap.hypotheses().len(), 6);
    // five landmarks, one same-label pair (d = 1): l(l-1)/2 + d = 11
    let map = irregular_map(&[Label::L, Label::L, Label::T, Label::X, Label::G]);
    let mut clap = local_for(map.clone());
    clap.set_observations(observe(&truth, &map));
    clap.generate();
    assert_eq!(clap.hypotheses().len(), 10 + 1);
    // six landmarks, labels L L L T T G: d = 3 + 1 = 4 -> 15 + 4
    let map = irregular_map(&[Label::L, Label::L, Label::L, Label::T, Label::T, Label::G]);
    let mut clap = local_for(map.clone());
    clap.set_observations(observe(&truth, &map));
    clap.generate();
    assert_eq!(clap.hypotheses().len(), 15 + 4);
}

#[test]
fn two_distinct_labels_give_one_pose_same_labels_two_mirrored() {
    let truth = Pose::new(-0.7, 0.9, -2.0);
    let map = irregular_map(&[Label::L, Label::T]);
    let mut clap = local_for(map.clone());
    clap.set_observations(observe(&truth, &map));
    clap.generate();
    assert_eq!(clap.hypotheses().len(), 1);
    let h = clap.hypotheses()[0].pose;
    assert!(h.distance(&truth) < 1e-12 && h.heading_error(&truth) < 1e-12);

    let map = irregular_map(&[Label::X, Label::X]);
    let mut clap = local_for(map.clone());
    clap.set_observations(observe(&truth, &map));
    clap.generate();
    let hs = clap.hypotheses();
    assert_eq!(hs.len(), 2);
    let dh = claploc_geometry::angle_diff(hs[0].pose.theta, hs[1].pose.theta).abs();
    assert!((dh - PI).abs() < 1e-12, "headings differ by {dh}");
    assert!(hs.iter().any(|h| h.pose.distance(&truth) < 1e-12));
}

#[test]
fn skipping_same_label_pairs_when_enough_unique_pairs() {
    let map = irregular_map(&[Label::L, Label::L, Label::T, Label::X, Label::G]);
    let mut cfg = noiseless_config();
    cfg.clap.skip_same_label_min_unique_pairs = 3;
    let mut clap = ClapLocal::with_map(&cfg.clap, &cfg.vision, map.clone());
    clap.set_observations(observe(&Pose::new(0.5, 0.2, 0.3), &map));
    clap.generate();
    // 9 unique-label pairs >= 3: the L-L pair (two hypotheses) is skipped
    assert_eq!(clap.hypotheses().len(), 9);
}

#[test]
fn bad_observations_are_counted_never_used() {
    let mut clap = ClapLocal::new(&Config::default()).unwrap();
    let prior = Pose::new(0.0, 0.0, 0.0);
    let bad = [
        RawObservation {
            label: 0,
            x: f64::NAN,
            y: 1.0,
        },
        RawObservation {
            label: 1,
            x: 1.0,
            y: f64::INFINITY,
        },
        RawObservation {
            label: 9,
            x: 1.0,
            y: 1.0,
        },
        RawObservation {
            label: 2,
            x: 25.0,
            y: 0.0,
        },
    ];
    assert!(clap.step(bad, &prior).is_none());
    let c = clap.counters();
    assert_eq!(c.get(RejectReason::NonFinite), 2);
    assert_eq!(c.get(RejectReason::UnknownLabel), 1);
    assert_eq!(c.get(RejectReason::BeyondRange), 1);
    assert_eq!(c.get(RejectReason::TooFewLandmarks), 1);
    // empty frame, one landmark: no estimate, no panic
    assert!(clap.step([], &prior).is_none());
    assert!(
        clap.step(
            [RawObservation {
                label: 0,
                x: 1.0,
                y: 0.0
            }],
            &prior
        )
        .is_none()
    );
    // all-false frame far from any consistent geometry: no estimate near the prior
    let junk = [
        RawObservation {
            label: 3,
            x: 0.1,
            y: 0.0,
        },
        RawObservation {
            label: 3,
            x: 0.2,
            y: 0.0,
        },
    ];
    assert!(clap.step(junk, &prior).is_none());
}

#[test]
fn cap_keeps_the_closest() {
    let mut cfg = Config::default();
    cfg.clap.max_landmarks = 3;
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let obs: Vec<RawObservation> = [5.0, 1.0, 4.0, 2.0, 3.0]
        .iter()
        .map(|&x| RawObservation {
            label: 0,
            x,
            y: 0.0,
        })
        .collect();
    clap.set_observations(obs);
    let r: Vec<f64> = clap.observations().iter().map(|o| o.range).collect();
    assert_eq!(r, vec![1.0, 2.0, 3.0]);
    assert_eq!(clap.counters().get(RejectReason::LandmarksCapped), 2);
}

#[test]
fn hypothesis_capacity_is_counted_not_exceeded() {
    let mut cfg = config_all(31);
    cfg.clap.max_hypotheses = 100;
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let obs = observe(&Pose::new(1.0, 1.0, 0.0), clap.map());
    clap.set_observations(obs);
    clap.generate();
    assert_eq!(clap.hypotheses().len(), 100);
    assert!(clap.truncated());
    assert!(clap.counters().get(RejectReason::HypothesesTruncated) > 0);
}

fn visible(pose: &Pose, map: &[MapLandmark], fov: f64, range: f64) -> Vec<MapLandmark> {
    map.iter()
        .filter(|l| pose.sees([l.x, l.y], range, fov / 2.0))
        .copied()
        .collect()
}

fn field_pose() -> impl Strategy<Value = Pose> {
    (-7.5f64..7.5, -5.0f64..5.0, -PI..PI).prop_map(|(x, y, t)| Pose::new(x, y, t))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Noiseless visible subset of >= 2 landmarks, prior within delta_t:
    /// the local estimate is the truth.
    #[test]
    fn noiseless_estimate_is_exact(
        truth in field_pose(),
        offset in (0.0f64..1.0, -PI..PI, -1.0f64..1.0),
        keep_seed in any::<u64>(),
    ) {
        let cfg = Config::default();
        let mut clap = ClapLocal::new(&cfg).unwrap();
        let map = clap.map().to_vec();
        let vis = visible(&truth, &map, 110f64.to_radians(), 8.0);
        prop_assume!(vis.len() >= 2);
        // a random subset of at least two
        let mut subset: Vec<MapLandmark> = vis
            .iter()
            .enumerate()
            .filter(|(i, _)| (keep_seed >> (i % 64)) & 1 == 1)
            .map(|(_, l)| *l)
            .collect();
        if subset.len() < 2 {
            subset = vis[..2].to_vec();
        }
        // prior inside delta_t in the combined metric
        let m = clap.metric();
        let dist = offset.0 * cfg.clap.delta_t * 0.999;
        let heading_part = offset.2.abs().min(1.0) * 0.5;
        let dh = dist * heading_part / m.heading_scale * offset.2.signum();
        let dp = dist * (1.0 - heading_part * heading_part).sqrt();
        let prior = Pose::new(truth.x + dp * offset.1.cos(), truth.y + dp * offset.1.sin(), truth.theta + dh);
        prop_assume!(m.distance(&prior, &truth) < cfg.clap.delta_t);
        let obs = observe(&truth, &subset);
        let est = clap.step(obs.clone(), &prior);
        let est = est.expect("an estimate");
        // A few landmarks can be explained exactly by more than one pose
        // (two same-label corners have twins elsewhere on the map at the
        // same distance): the estimate must be one of the exact
        // explanations inside the window, and the truth when it is the only one.
        let exact = exact_explanations(&obs, &map);
        let candidates: Vec<Pose> = exact
            .into_iter()
            .filter(|p| m.distance(p, &prior) < cfg.clap.delta_t)
            .collect();
        prop_assert!(candidates.iter().any(|p| p.distance(&truth) < 1e-6 && p.heading_error(&truth) < 1e-6),
            "the truth must be an exact explanation");
        prop_assert!(
            candidates.iter().any(|p| est.pose.distance(p) < 1e-9 && est.pose.heading_error(p) < 1e-9),
            "{:?} is no exact explanation (truth {:?}, {} candidates)", est.pose, truth, candidates.len()
        );
        if candidates.len() == 1 {
            prop_assert!(est.pose.distance(&truth) < 1e-9, "{:?} vs {:?}", est.pose, truth);
            prop_assert!(est.pose.heading_error(&truth) < 1e-9);
        }
    }
}

/// Every pose that maps all observations onto same-label map landmarks
/// (within 1e-6 m), by brute force over the map pairs of the first two.
fn exact_explanations(obs: &[RawObservation], map: &[MapLandmark]) -> Vec<Pose> {
    let (o0, o1) = (&obs[0], &obs[1]);
    let d_obs = (o1.x - o0.x).hypot(o1.y - o0.y);
    let mut out: Vec<Pose> = Vec::new();
    for a in map.iter().filter(|l| l.label as u8 == o0.label) {
        for b in map.iter().filter(|l| l.label as u8 == o1.label) {
            if ((b.x - a.x).hypot(b.y - a.y) - d_obs).abs() > 1e-9 {
                continue;
            }
            let theta = (b.y - a.y).atan2(b.x - a.x) - (o1.y - o0.y).atan2(o1.x - o0.x);
            let (s, c) = theta.sin_cos();
            let pose = Pose::new(
                a.x - (c * o0.x - s * o0.y),
                a.y - (s * o0.x + c * o0.y),
                theta,
            );
            let explains = obs.iter().all(|o| {
                let w = pose.transform_point([o.x, o.y]);
                map.iter()
                    .any(|l| l.label as u8 == o.label && (l.x - w[0]).hypot(l.y - w[1]) < 1e-6)
            });
            if explains
                && !out
                    .iter()
                    .any(|p| p.distance(&pose) < 1e-6 && p.heading_error(&pose) < 1e-6)
            {
                out.push(pose);
            }
        }
    }
    out
}

/// With up to 120 % random false landmarks added to noiseless real ones, the
/// estimate stays within 0.05 m and 1 degree in at least 99 % of cases.
#[test]
fn false_landmarks_rarely_move_the_estimate() {
    use rand::{Rng, SeedableRng};
    let cfg = Config::default();
    let map = ClapLocal::new(&cfg).unwrap().map().to_vec();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut cases, mut good) = (0, 0);
    while cases < 2000 {
        let truth = Pose::new(
            rng.gen_range(-7.0..7.0),
            rng.gen_range(-4.5..4.5),
            rng.gen_range(-PI..PI),
        );
        let vis = visible(&truth, &map, 110f64.to_radians(), 8.0);
        if vis.len() < 2 {
            continue;
        }
        let real: Vec<MapLandmark> = vis.into_iter().take(7).collect();
        let mut obs = observe(&truth, &real);
        let n_false = (rng.gen_range(0.0..=1.2) * real.len() as f64).round() as usize;
        for _ in 0..n_false {
            let r: f64 = rng.gen_range(0.5..8.0);
            let a: f64 = rng.gen_range(-0.96..0.96);
            obs.push(RawObservation {
                label: rng.gen_range(0..4),
                x: r * a.cos(),
                y: r * a.sin(),
            });
        }
        // the prior within delta_t (position part)
        let prior = Pose::new(
            truth.x + rng.gen_range(-0.4..0.4),
            truth.y + rng.gen_range(-0.4..0.4),
            truth.theta + rng.gen_range(-0.2..0.2),
        );
        let mut c = cfg.clone();
        c.clap.max_landmarks = obs.len().clamp(2, 16);
        let mut clap_all = ClapLocal::with_map(&c.clap, &c.vision, map.clone());
        let est = clap_all.step(obs.iter().copied(), &prior);
        cases += 1;
        if let Some(e) = est {
            if e.pose.distance(&truth) < 0.05 && e.pose.heading_error(&truth) < 1f64.to_radians() {
                good += 1;
            } else if std::env::var("CLAP_DEBUG").is_ok() {
                eprintln!(
                    "bad: real {} false {} err {:.3} m {:.2} deg assoc {} support {} total {}",
                    real.len(),
                    n_false,
                    e.pose.distance(&truth),
                    e.pose.heading_error(&truth).to_degrees(),
                    e.associated,
                    e.support,
                    e.total
                );
            }
        } else if std::env::var("CLAP_DEBUG").is_ok() {
            eprintln!("none: real {} false {}", real.len(), n_false);
        }
    }
    let share = good as f64 / cases as f64;
    assert!(
        share >= 0.99,
        "within 0.05 m / 1 deg in {:.2} % of {cases} cases",
        100.0 * share
    );
}

/// The landmarks of a neighbouring field beside ours (shifted along +y by the
/// field width plus two borders, as the simulator places it).
fn neighbour_map(cfg: &Config) -> Vec<MapLandmark> {
    let d = cfg.field_dimensions().unwrap();
    let shift = d.width + 2.0 * d.border;
    d.landmark_map()
        .landmarks
        .iter()
        .map(|l| MapLandmark {
            y: l.y + shift,
            ..*l
        })
        .collect()
}

#[test]
fn a_neighbouring_field_is_kept_out_of_the_pool_under_a_confirmed_pose() {
    let mut cfg = Config::default();
    cfg.clap.max_landmarks = 32;
    let mut clap = ClapLocal::new(&cfg).unwrap();
    // near our corner, looking over the touchline at the neighbour's penalty area
    let truth = Pose::new(5.6, 2.0, 0.8);
    let ours = visible(&truth, clap.map(), 110f64.to_radians(), 8.0);
    let theirs = visible(&truth, &neighbour_map(&cfg), 110f64.to_radians(), 8.0);
    assert!(ours.len() >= 2 && theirs.len() >= 2);
    let mut obs = observe(&truth, &ours);
    obs.extend(observe(&truth, &theirs));
    clap.set_observations(obs);
    clap.generate();
    let mask = clap.foreign_observations(&truth);
    for (i, o) in clap.observations().iter().enumerate() {
        let w = truth.transform_point([o.x, o.y]);
        // ours lie on the lines (|y| <= 4.5), theirs beyond 6.5
        assert_eq!(mask & (1 << i) != 0, w[1] > 6.0, "observation {i} at {w:?}");
    }
    let all = clap.hypotheses().len();
    assert!(clap.pool_hypotheses(None).count() == all);
    let pooled: Vec<PairHypothesis> = clap.pool_hypotheses(Some(&truth)).copied().collect();
    assert!(!pooled.is_empty() && pooled.len() < all);
    assert!(
        pooled
            .iter()
            .all(|h| mask & (1 << h.obs[0] | 1 << h.obs[1]) == 0)
    );
    // the true pile is kept whole: every pair of our landmarks
    let n = ours.len();
    let at_truth = pooled
        .iter()
        .filter(|h| h.pose.distance(&truth) < 1e-6 && h.pose.heading_error(&truth) < 1e-6)
        .count();
    assert!(at_truth >= n * (n - 1) / 2, "{at_truth} at the truth");
    // switched off, nothing is gated
    let mut off = cfg.clone();
    off.clap.foreign_gate = false;
    let mut clap_off = ClapLocal::new(&off).unwrap();
    clap_off.set_observations(clap.observations().iter().map(|o| RawObservation {
        label: o.label as u8,
        x: o.x,
        y: o.y,
    }));
    clap_off.generate();
    assert_eq!(clap_off.pool_hypotheses(Some(&truth)).count(), all);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Our own landmarks are never gated as foreign: seen from anywhere on
    /// the field and its border, each with an error of any direction up to
    /// `refine_gate_sigmas` (3) sigma of its observed range (the gate's own
    /// allowance, in x or y under any rotation: a disc, not a box of 3 sigma
    /// per body axis, whose corners reach 4.2 sigma in a field axis), and a
    /// prior off by up to 0.1 m and 0.02 rad (inside `foreign_margin_m`).
    #[test]
    fn our_landmarks_are_never_foreign(
        truth in field_pose(),
        errors in proptest::collection::vec((0.0f64..=1.0, -PI..PI), 32),
        prior_err in (-0.1f64..0.1, -0.1f64..0.1, -0.02f64..0.02),
    ) {
        let mut cfg = Config::default();
        cfg.clap.max_landmarks = 32;
        let mut clap = ClapLocal::new(&cfg).unwrap();
        let seen = visible(&truth, clap.map(), 110f64.to_radians(), 8.0);
        let sigmas = cfg.clap.refine_gate_sigmas;
        let obs: Vec<RawObservation> = observe(&truth, &seen)
            .into_iter()
            .zip(&errors)
            .map(|(o, (share, dir))| {
                // the gate knows the observed range only: an error that put
                // the detection nearer (a smaller sigma) is cut to the
                // allowance there, until it is within it (sigma has a
                // positive floor: the cuts end)
                let allowance = |e: f64| {
                    let r = (o.x + e * dir.cos()).hypot(o.y + e * dir.sin());
                    sigmas * cfg.vision.position_sigma(r)
                };
                let mut e = share * allowance(0.0);
                while e > allowance(e) {
                    e = allowance(e);
                }
                RawObservation { x: o.x + e * dir.cos(), y: o.y + e * dir.sin(), ..o }
            })
            .collect();
        clap.set_observations(obs);
        let prior = Pose::new(
            truth.x + prior_err.0,
            truth.y + prior_err.1,
            truth.theta + prior_err.2,
        );
        prop_assert_eq!(clap.foreign_observations(&prior), 0);
    }
}

#[test]
fn hypotheses_off_the_carpet_are_not_generated() {
    let mut cfg = Config::default();
    cfg.clap.max_landmarks = 32;
    let d = cfg.field_dimensions().unwrap();
    let mut clap = ClapLocal::new(&cfg).unwrap();
    // on our field, looking at the neighbouring field only
    let truth = Pose::new(1.8, 3.0, 1.6);
    let theirs = visible(&truth, &neighbour_map(&cfg), 110f64.to_radians(), 8.0);
    assert!(theirs.len() >= 3);
    let obs = observe(&truth, &theirs);
    // without the area, their features matched to ours put the robot on
    // the neighbouring field's spot of our field, shifted off our carpet
    let mut anywhere = ClapLocal::with_map(&cfg.clap, &cfg.vision, clap.map().to_vec());
    anywhere.set_observations(obs.iter().copied());
    anywhere.generate();
    let shift = d.width + 2.0 * d.border;
    let shifted = Pose::new(truth.x, truth.y - shift, truth.theta);
    let at = |hyps: &[PairHypothesis], p: &Pose| {
        hyps.iter()
            .filter(|h| h.pose.distance(p) < 1e-6 && h.pose.heading_error(p) < 1e-6)
            .count()
    };
    let n = theirs.len();
    assert_eq!(at(anywhere.hypotheses(), &shifted), n * (n - 1) / 2);
    clap.set_observations(obs);
    clap.generate();
    let (ax, ay) = (
        d.length / 2.0 + d.border + cfg.clap.area_margin_m,
        d.width / 2.0 + d.border + cfg.clap.area_margin_m,
    );
    assert!(clap.hypotheses().len() < anywhere.hypotheses().len());
    assert!(
        clap.hypotheses()
            .iter()
            .all(|h| h.pose.x.abs() <= ax && h.pose.y.abs() <= ay)
    );
    assert_eq!(at(clap.hypotheses(), &shifted), 0);
    // every hypothesis on the carpet is still there
    let on_carpet = anywhere
        .hypotheses()
        .iter()
        .filter(|h| h.pose.x.abs() <= ax && h.pose.y.abs() <= ay)
        .count();
    assert_eq!(clap.hypotheses().len(), on_carpet);
}

#[test]
fn reason_codes_and_names_are_the_published_ones() {
    // an interface (health reports, docs/inputs.md): may grow at the end,
    // never change
    let names = [
        "non_finite",
        "beyond_range",
        "unknown_label",
        "landmarks_capped",
        "hypotheses_truncated",
        "too_few_landmarks",
        "frame_count_over_capacity",
        "frame_out_of_order",
        "superseded",
        "stream_sample_invalid",
    ];
    assert_eq!(RejectReason::ALL.map(RejectReason::name), names);
}

#[test]
fn a_frame_fits_the_map_where_it_was_seen_and_hardly_elsewhere() {
    let cfg = Config::default();
    let mut clap = ClapLocal::new(&cfg).unwrap();
    let truth = Pose::new(-2.0, 1.0, 0.4);
    let seen: Vec<MapLandmark> = clap
        .map()
        .iter()
        .filter(|l| truth.sees([l.x, l.y], 7.0, 55f64.to_radians()))
        .copied()
        .collect();
    assert!(seen.len() >= 4, "{} in view", seen.len());
    clap.set_observations(observe(&truth, &seen));
    let n = clap.observations().len();
    assert_eq!(clap.fitting(&truth), n);
    // 5 cm and half a degree off: still within the tolerance
    assert_eq!(clap.fitting(&truth.compose(&Pose::new(0.05, 0.0, 0.01))), n);
    // where the robot was before a kidnap, or turned half a turn: hardly any
    for elsewhere in [Pose::new(3.0, -2.0, 2.0), Pose::new(-2.0, 1.0, 0.4 + PI)] {
        let f = clap.fitting(&elsewhere);
        assert!(f * 4 < n, "{f} of {n} fit at {elsewhere:?}");
    }
}

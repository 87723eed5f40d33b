//! Behaviour of the baselines on hand-made synthetic frames.

mod common;

use claploc_baselines::{Amcl, Ilm, IlmVariant};
use claploc_geometry::Pose;
use claploc_offline::Localizer;
use common::{Synth, arc, drive};
use rt_config::{Config, StartPrior};
use scenario::Observation;
use shared_types::{Label, pose_status};

const METHODS: [&str; 3] = ["amcl", "ilm", "ilm-ransac"];

fn make(name: &str, config: &Config, s: &Synth, initial: Option<Pose>) -> Box<dyn Localizer> {
    match name {
        "amcl" => Box::new(Amcl::new(config, &s.map, initial).unwrap()),
        "ilm" => Box::new(Ilm::new(config, &s.map, initial, IlmVariant::Plain).unwrap()),
        "ilm-ransac" => Box::new(Ilm::new(config, &s.map, initial, IlmVariant::Ransac).unwrap()),
        _ => unreachable!(),
    }
}

#[test]
fn each_method_converges_from_a_nearby_start() {
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let start = Pose::new(-2.7, 0.8, 0.38);
    for name in METHODS {
        let mut s = Synth::new(7);
        let config = s.config.clone();
        let mut loc = make(name, &config, &s, Some(start));
        let e = drive(loc.as_mut(), 3.0, |_| truth, |_, p| s.frame(p, false));
        // the 3 % odometry scale error does not matter standing still; the
        // heading drift does, and must be corrected
        let (p, h) = e.last();
        assert!(p < 0.05 && h < 0.02, "{name}: final error {p} m, {h} rad");
        assert!(
            loc.output().status & pose_status::LOCALIZED != 0,
            "{name}: {:b}",
            loc.output().status
        );
    }
}

#[test]
fn each_method_tracks_a_moving_pose() {
    let start = Pose::new(-4.0, -1.5, 0.2);
    for name in METHODS {
        let mut s = Synth::new(11);
        let config = s.config.clone();
        let mut loc = make(name, &config, &s, Some(start));
        let e = drive(
            loc.as_mut(),
            12.0,
            |t| arc(&start, 0.4, 0.15, t),
            |_, p| s.frame(p, true),
        );
        let (p, h) = (e.mean_position(), e.mean_heading());
        assert!(p < 0.12 && h < 0.05, "{name}: mean error {p} m, {h} rad");
        assert_eq!(e.diverged_share(), 0.0, "{name} diverged");
    }
}

#[test]
fn odometry_alone_would_drift_so_the_landmarks_matter() {
    // the same drive with empty frames: the odometry errors of `drive` add up
    let start = Pose::new(-4.0, -1.5, 0.2);
    let s = Synth::new(11);
    let config = s.config.clone();
    let mut loc = make("ilm", &config, &s, Some(start));
    let e = drive(
        loc.as_mut(),
        12.0,
        |t| arc(&start, 0.4, 0.15, t),
        |_, _| Vec::new(),
    );
    assert!(e.last().0 > 0.3, "{}", e.last().0);
    assert!(loc.output().status & pose_status::ODOMETRY_ONLY != 0);
}

/// 120 % false detections on 5 real landmarks per frame.
fn outlier_run(name: &str, seed: u64) -> common::Errors {
    let start = Pose::new(-4.0, -1.5, 0.2);
    let mut s = Synth::new(seed);
    let config = s.config.clone();
    let mut loc = make(name, &config, &s, Some(start));
    drive(
        loc.as_mut(),
        15.0,
        |t| arc(&start, 0.4, 0.15, t),
        |_, p| s.frame_with_outliers(p, 5, 1.2),
    )
}

#[test]
fn ilm_diverges_with_false_detections_and_ransac_holds() {
    let mut plain = 0.0;
    let mut ransac = 0.0;
    for seed in [1, 2, 3] {
        plain += outlier_run("ilm", seed).diverged_share() / 3.0;
        ransac += outlier_run("ilm-ransac", seed).diverged_share() / 3.0;
    }
    // the paper: above 40 % false detections ILM spends over half of its
    // trajectory diverged
    assert!(plain > 0.3, "ILM diverged only {plain}");
    assert!(ransac < 0.1, "ILM-RANSAC diverged {ransac}");
}

fn kidnap_run(mut config: Config, seed: u64) -> common::Errors {
    // the robot is carried 2.5 m within the own half while odometry sees nothing
    let before = Pose::new(-4.0, -2.0, 0.0);
    let after = Pose::new(-3.0, 0.5, 0.6);
    config.amcl.inject_own_half = true;
    config.amcl.seed = seed;
    let mut s = Synth::new(seed);
    let mut loc = Amcl::new(&config, &s.map, Some(before)).unwrap();
    drive(&mut loc, 1.0, |_| before, |_, p| s.frame(p, true));
    drive(&mut loc, 10.0, |_| after, |_, p| s.frame(p, true))
}

#[test]
fn amcl_recovers_from_a_kidnap_by_injection_and_plain_mcl_does_not() {
    let config = Config::default();
    let mut plain = config.clone();
    plain.amcl.alpha_slow = 0.0;
    plain.amcl.alpha_fast = 0.0;
    for seed in [1, 2] {
        let e = kidnap_run(config.clone(), seed);
        let (p, h) = e.last();
        assert!(
            p < 0.2 && h < 0.1,
            "seed {seed}: aMCL after kidnap {p} m, {h} rad"
        );
        let e = kidnap_run(plain.clone(), seed);
        let (p, _) = e.last();
        assert!(
            p > 0.5,
            "seed {seed}: plain MCL recovered ({p} m): the test shows nothing"
        );
    }
}

#[test]
fn amcl_injects_only_when_the_likelihood_drops() {
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let mut s = Synth::new(3);
    let config = s.config.clone();
    let mut amcl = Amcl::new(&config, &s.map, Some(truth)).unwrap();
    drive(&mut amcl, 5.0, |_| truth, |_, p| s.frame(p, true));
    let (fast, slow) = amcl.likelihood_averages();
    assert!(fast > 0.0 && slow > 0.0);
    assert_eq!(amcl.injected_total(), 0, "tracking well: nothing injected");
    assert!(amcl.spread() < 0.2, "{}", amcl.spread());
}

#[test]
fn amcl_without_an_initial_pose_starts_uniform_on_the_own_half() {
    let s = Synth::new(5);
    let mut config = s.config.clone();
    assert_eq!(config.localize.start_prior, StartPrior::OwnHalf);
    let amcl = Amcl::new(&config, &s.map, None).unwrap();
    let out = amcl.output();
    assert!(out.status & pose_status::NOT_LOCALIZED != 0);
    assert!(out.status & pose_status::ODOMETRY_ONLY != 0);
    // uniform over x in [-8, 0] (adult-size with its border): mean near -4
    assert!(
        (out.pose.x + 4.0).abs() < 0.5 && out.pose.y.abs() < 0.5,
        "{:?}",
        out.pose
    );
    assert!(amcl.spread() > 2.0, "{}", amcl.spread());
    config.localize.start_prior = StartPrior::None;
    let amcl = Amcl::new(&config, &s.map, None).unwrap();
    assert!(amcl.output().pose.x.abs() < 0.5, "{:?}", amcl.output().pose);
}

#[test]
fn amcl_localizes_globally_when_its_particles_reach_the_basin() {
    // global localization from the own-half prior: with many particles on a
    // view of the own penalty area and goal. Not every seed succeeds (a
    // stable wrong mode gives no likelihood drop to trigger injection);
    // seed 1 is one that does, and then the output says localized.
    let truth = Pose::new(-4.0, 0.5, 3.0);
    let mut s = Synth::new(1);
    let mut config = s.config.clone();
    config.amcl.particles = 5000;
    let mut amcl = Amcl::new(&config, &s.map, None).unwrap();
    let e = drive(&mut amcl, 3.0, |_| truth, |_, p| s.frame(p, true));
    let (p, h) = e.last();
    assert!(p < 0.1 && h < 0.05, "{p} m, {h} rad");
    assert!(amcl.output().status & pose_status::LOCALIZED != 0);
}

#[test]
fn ilm_bootstraps_from_the_own_half_centre() {
    // the guess is (-3.5, 0, 0); plain ILM needs the truth within its basin,
    // RANSAC finds it from farther (bootstrap gates, no heading gate)
    for (variant, truth) in [
        (IlmVariant::Plain, Pose::new(-3.1, 0.3, 0.1)),
        (IlmVariant::Ransac, Pose::new(-2.4, 0.9, 0.25)),
        // 4.4 m from the guess, near the halfway line (where only the
        // heading tells the pose from its mirror)
        (IlmVariant::Ransac, Pose::new(-0.3, -3.0, 0.2)),
    ] {
        let mut s = Synth::new(9);
        let config = s.config.clone();
        let mut ilm = Ilm::new(&config, &s.map, None, variant).unwrap();
        assert!(!ilm.is_localized());
        assert!(ilm.output().status & pose_status::NOT_LOCALIZED != 0);
        let e = drive(&mut ilm, 2.0, |_| truth, |_, p| s.frame(p, true));
        assert!(ilm.is_localized(), "{variant:?}");
        let (p, h) = e.last();
        assert!(p < 0.1 && h < 0.05, "{variant:?}: {p} m, {h} rad");
    }
}

fn run_outputs(name: &str, seed: u64) -> Vec<(u64, u64, u64)> {
    let start = Pose::new(-4.0, -1.5, 0.2);
    let mut s = Synth::new(21);
    let mut config = s.config.clone();
    config.amcl.seed = seed;
    config.ilm.seed = seed;
    let mut loc = make(name, &config, &s, Some(start));
    let mut out = Vec::new();
    let mut odo = Pose::IDENTITY;
    for k in 0..90 {
        let t = k as f64 / 30.0;
        odo = odo.compose(&Pose::new(0.013, 0.0, 0.005));
        loc.odometry(t, &odo);
        let f = s.frame_with_outliers(&arc(&start, 0.4, 0.15, t), 5, 0.6);
        loc.landmarks(t, &f);
        let p = loc.output().pose;
        out.push((p.x.to_bits(), p.y.to_bits(), p.theta.to_bits()));
    }
    out
}

#[test]
fn deterministic_for_the_same_seed() {
    for name in METHODS {
        assert_eq!(run_outputs(name, 4), run_outputs(name, 4), "{name}");
    }
    assert_ne!(run_outputs("amcl", 4), run_outputs("amcl", 5));
}

fn obs(label: Label, x: f64, y: f64) -> Observation {
    Observation {
        label,
        x,
        y,
        confidence: None,
    }
}

#[test]
fn bad_and_degenerate_frames_do_not_panic() {
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let s = Synth::new(1);
    let frames: Vec<Vec<Observation>> = vec![
        vec![],
        vec![obs(Label::X, 2.0, 0.0)],
        vec![obs(Label::G, 1.0, 1.0), obs(Label::G, 1.0, 1.0)],
        vec![
            obs(Label::L, f64::NAN, 0.0),
            obs(Label::T, 1.0, f64::INFINITY),
        ],
        vec![obs(Label::L, 1e300, -1e300), obs(Label::T, 25.0, 0.0)],
        (0..40)
            .map(|i| obs(Label::ALL[i % 4], 0.1 * i as f64, -0.05 * i as f64))
            .collect(),
    ];
    for initial in [Some(truth), None] {
        for name in METHODS {
            let config = s.config.clone();
            let mut loc = make(name, &config, &s, initial);
            loc.odometry(0.0, &Pose::IDENTITY);
            loc.odometry(0.01, &Pose::new(f64::NAN, 0.0, 0.0));
            loc.odometry(0.02, &Pose::new(1e6, -1e6, 1e9));
            for (i, f) in frames.iter().enumerate() {
                loc.landmarks(0.03 + i as f64 * 0.03, f);
                loc.odometry(0.04 + i as f64 * 0.03, &Pose::new(1e6, -1e6, 1e9));
                let out = loc.output();
                assert!(out.pose.is_finite(), "{name} frame {i}: {:?}", out.pose);
            }
        }
    }
    // the counters say what was skipped
    let config = s.config.clone();
    let mut ilm = Ilm::new(&config, &s.map, Some(truth), IlmVariant::Plain).unwrap();
    ilm.odometry(0.0, &Pose::new(f64::NAN, 0.0, 0.0));
    ilm.landmarks(0.0, &frames[3]);
    ilm.landmarks(0.0, &frames[4]);
    let c = ilm.counters();
    assert_eq!(
        (c.rejected_odometry, c.rejected_observations, c.frames),
        (1, 4, 2)
    );
    let out = ilm.output();
    assert!(out.status & pose_status::ODOMETRY_ONLY != 0);
    assert_eq!(out.pose, truth, "rejected input must not move the pose");
}

#[test]
fn all_false_frames_do_not_move_ilm_ransac() {
    // no real landmark, only false ones: RANSAC finds no consistent set
    // (its hypotheses need ransac_min_inliers) and keeps odometry
    let truth = Pose::new(-3.0, 1.0, 0.3);
    let mut s = Synth::new(2);
    let config = s.config.clone();
    let mut ransac = Ilm::new(&config, &s.map, Some(truth), IlmVariant::Ransac).unwrap();
    ransac.odometry(0.0, &Pose::IDENTITY);
    for k in 0..60 {
        let f = s.false_detections(3);
        ransac.landmarks(k as f64 / 30.0, &f);
    }
    let out = ransac.output();
    assert!(out.pose.is_finite());
    assert!(
        out.pose.distance(&truth) < 0.5,
        "RANSAC moved to {:?} on false detections only",
        out.pose
    );
}

#[test]
fn invalid_setup_is_a_clear_error() {
    let s = Synth::new(1);
    let mut config = s.config.clone();
    config.amcl.alpha_slow = 0.9;
    let e = Amcl::new(&config, &s.map, None).err().unwrap().to_string();
    assert!(e.contains("amcl.alpha_slow"), "{e}");
    let config = s.config.clone();
    let e = Ilm::new(
        &config,
        &s.map,
        Some(Pose::new(f64::NAN, 0.0, 0.0)),
        IlmVariant::Plain,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("non-finite"), "{e}");
    let mut empty = s.map.clone();
    empty.landmarks.clear();
    assert!(Amcl::new(&config, &empty, None).is_err());
}

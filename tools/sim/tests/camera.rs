//! The camera model: field of view, range, cap, exact noiseless geometry,
//! the outlier ratio, and the noise bounds.

use claploc_geometry::{Pose, wrap_angle};
use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise};
use rt_config::FieldDimensions;
use scenario::{LandmarkRecord, Scenario};

/// Noiseless, no raw IMU, truth at every tick (every frame has its true pose).
fn exact(kind: TrajectoryKind, duration: f64) -> SimOptions {
    SimOptions {
        trajectory: kind,
        duration: Some(duration),
        raw_imu: false,
        truth_hz: 500,
        ..SimOptions::default()
    }
    .noiseless()
}

fn truth_at(s: &Scenario, t: f64) -> Pose {
    let i = s.truth.partition_point(|p| p.t < t - 1e-9);
    assert!((s.truth[i].t - t).abs() < 1e-9, "no truth at {t}");
    s.truth[i].pose
}

/// Whether an observation maps exactly onto a map landmark of its label.
fn on_map(map: &rt_config::LandmarkMap, pose: &Pose, o: &scenario::Observation) -> bool {
    let w = pose.transform_point([o.x, o.y]);
    map.landmarks
        .iter()
        .any(|l| l.label == o.label && (l.x - w[0]).abs() < 1e-9 && (l.y - w[1]).abs() < 1e-9)
}

#[test]
fn noiseless_observations_are_in_view_and_map_back_onto_landmarks() {
    let opts = exact(TrajectoryKind::Tour, 120.0);
    let s = claploc_sim::generate(&opts).unwrap();
    let map = FieldDimensions::ADULT_SIZE.landmark_map();
    let mut seen = 0;
    let mut capped = 0;
    for f in &s.landmarks {
        let pose = truth_at(&s, f.t);
        let pan =
            opts.head_pan_amplitude * (std::f64::consts::TAU * f.t / opts.head_pan_period).sin();
        assert!(f.observations.len() <= opts.max_landmarks);
        if f.observations.len() == opts.max_landmarks {
            capped += 1;
        }
        let mut last_range = 0.0;
        for o in &f.observations {
            let range = o.x.hypot(o.y);
            assert!(range <= opts.max_range + 1e-12, "beyond range: {range}");
            let off = wrap_angle(o.y.atan2(o.x) - pan).abs();
            assert!(off <= opts.fov / 2.0 + 1e-12, "outside the view by {off}");
            assert!(on_map(&map, &pose, o), "t {}: {o:?} is not on the map", f.t);
            assert!(range >= last_range, "not closest first");
            last_range = range;
            seen += 1;
        }
    }
    assert!(seen > 3 * s.landmarks.len(), "hardly anything seen: {seen}");
    assert!(capped > 0, "the cap never applied on a tour");
    // look-down periods: empty frames at 19..20 s, 39..40 s, ...
    assert!(
        s.landmarks
            .iter()
            .filter(|f| f.t.rem_euclid(20.0) >= 19.0)
            .all(|f| f.observations.is_empty())
    );
    // 40 Hz on average
    let rate = (s.landmarks.len() - 1) as f64 / s.landmarks.last().unwrap().t;
    assert!((rate - 40.0).abs() < 0.01, "{rate}");
}

#[test]
fn the_cap_keeps_the_closest() {
    let open = SimOptions {
        max_landmarks: 100,
        miss_prob: 0.1,
        ..exact(TrajectoryKind::Tour, 60.0)
    };
    let capped = SimOptions {
        max_landmarks: 3,
        ..open.clone()
    };
    let a = claploc_sim::generate(&open).unwrap();
    let b = claploc_sim::generate(&capped).unwrap();
    assert_eq!(a.landmarks.len(), b.landmarks.len());
    let mut cut = 0;
    for (fa, fb) in a.landmarks.iter().zip(&b.landmarks) {
        let n = fa.observations.len().min(3);
        assert_eq!(&fa.observations[..n], &fb.observations[..]);
        if fa.observations.len() > 3 {
            cut += 1;
        }
    }
    assert!(cut > 100);
}

fn count_real_and_false(s: &Scenario) -> (usize, usize) {
    let map = s.header.field.landmark_map();
    let (mut real, mut fake) = (0, 0);
    for LandmarkRecord { t, observations } in &s.landmarks {
        let pose = truth_at(s, *t);
        for o in observations {
            if on_map(&map, &pose, o) {
                real += 1;
            } else {
                fake += 1;
            }
        }
    }
    (real, fake)
}

#[test]
fn outlier_ratio_is_met_on_average() {
    // the paper's test: R false detections appended per real one after the
    // detector's cap; measured with the default cap of 7
    let plain = claploc_sim::generate(&exact(TrajectoryKind::Tour, 400.0)).unwrap();
    let (real0, fake0) = count_real_and_false(&plain);
    assert_eq!(fake0, 0);
    for ratio in [0.2, 0.7, 1.2] {
        let opts = SimOptions {
            outlier_ratio: ratio,
            ..exact(TrajectoryKind::Tour, 400.0)
        };
        assert_eq!(opts.max_landmarks, SimOptions::default().max_landmarks);
        let s = claploc_sim::generate(&opts).unwrap();
        let (real, fake) = count_real_and_false(&s);
        let measured = fake as f64 / real as f64;
        assert!(real > 20_000, "{real}");
        assert_eq!(real, real0, "false detections pushed real ones out");
        assert!(
            (measured - ratio).abs() <= 0.02 * ratio,
            "ratio {ratio}: measured {measured} over {real} real detections"
        );
    }
}

#[test]
fn false_detections_are_appended_after_the_cap() {
    // every frame: the real features (ours, the neighbour field's,
    // bystanders) within the cap, then floor or ceil of ratio x ours added
    let base = SimOptions {
        neighbour_field: true,
        bystanders: 8,
        ..exact(TrajectoryKind::Tour, 120.0)
    };
    let ratio = 1.3;
    let a = claploc_sim::generate(&base).unwrap();
    let b = claploc_sim::generate(&SimOptions {
        outlier_ratio: ratio,
        ..base.clone()
    })
    .unwrap();
    let map = a.header.field.landmark_map();
    let (mut full, mut most) = (0, 0);
    for (fa, fb) in a.landmarks.iter().zip(&b.landmarks) {
        assert!(fa.observations.len() <= base.max_landmarks);
        if fa.observations.len() == base.max_landmarks {
            full += 1;
        }
        for o in &fa.observations {
            assert!(fb.observations.contains(o), "t {}: {o:?} pushed out", fa.t);
        }
        let pose = truth_at(&a, fa.t);
        let ours = fa
            .observations
            .iter()
            .filter(|o| on_map(&map, &pose, o))
            .count();
        let added = fb.observations.len() - fa.observations.len();
        let want = ratio * ours as f64;
        assert!(
            added == want.floor() as usize || added == want.ceil() as usize,
            "t {}: {added} false for {ours} real",
            fa.t
        );
        most = most.max(fb.observations.len());
        // still closest first
        assert!(
            fb.observations
                .windows(2)
                .all(|w| w[0].x.hypot(w[0].y) <= w[1].x.hypot(w[1].y))
        );
    }
    assert!(full > 100, "the cap hardly applied: {full} full frames");
    assert!(most > base.max_landmarks, "{most}");
    let opts = SimOptions {
        outlier_ratio: ratio,
        ..base
    };
    assert!(most <= opts.max_frame_detections(), "{most}");
    assert!(opts.max_frame_detections() <= shared_types::MAX_LANDMARKS);
}

#[test]
fn frames_that_would_overflow_a_landmark_frame_are_rejected() {
    let ok = SimOptions {
        outlier_ratio: 1.2,
        ..SimOptions::default()
    };
    assert_eq!(ok.max_frame_detections(), 7 + 9);
    assert!(ok.validate().is_ok());
    let too_many = SimOptions {
        outlier_ratio: 4.0,
        ..SimOptions::default()
    };
    assert_eq!(too_many.max_frame_detections(), 7 + 28);
    let e = too_many.validate().unwrap_err();
    assert_eq!(e.option, "outlier_ratio");
    assert!(e.message.contains("32"), "{e}");
    // a smaller cap leaves room for the same ratio
    assert!(
        SimOptions {
            max_landmarks: 6,
            ..too_many
        }
        .validate()
        .is_ok()
    );
}

#[test]
fn outliers_do_not_change_the_real_detections() {
    let base = exact(TrajectoryKind::Box, 30.0);
    let a = claploc_sim::generate(&base).unwrap();
    let b = claploc_sim::generate(&SimOptions {
        outlier_ratio: 1.0,
        ..base.clone()
    })
    .unwrap();
    let map = a.header.field.landmark_map();
    for (fa, fb) in a.landmarks.iter().zip(&b.landmarks) {
        let pose = truth_at(&b, fb.t);
        let real: Vec<_> = fb
            .observations
            .iter()
            .filter(|o| on_map(&map, &pose, o))
            .copied()
            .collect();
        assert_eq!(real, fa.observations);
    }
}

#[test]
fn neighbour_field_and_bystanders_add_false_features() {
    let base = SimOptions {
        max_landmarks: 1000,
        ..exact(TrajectoryKind::Tour, 60.0)
    };
    let plain = count_real_and_false(&claploc_sim::generate(&base).unwrap());
    assert_eq!(plain.1, 0);
    let nb = SimOptions {
        neighbour_field: true,
        ..base.clone()
    };
    let (real, fake) = count_real_and_false(&claploc_sim::generate(&nb).unwrap());
    assert_eq!(real, plain.0);
    assert!(fake > 100, "neighbour field seen {fake} times");
    let by = SimOptions {
        bystanders: 10,
        ..base
    };
    let s = claploc_sim::generate(&by).unwrap();
    let (real, fake) = count_real_and_false(&s);
    assert_eq!(real, plain.0);
    assert!(fake > 100, "bystanders seen {fake} times");
    // bystanders are fixed in the world: few distinct places
    let mut places: Vec<(i64, i64)> = Vec::new();
    let map = s.header.field.landmark_map();
    for f in &s.landmarks {
        let pose = truth_at(&s, f.t);
        for o in f.observations.iter().filter(|o| !on_map(&map, &pose, o)) {
            let w = pose.transform_point([o.x, o.y]);
            let key = ((w[0] * 1e6).round() as i64, (w[1] * 1e6).round() as i64);
            if !places.contains(&key) {
                places.push(key);
            }
        }
    }
    assert!(places.len() <= 10, "{} places", places.len());
}

#[test]
fn noise_stays_within_its_bounds() {
    // the same scenario without noise has the same detections (visibility is
    // decided on the true positions; the cap never binds here): every noisy
    // observation must have an exact one of its label within the bound
    let exact_opts = SimOptions {
        max_landmarks: 1000,
        ..exact(TrajectoryKind::Box, 60.0)
    };
    let clean = claploc_sim::generate(&exact_opts).unwrap();
    let vision = rt_config::VisionConfig::default();
    for noise in [VisionNoise::Uniform { amp: 0.5 }, VisionNoise::PaperReal] {
        let s = claploc_sim::generate(&SimOptions {
            noise,
            ..exact_opts.clone()
        })
        .unwrap();
        assert_eq!(s.landmarks.len(), clean.landmarks.len());
        let mut max_share: f64 = 0.0;
        let mut n = 0;
        for (fn_, fc) in s.landmarks.iter().zip(&clean.landmarks) {
            assert_eq!(fn_.observations.len(), fc.observations.len());
            for o in &fn_.observations {
                let share = fc
                    .observations
                    .iter()
                    .filter(|e| e.label == o.label)
                    .map(|e| {
                        let allowed = match noise {
                            VisionNoise::PaperReal => {
                                let r = e.x.hypot(e.y);
                                vision.error_share(r) * r
                            }
                            _ => 0.5,
                        };
                        (o.x - e.x).abs().max((o.y - e.y).abs()) / allowed
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(share <= 1.0 + 1e-9, "{noise:?}: error {share} x the bound");
                max_share = max_share.max(share);
                n += 1;
            }
        }
        assert!(
            n > 1000 && max_share > 0.8,
            "{noise:?}: noise hardly used ({max_share})"
        );
    }
}

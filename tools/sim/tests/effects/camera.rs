//! The camera's effects: latency, correlated noise, range scale and bearing offset, sway, other robots.

use super::*;
use claploc_geometry::wrap_angle;
use claploc_sim::{CameraProjection, SimOptions, TrajectoryKind};
use rt_config::FieldDimensions;
use scenario::{Observation, Scenario};

#[test]
fn frames_are_stamped_after_their_exposure_with_the_same_detections() {
    let base = SimOptions {
        duration: Some(30.0),
        outlier_ratio: 0.5,
        ..SimOptions::default()
    };
    let clean = run(&base);
    let (fixed, jitter) = (0.04, 0.01);
    let late = run(&SimOptions {
        frame_latency: fixed,
        frame_latency_jitter: jitter,
        ..base
    });
    // the frames whose stamp falls after the end never arrive
    let arrived = late.landmarks.len();
    assert!(arrived < clean.landmarks.len() && arrived + 4 > clean.landmarks.len());
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (a, b) in late.landmarks.iter().zip(&clean.landmarks) {
        let d = a.t - b.t;
        assert!(
            d >= fixed - 1e-12 && d <= fixed + jitter + 1e-12,
            "stamp - exposure {d}"
        );
        (lo, hi) = (lo.min(d), hi.max(d));
        assert_eq!(a.observations, b.observations);
    }
    assert!(hi - lo > 0.8 * jitter, "jitter spread {}", hi - lo);
    assert!(late.imu == clean.imu && late.truth == clean.truth);
}

/// Each detection of a map landmark with the landmark it is (the nearest
/// of its label), its true body-frame position and the frame's index.
pub(crate) fn matched(s: &Scenario) -> Vec<(usize, usize, [f64; 2], Observation)> {
    let map = FieldDimensions::ADULT_SIZE.landmark_map();
    let mut out = Vec::new();
    for (n, f) in s.landmarks.iter().enumerate() {
        let pose = truth_at(s, f.t);
        for o in &f.observations {
            let w = pose.transform_point([o.x, o.y]);
            let best = map
                .landmarks
                .iter()
                .enumerate()
                .filter(|(_, l)| l.label == o.label)
                .min_by(|a, b| {
                    let da = (a.1.x - w[0]).hypot(a.1.y - w[1]);
                    let db = (b.1.x - w[0]).hypot(b.1.y - w[1]);
                    da.total_cmp(&db)
                })
                .unwrap();
            let b = pose.inverse_transform_point([best.1.x, best.1.y]);
            out.push((n, best.0, b, *o));
        }
    }
    out
}

#[test]
fn correlated_noise_is_gauss_markov_with_its_sigma_and_time_constant() {
    let (sigma, tau) = (0.02, 0.3);
    let s = run(&SimOptions {
        correlated_noise: sigma,
        correlated_noise_tau: tau,
        head_pan_amplitude: 0.0,
        raw_imu: false,
        ..exact(TrajectoryKind::Tour, 400.0)
    });
    // relative error per (frame, landmark)
    let mut err: std::collections::HashMap<(usize, usize), [f64; 2]> = Default::default();
    for (n, id, b, o) in matched(&s) {
        let r = b[0].hypot(b[1]);
        err.insert((n, id), [(o.x - b[0]) / r, (o.y - b[1]) / r]);
    }
    assert!(err.len() > 20_000, "{} detections", err.len());
    let sd = rms(err.values().flat_map(|e| *e));
    assert!((sd / sigma - 1.0).abs() < 0.1, "sd {sd}");
    // frames are 1/40 s apart: tau is 12 frames
    let lag = (tau * 40.0f64).round() as usize;
    let (mut num, mut den_a, mut den_b) = (0.0, 0.0, 0.0);
    for (&(n, id), e) in &err {
        if let Some(f) = err.get(&(n + lag, id)) {
            for i in 0..2 {
                num += e[i] * f[i];
                den_a += e[i] * e[i];
                den_b += f[i] * f[i];
            }
        }
    }
    let rho = num / (den_a * den_b).sqrt();
    let want = (-1.0f64).exp();
    assert!(
        (rho - want).abs() < 0.06,
        "autocorrelation at tau {rho}, want {want}"
    );
}

#[test]
fn range_scale_and_bearing_offset_are_visible_in_the_detections() {
    let base = exact(TrajectoryKind::C, 30.0);
    let clean = run(&base);
    let (k, d) = (0.03, 1f64.to_radians());
    let off = run(&SimOptions {
        range_scale_error: k,
        bearing_offset: d,
        ..base
    });
    let mut n = 0;
    for (a, b) in off.landmarks.iter().zip(&clean.landmarks) {
        assert_eq!(a.observations.len(), b.observations.len());
        for (oa, ob) in a.observations.iter().zip(&b.observations) {
            let (ra, rb) = (oa.x.hypot(oa.y), ob.x.hypot(ob.y));
            assert!((ra / rb - (1.0 + k)).abs() < 1e-9);
            let db = wrap_angle(oa.y.atan2(oa.x) - ob.y.atan2(ob.x));
            assert!((db - d).abs() < 1e-9, "{db}");
            n += 1;
        }
    }
    assert!(n > 1000);
}

#[test]
fn sway_tilts_the_ground_projection_by_the_torso_attitude() {
    let base = SimOptions {
        raw_imu: false,
        max_landmarks: 100,
        ..exact(TrajectoryKind::Zigzag, 60.0)
    };
    let clean = run(&base);
    let (roll, pitch) = (1.5f64.to_radians(), 1f64.to_radians());
    let sway = SimOptions {
        sway_roll: roll,
        sway_pitch: pitch,
        ..base.clone()
    };
    let stereo = run(&sway);
    // the heading and the path are not swayed (the position is the held
    // IMU sample's double integral: the same to micrometres)
    for (a, b) in stereo.truth.iter().zip(&clean.truth) {
        assert!((a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y) < 1e-6);
        assert!(wrap_angle(a.pose.theta - b.pose.theta).abs() < 1e-12);
    }
    // (range, error) of each detection against the same-label detection
    // of the unswayed frame nearest to it
    let errors = |s: &Scenario| -> Vec<(f64, f64)> {
        let mut v = Vec::new();
        for (a, b) in s.landmarks.iter().zip(&clean.landmarks) {
            assert_eq!(a.t, b.t);
            for oa in &a.observations {
                let best = b
                    .observations
                    .iter()
                    .filter(|ob| ob.label == oa.label)
                    .map(|ob| (ob.x.hypot(ob.y), (oa.x - ob.x).hypot(oa.y - ob.y)))
                    .min_by(|x, y| x.1.total_cmp(&y.1));
                v.extend(best);
            }
        }
        v
    };
    let h = base.body_height;
    let tilt = roll.hypot(pitch);
    // stereo: a tilt moves a point by about h * tilt (plus r (1 - cos))
    let e = errors(&stereo);
    let worst = e
        .iter()
        .map(|&(r, d)| d / (h * tilt + r * tilt * tilt))
        .fold(0.0, f64::max);
    assert!(worst <= 1.0 + 1e-9, "beyond the bound: {worst}");
    assert!(e.iter().any(|&(_, d)| d > 0.3 * h * tilt), "no sway seen");
    // ground plane: the error grows with the range squared and the bob enters
    let ground = run(&SimOptions {
        camera_projection: CameraProjection::Ground,
        ..sway
    });
    let g = errors(&ground);
    let mean = |lo: f64, hi: f64| {
        let sel: Vec<f64> = g
            .iter()
            .filter(|x| x.0 >= lo && x.0 < hi)
            .map(|x| x.1)
            .collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    let (near, far) = (mean(0.5, 2.0), mean(4.0, 6.0));
    assert!(far > 4.0 * near, "near {near} far {far}");
    assert!(far > 0.1, "far {far}");
    let bob_only = run(&SimOptions {
        camera_projection: CameraProjection::Ground,
        ..base
    });
    assert!(bob_only.landmarks != clean.landmarks);
}

#[test]
fn other_robots_hide_what_is_behind_them_and_show_false_x_and_t_at_their_feet() {
    let base = SimOptions {
        max_landmarks: 100,
        raw_imu: false,
        ..exact(TrajectoryKind::Tour, 200.0)
    };
    let clean = run(&base);
    let s = run(&SimOptions {
        other_robots: 4,
        robot_false_detection: 1.0,
        ..base
    });
    let map = FieldDimensions::ADULT_SIZE.landmark_map();
    let (mut feet, mut hidden) = (0, 0);
    for (a, b) in s.landmarks.iter().zip(&clean.landmarks) {
        let pose = truth_at(&s, a.t);
        let on_map = |o: &Observation| {
            let w = pose.transform_point([o.x, o.y]);
            map.landmarks
                .iter()
                .any(|l| l.label == o.label && (l.x - w[0]).hypot(l.y - w[1]) < 1e-9)
        };
        let robots: Vec<&Observation> = a.observations.iter().filter(|o| !on_map(o)).collect();
        assert!(robots.len() <= 4);
        assert!(
            robots
                .iter()
                .all(|o| matches!(o.label, shared_types::Label::X | shared_types::Label::T))
        );
        feet += robots.len();
        // every landmark of the frame without robots is seen unless a robot hides it
        for o in &b.observations {
            let seen = a.observations.contains(o);
            let (r, bearing) = (o.x.hypot(o.y), o.y.atan2(o.x));
            let behind = robots.iter().any(|f| {
                let rf = f.x.hypot(f.y);
                rf < r
                    && wrap_angle(bearing - f.y.atan2(f.x)).abs()
                        < (claploc_sim::ROBOT_RADIUS / rf).asin()
            });
            if behind {
                assert!(!seen, "t {}: {o:?} seen through a robot", a.t);
            }
            if !seen {
                hidden += 1;
            }
        }
        assert!(a.observations.iter().filter(|o| on_map(o)).count() <= b.observations.len());
    }
    assert!(feet > 100, "{feet} false detections at robots' feet");
    assert!(hidden > 20, "{hidden} landmarks hidden");
}

//! The estimator on a synthetic walk: the robot weaves across the field,
//! the frames carry a known scale, bearing offset and latency, the fixes
//! are what CLAP gives from the corrected detections (exact up to noise).

use super::*;
use claploc_geometry::PoseHistory;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rt_config::{Config, MapLandmark};

/// Gaussian by Box-Muller (the tests' own; the crate has no distributions).
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.gen_range(1e-12..1.0);
    let v: f64 = rng.gen_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (2.0 * core::f64::consts::PI * v).cos()
}

/// The true poses every 2 ms: 0.3 m/s with a weaving yaw rate, the torso
/// yawing `yaw` (rad) either way once per 1 s stride on top.
struct Walk {
    truth: Vec<(f64, Pose)>,
}

/// The stride's angular frequency, rad/s.
const STRIDE_W: f64 = 2.0 * core::f64::consts::PI;

impl Walk {
    fn new(duration: f64, yaw: f64) -> Self {
        let dt = 0.002;
        let mut truth = Vec::new();
        let mut p = truth_start();
        let mut t = 0.0;
        while t <= duration + 1e-9 {
            truth.push((
                t,
                Pose {
                    theta: p.theta + yaw * (STRIDE_W * t).sin(),
                    ..p
                },
            ));
            let omega = 0.5 * (2.0 * core::f64::consts::PI * t / 7.0).sin();
            let (sn, cs) = p.theta.sin_cos();
            p = Pose::new(
                p.x + 0.3 * dt * cs,
                p.y + 0.3 * dt * sn,
                p.theta + omega * dt,
            );
            t += dt;
        }
        Self { truth }
    }

    fn at(&self, t: f64) -> Pose {
        let i = ((t / 0.002).round() as usize).min(self.truth.len() - 1);
        self.truth[i].1
    }
}

/// A camera without errors: scale 1, no bearing offset, no latency.
const NONE: [f64; 3] = [1.0, 0.0, 0.0];

/// Uniform in [-1, 1].
fn rng_uniform(rng: &mut ChaCha8Rng) -> f64 {
    rng.gen_range(-1.0..=1.0)
}

/// Where the walk starts.
fn truth_start() -> Pose {
    Pose::new(-5.0, -1.5, 0.1)
}

/// The default config, turned on, the bearing learned too.
fn on() -> CalibrationConfig {
    CalibrationConfig {
        enabled: true,
        learn_bearing: true,
        ..CalibrationConfig::default()
    }
}

fn map() -> Vec<MapLandmark> {
    Config::default()
        .field_dimensions()
        .unwrap()
        .landmark_map()
        .landmarks
}

/// Runs `cal` over `duration` s of 40 Hz frames of a camera with `camera`
/// (scale, bearing, latency); returns it.
fn run(camera: [f64; 3], duration: f64, seed: u64, cal: Calibrator) -> Calibrator {
    run_with(camera, duration, seed, [0.0, 0.0], 1.0, cal)
}

/// [`run`] with an odometry whose every 2 ms step errs by up to
/// `odometry_noise[0]` m and rad (uniform; the paper's simulated odometry
/// has 0.02 every 10 ms) and, sideways, by a random slip of
/// `odometry_noise[1]` m per half-second step (Gaussian: the stance foot
/// sliding on turf, so the odometry's direction of walking wanders), and
/// detections noisier than the vision model by `detection_noise` (1: as
/// the model says).
fn run_with(
    camera: [f64; 3],
    duration: f64,
    seed: u64,
    odometry_noise: [f64; 2],
    detection_noise: f64,
    cal: Calibrator,
) -> Calibrator {
    run_gait(
        camera,
        duration,
        seed,
        odometry_noise,
        detection_noise,
        [0.0, 0.0],
        [0.0, 0.0],
        cal,
    )
}

/// [`run_with`] on a walk whose torso yaws `gait[0]` (rad) either way
/// once per stride, and whose fixes' heading errs by `gait[1]` (rad) in
/// step with that yaw rate (every detection turned by `gait[1] cos`, as
/// the torso's roll in a monocular ground projection does). The torso also
/// pitches by `sway[0]` (rad) either way once per step and rolls by twice
/// that once per stride, the frames carry that attitude, and a detector
/// that takes the camera for level at `1 / sway[1]` m leaves it in the
/// ranges ([`undo_tilt`]'s model; `sway[1] = 0`: a stereo camera).
#[allow(clippy::too_many_arguments)]
fn run_gait(
    camera: [f64; 3],
    duration: f64,
    seed: u64,
    odometry_noise: [f64; 2],
    detection_noise: f64,
    gait: [f64; 2],
    sway: [f64; 2],
    mut cal: Calibrator,
) -> Calibrator {
    let walk = Walk::new(duration + 1.0, gait[0]);
    let vision = Config::default().vision;
    let map = map();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // the odometry frame: the field turned and shifted
    let odo_of = Pose::new(1.0, 2.0, 0.7);
    let mut odometry =
        PoseHistory::<claploc_geometry::frame::Odometry, claploc_geometry::frame::Body>::new(512);
    let mut odo_rng = ChaCha8Rng::seed_from_u64(seed + 1000);
    let mut odo_pose = odo_of.compose(&walk.at(0.0));
    let mut last_truth = walk.at(0.0);
    let mut next_odo = 0.0;
    let [k, beta, latency] = camera;
    let mut t = 1.0;
    let mut matches = Vec::new();
    while t < duration {
        while next_odo <= t + 1e-9 {
            // the true step in the body frame, with the odometry's error
            let truth = walk.at(next_odo);
            let step = last_truth.inverse().compose(&truth);
            last_truth = truth;
            let [uniform, slip] = odometry_noise;
            let mut e = || uniform * rng_uniform(&mut odo_rng);
            let (ex, ey, et) = (e(), e(), e());
            let ey = ey + slip * (0.002f64 / 0.5).sqrt() * gauss(&mut odo_rng);
            let step = Pose::new(step.x + ex, step.y + ey, step.theta + et);
            odo_pose = odo_pose.compose(&step);
            odometry.push(
                next_odo,
                claploc_geometry::frame::Transform::from_pose(odo_pose),
            );
            next_odo += 0.002;
        }
        let exposure = walk.at(t - latency);
        let phase = STRIDE_W * (t - latency);
        let tilt = [sway[0] * (2.0 * phase).sin(), 2.0 * sway[0] * phase.sin()];
        matches.clear();
        for l in &map {
            let b = exposure.inverse_transform_point([l.x, l.y]);
            let range = b[0].hypot(b[1]);
            if range > 6.0 || b[0] < 0.0 {
                continue;
            }
            let sigma = detection_noise * vision.position_sigma(range);
            let towards = (tilt[0] * b[0] + tilt[1] * b[1]) / range;
            let b = b.map(|x| x / (1.0 - sway[1] * range * towards));
            let (s, c) = (beta + gait[1] * (STRIDE_W * (t - latency)).cos()).sin_cos();
            let m = [
                k * (c * b[0] - s * b[1]) + sigma * gauss(&mut rng),
                k * (s * b[0] + c * b[1]) + sigma * gauss(&mut rng),
            ];
            matches.push(Match {
                obs: cal.correct_tilted(m, tilt),
                sigma,
                map: [l.x, l.y],
            });
        }
        // CLAP's fix: the rigid least-squares fit of the corrected
        // detections onto the map (its heading off by what is left of the
        // bearing offset)
        let mut fit = claploc_geometry::RigidFit::new();
        for m in &matches {
            fit.add(m.obs, m.map, 1.0 / (m.sigma * m.sigma));
        }
        let Some(fix) = fit.solve() else {
            t += 0.025;
            continue;
        };
        // and its covariance, as the refinement gives it
        let mut info = claploc_geometry::FitInformation::default();
        for m in &matches {
            info.add(&fix, m.obs, m.sigma * m.sigma);
        }
        let Some(cov) = info.covariance() else {
            t += 0.025;
            continue;
        };
        let attitude = Attitude {
            tilt,
            prior: exposure,
        };
        cal.frame(t, Some((&fix, &cov)), &matches, Some(attitude), &odometry);
        t += 0.025;
    }
    cal
}

#[test]
fn converges_within_a_minute_of_walking() {
    let camera = [1.03, 1f64.to_radians(), 0.04];
    let cal = run(camera, 61.0, 1, Calibrator::new(&on(), None));
    let s = cal.state();
    let a = s.applied;
    assert!((a[SCALE].value - 1.03).abs() < 0.005 * 1.03, "{s:?}");
    // a fix's heading is good to about a degree here, its position to a
    // few centimetres: the bearing and the latency are the slow ones
    assert!(
        (a[BEARING].value - camera[1]).abs() < 0.3f64.to_radians(),
        "{s:?}"
    );
    assert!((a[LATENCY].value - 0.04).abs() < 0.01, "{s:?}");
    // the stated uncertainty covers the error
    for (i, (e, truth)) in s.estimate.iter().zip(camera).enumerate() {
        let e = e.expect("an estimate after a minute");
        assert!((e.value - truth).abs() < 3.0 * e.std, "{i}: {e:?}");
    }
    assert!(s.frames_used > 1500, "{s:?}");
}

#[test]
fn a_heading_error_in_step_with_the_gait_is_no_latency() {
    // the torso yaws +-1.5 degrees once per stride and the fixes' heading
    // errs by +-1 degree in step with that yaw rate: on the gait's rhythm
    // alone the regression would say 106 ms more; the turns still say 40
    let camera = [1.03, 0.0, 0.04];
    let cal = run_gait(
        camera,
        61.0,
        1,
        [0.0, 0.0],
        1.0,
        [1.5f64.to_radians(), 1f64.to_radians()],
        [0.0, 0.0],
        Calibrator::new(&on(), None),
    );
    let s = cal.state();
    assert!((s.applied[LATENCY].value - 0.04).abs() < 0.01, "{s:?}");
    let e = s.estimate[LATENCY].expect("a latency estimate");
    assert!((e.value - 0.04).abs() < 3.0 * e.std, "{s:?}");
}

/// [`run_gait`] on a torso that pitches 1 degree and rolls 2 either way,
/// with the camera errors of the other tests.
fn swaying(kappa: f64, seed: u64) -> CalibrationState {
    let cal = run_gait(
        [1.03, 0.0, 0.04],
        61.0,
        seed,
        [0.0, 0.0],
        1.0,
        [0.0, 0.0],
        [1f64.to_radians(), kappa],
        Calibrator::new(&on(), None),
    );
    cal.state()
}

#[test]
fn the_tilt_a_monocular_detector_leaves_is_learned_and_none_is_learned_without_it() {
    // a monocular detector at 0.75 m (the simulator's body height) and one
    // at 1.2 m, on a torso that sways 1 and 2 degrees
    for (kappa, seed) in [(1.0 / 0.75, 1), (1.0 / 1.2, 2)] {
        let s = swaying(kappa, seed);
        let a = s.applied[TILT].value;
        assert!((a - kappa).abs() < 0.05 * kappa, "{kappa}: {s:?}");
        // (the estimate's own standard deviation counts its noise, not the
        // first-order model's bias of a few percent)
        assert!(s.estimate[TILT].is_some(), "{s:?}");
        // the other values as without the sway
        assert!(
            (s.applied[SCALE].value - 1.03).abs() < 0.005 * 1.03,
            "{s:?}"
        );
    }
    // stereo depth on the same swaying torso: the sway is in the attitude
    // and not in the ranges, and nothing is applied
    for seed in 1..=3 {
        let s = swaying(0.0, seed);
        assert!(s.applied[TILT].value.abs() < 0.02, "{seed}: {s:?}");
    }
}

#[test]
fn the_tilt_of_a_leaning_body_and_its_correction() {
    // upright: none, whatever the yaw
    let upright = tilt_of([1.0, 0.0, 0.0, 0.0], 0.0);
    assert_eq!(upright, [0.0, 0.0]);
    // no attitude (zeros), or a broken one: none
    for q in [
        [0.0; 4],
        [f64::NAN, 0.0, 0.0, 0.0],
        [f64::INFINITY, 1.0, 0.0, 0.0],
    ] {
        assert_eq!(tilt_of(q, 0.3), [0.0, 0.0], "{q:?}");
    }
    assert_eq!(tilt_of([1.0, 0.1, 0.0, 0.0], f64::NAN), [0.0, 0.0]);
    // leaning forward by d (a rotation about the body's y axis, nose down)
    // at a yaw of 1 rad: the tilt is d ahead in the heading frame
    let d = 2f64.to_radians();
    let (yaw, h) = (1.0f64, 0.75);
    let (sy, cy) = (0.5 * yaw).sin_cos();
    let (sp, cp) = (0.5 * d).sin_cos();
    // q = q_yaw * q_pitch
    let q = [cy * cp, -sy * sp, cy * sp, sy * cp];
    let t = tilt_of(q, yaw);
    assert!(
        (t[0] - d.sin()).abs() < 1e-12 && t[1].abs() < 1e-12,
        "{t:?}"
    );
    // the same quaternion, not normalised
    let t2 = tilt_of(q.map(|v| 2.0 * v), yaw);
    assert!((t2[0] - t[0]).abs() < 1e-12 && (t2[1] - t[1]).abs() < 1e-12);
    // a monocular detector that takes the camera for level at h: the
    // simulator's projection of a ground point 4 m ahead and 1 m left
    let p = [4.0, 1.0, -h];
    let (s, c) = d.sin_cos();
    // R^T p for R = Ry(d)
    let q = [c * p[0] - s * p[2], p[1], s * p[0] + c * p[2]];
    let m = [h / -q[2] * q[0], h / -q[2] * q[1]];
    let err = |x: [f64; 2]| (x[0] - p[0]).hypot(x[1] - p[1]);
    assert!(err(m) > 0.3, "{m:?}");
    // the correction leaves the translation the whole frame moves by (about
    // h d, which the fix takes up) and a centimetre or so
    let back = undo_tilt(m, 1.0 / h, t);
    assert!(err(back) < h * d + 0.01, "{back:?}");
    // no tilt, or no coefficient: the detection as it is
    assert_eq!(undo_tilt(m, 1.0 / h, [0.0, 0.0]), m);
    assert_eq!(undo_tilt(m, 0.0, t), m);
}

#[test]
fn an_unlearned_bearing_keeps_its_prior_and_the_rest_is_learned() {
    // the walk of `converges_within_a_minute_of_walking` with the bearing
    // not learned: the estimate is there, the applied bearing is the prior
    let camera = [1.03, 1f64.to_radians(), 0.04];
    let cfg = CalibrationConfig {
        learn_bearing: false,
        ..on()
    };
    let cal = run(camera, 61.0, 1, Calibrator::new(&cfg, None));
    let s = cal.state();
    assert_eq!(s.applied[BEARING].value, 0.0, "{s:?}");
    let e = s.estimate[BEARING].expect("a bearing estimate");
    assert!((e.value - camera[1]).abs() < 3.0 * e.std, "{s:?}");
    assert!(
        (s.applied[SCALE].value - 1.03).abs() < 0.005 * 1.03,
        "{s:?}"
    );
    assert!((s.applied[LATENCY].value - 0.04).abs() < 0.01, "{s:?}");
}

#[test]
fn stays_at_the_identity_without_errors() {
    let cal = run(NONE, 60.0, 2, Calibrator::new(&on(), None));
    let a = cal.state().applied;
    assert!((a[SCALE].value - 1.0).abs() < 0.002, "{a:?}");
    assert!(a[BEARING].value.abs() < 0.2f64.to_radians(), "{a:?}");
    assert!(a[LATENCY].value < 0.004, "{a:?}");
    assert!(
        (cal.sigma_factor() - 1.0).abs() < 0.15,
        "{}",
        cal.sigma_factor()
    );
}

#[test]
fn an_odometry_that_does_not_hold_its_direction_teaches_no_bearing() {
    // the paper's odometry noise, as +-0.009 every 2 ms (the same random
    // walk as +-0.02 every 10 ms): the bearing samples scatter by degrees
    let cal = run_with(
        NONE,
        60.0,
        5,
        [0.009, 0.0],
        1.0,
        Calibrator::new(&on(), None),
    );
    let s = cal.state();
    assert!(s.estimate[BEARING].is_none(), "{s:?}");
    assert_eq!(s.applied[BEARING].value, 0.0, "{s:?}");
    // the scale needs no odometry
    assert!((s.applied[SCALE].value - 1.0).abs() < 0.002, "{s:?}");
}

#[test]
fn a_slipping_odometry_widens_the_bearing_instead_of_teaching_it() {
    // an exact camera and feet that slip sideways by 1 cm a step: over a
    // 6 s baseline the odometry's direction errs by about a degree, and
    // the baselines of one stretch share that error; the bearing's
    // uncertainty must say so, and the identity stay mostly applied
    let (mut z2, mut applied) = (0.0, 0.0);
    for seed in 20..30 {
        let cal = run_with(
            NONE,
            120.0,
            seed,
            [0.0, 0.01],
            1.0,
            Calibrator::new(&on(), None),
        );
        let s = cal.state();
        let e = s.estimate[BEARING].expect("a bearing estimate");
        // the stated uncertainty covers the error on every walk
        assert!(e.value.abs() < 3.0 * e.std, "{seed}: {s:?}");
        z2 += (e.value / e.std).powi(2);
        applied += s.applied[BEARING].value.abs();
    }
    // and is not much wider than the errors (in their root mean square)
    let z = (z2 / 10.0).sqrt();
    assert!((0.5..1.6).contains(&z), "{z}");
    // what the significance rule still lets through is small on average
    let applied = (applied / 10.0).to_degrees();
    assert!(applied < 0.25, "{applied} deg");
}

#[test]
fn noisy_fixes_still_teach_the_bearing() {
    // detections five times the model's noise: single bearing samples
    // scatter by more than 5 degrees, as their variances say, and the
    // odometry holds its direction; the bearing is learned all the same
    let camera = [1.0, 1f64.to_radians(), 0.0];
    let cal = run_with(
        camera,
        120.0,
        3,
        [0.0, 0.0],
        5.0,
        Calibrator::new(&on(), None),
    );
    let s = cal.state();
    let e = s.estimate[BEARING].expect("a bearing estimate");
    assert!((e.value - camera[1]).abs() < 3.0 * e.std, "{s:?}");
    assert!(e.std < 0.5f64.to_radians(), "{s:?}");
}

#[test]
fn noise_alone_moves_nothing() {
    // an exact camera: what the data says lies within its own uncertainty
    // of the identity, so the identity stays applied exactly
    for seed in 10..14 {
        let cal = run(NONE, 60.0, seed, Calibrator::new(&on(), None));
        let s = cal.state();
        for i in [SCALE, BEARING] {
            let e = s.estimate[i].expect("an estimate after a minute");
            let z = (e.value - IDENTITY[i]).abs() / e.std;
            if z < on().significance[0] {
                assert_eq!(s.applied[i].value, IDENTITY[i], "{seed} {i}: {s:?}");
            }
        }
    }
}

#[test]
fn frozen_frames_teach_nothing() {
    let mut cal = Calibrator::new(&on(), None);
    cal.unsettle(1e9);
    let cal = run([1.05, 0.05, 0.08], 20.0, 3, cal);
    let s = cal.state();
    assert!(s.frozen && s.frames_used == 0, "{s:?}");
    assert_eq!(s.applied.map(|e| e.value), IDENTITY);
    assert!(s.estimate.iter().all(Option::is_none));
}

#[test]
fn the_prior_is_applied_until_the_data_speaks() {
    let prior = [
        Estimate {
            value: 1.02,
            std: 0.001,
        },
        Estimate {
            value: 0.01,
            std: 0.001,
        },
        Estimate {
            value: 0.03,
            std: 0.001,
        },
        Estimate {
            value: 0.8,
            std: 0.01,
        },
    ];
    let cal = Calibrator::new(&on(), Some(prior));
    assert_eq!(cal.applied(), [1.02, 0.01, 0.03, 0.8]);
    let c = cal.correct([1.02 * 0.01f64.cos(), 1.02 * 0.01f64.sin()]);
    assert!((c[0] - 1.0).abs() < 1e-12 && c[1].abs() < 1e-12, "{c:?}");
}

#[test]
fn disabled_learns_nothing() {
    let cfg = CalibrationConfig {
        enabled: false,
        ..CalibrationConfig::default()
    };
    let cal = run([1.05, 0.05, 0.08], 20.0, 4, Calibrator::new(&cfg, None));
    assert_eq!(cal.applied(), IDENTITY);
    assert_eq!(cal.state().frames_used, 0);
}

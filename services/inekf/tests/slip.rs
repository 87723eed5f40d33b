//! A stance foot that slides on turf must not turn the yaw.
//!
//! `claploc_sim` walks with only the random stance-foot slip on (every other
//! odometry error at its default, the leg kinematics' own white noise
//! included); the filter starts at the true state and its yaw is compared
//! with the truth's at every tick.

use claploc_inekf::{FootMeasurement, ImuHold, Inekf};
use claploc_sim::{SimOptions, Simulator, TrajectoryKind};
use nalgebra::{Matrix3, Vector3};
use rt_config::{InekfConfig, Valid};
use scenario::Record;

#[derive(Debug, Default)]
struct Run {
    /// Mean and largest absolute yaw error, rad.
    yaw_mae: f64,
    yaw_max: f64,
    /// Stances (touchdowns) and feet found slipping.
    stances: usize,
    slipped: usize,
}

fn mat(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

fn yaw(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

fn run(opts: SimOptions, cfg: InekfConfig) -> Run {
    let mut sim = Simulator::new(opts).unwrap();
    let mut f = Inekf::new(&Valid::new(cfg).unwrap(), ImuHold::Previous);
    let s0 = sim.true_state();
    f.reset_state(&mat(&s0.r), &Vector3::from(s0.v), &Vector3::from(s0.p))
        .unwrap();
    let mut out = Run::default();
    let mut n = 0usize;
    let mut feet = [FootMeasurement::default(); shared_types::MAX_FEET];
    while !sim.finished() {
        let truth = sim.true_state();
        let mut kin = None;
        let mut imu = None;
        sim.advance_to(truth.t, &mut |r| match r {
            Record::Imu { t, gyro, accel } => imu = Some((*t, *gyro, *accel)),
            Record::Kinematics { t, feet: fs } => {
                for (dst, src) in feet.iter_mut().zip(fs) {
                    *dst = FootMeasurement::from_record(src);
                }
                kin = Some((*t, fs.len()));
            }
            _ => {}
        });
        let (t, gyro, accel) = imu.expect("raw IMU every tick");
        f.imu(t, gyro, accel).unwrap();
        if let Some((tk, k)) = kin {
            let step = f.kinematics(tk, &feet[..k]).unwrap();
            out.stances += step.added as usize;
            out.slipped += step.slipped as usize;
        }
        let e = claploc_geometry::wrap_angle(yaw(f.rotation()) - yaw(&mat(&truth.r))).abs();
        out.yaw_mae += e;
        out.yaw_max = out.yaw_max.max(e);
        n += 1;
    }
    out.yaw_mae /= n as f64;
    out
}

fn walk(seed: u64, slip: f64, duration: f64) -> SimOptions {
    SimOptions {
        seed,
        trajectory: TrajectoryKind::C,
        duration: Some(duration),
        slip_random: slip,
        ..SimOptions::default()
    }
}

/// A hard floor's contact model: a holding foot's contact point wanders
/// 1.5 mm over a stance (`contact_noise` 0.002 instead of the turf
/// default), so the slides stand out and the slip detector takes them.
/// These walks' gyro has no bias walk, no impacts and no warm-up, so the
/// filter's bias model is the quiet gyro's (0.34 deg/s/sqrt(h)) rather than
/// the walking robot's default: a looser one lets the bias take up the yaw
/// the slides leave (seed 3: 15.5 deg mean at the default 0.0002, 51 deg
/// with a warm-up of 0.001 over the first 60 s).
fn hard_floor() -> InekfConfig {
    InekfConfig {
        contact_noise: 0.002,
        gyro_bias_walk: 0.0001,
        gyro_bias_walk_warmup: 0.0,
        ..InekfConfig::default()
    }
}

/// The hard floor's model with the slip detector switched off (a gate no
/// statistic reaches).
fn ungated() -> InekfConfig {
    InekfConfig {
        slip_gate: 1e300,
        ..hard_floor()
    }
}

const DURATION: f64 = 120.0;

#[test]
fn a_slipping_stance_foot_does_not_turn_the_yaw() {
    let (mut sum_gated, mut sum_plain, mut sum_turf) = (0.0, 0.0, 0.0);
    for seed in [1, 2, 3] {
        let gated = run(walk(seed, 0.01, DURATION), hard_floor());
        let plain = run(walk(seed, 0.01, DURATION), ungated());
        let turf = run(walk(seed, 0.01, DURATION), InekfConfig::default());
        eprintln!("seed {seed}: gated {gated:?}, ungated {plain:?}, turf default {turf:?}");
        assert!(
            turf.yaw_mae < 15f64.to_radians() && turf.yaw_max < 30f64.to_radians(),
            "seed {seed}: turf default: yaw error mean {:.2} deg, max {:.2} deg",
            turf.yaw_mae.to_degrees(),
            turf.yaw_max.to_degrees()
        );
        sum_turf += turf.yaw_mae;
        // seed 3 is the worst: 17.0 deg mean, 34 deg max (ungated 56 and
        // 109 deg); 13.8 and 26 deg with the yaw's variance unbounded
        // (`inekf.unobservable_yaw_std = 0`), seeds 1 and 2 worse that way
        // (3.4 and 7.5 deg mean against 1.6 and 6.2)
        assert!(
            gated.yaw_mae < 18f64.to_radians() && gated.yaw_max < 36f64.to_radians(),
            "seed {seed}: yaw error mean {:.2} deg, max {:.2} deg",
            gated.yaw_mae.to_degrees(),
            gated.yaw_max.to_degrees()
        );
        assert!(
            gated.slipped * 2 > gated.stances,
            "seed {seed}: {} of {} stances found slipping",
            gated.slipped,
            gated.stances
        );
        sum_gated += gated.yaw_mae;
        sum_plain += plain.yaw_mae;
    }
    // The hard floor's holding-foot model alone turns the slides into yaw;
    // the detector, or the turf default's looser contact point, does not.
    assert!(
        sum_plain > 2.0 * sum_gated && sum_plain > 2.0 * sum_turf,
        "mean yaw error ungated {:.2} deg, gated {:.2} deg, turf default {:.2} deg",
        (sum_plain / 3.0).to_degrees(),
        (sum_gated / 3.0).to_degrees(),
        (sum_turf / 3.0).to_degrees()
    );
}

#[test]
fn feet_that_hold_are_not_found_slipping_and_keep_the_yaw() {
    for seed in [1, 2, 3] {
        let gated = run(walk(seed, 0.0, DURATION), hard_floor());
        let plain = run(walk(seed, 0.0, DURATION), ungated());
        eprintln!("seed {seed}: gated {gated:?}, ungated {plain:?}");
        assert!(
            gated.stances > 200,
            "seed {seed}: {} stances",
            gated.stances
        );
        assert!(
            gated.slipped * 50 <= gated.stances,
            "seed {seed}: {} false slips in {} stances",
            gated.slipped,
            gated.stances
        );
        assert!(
            gated.yaw_mae < plain.yaw_mae + 0.2f64.to_radians(),
            "seed {seed}: gated {:.2} deg, ungated {:.2} deg",
            gated.yaw_mae.to_degrees(),
            plain.yaw_mae.to_degrees()
        );
    }
}

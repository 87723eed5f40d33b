//! Accuracy on `claploc sim` walks with raw IMU and leg kinematics.
//!
//! The filter starts at the simulator's true state at t = 0 (biases unknown)
//! and runs over 60 s of the paper's box walk at 0.3 m/s; the true 3-D state
//! of every 500 Hz tick is compared with the estimate after that tick's IMU
//! sample and kinematics.

use claploc_inekf::{FootMeasurement, ImuHold, Inekf};
use claploc_sim::{SimOptions, Simulator, TrajectoryKind, TrueState};
use nalgebra::{Matrix3, Vector3};
use rt_config::{InekfConfig, Valid};
use scenario::Record;

const DURATION: f64 = 60.0;

#[derive(Debug, Default)]
struct Errors {
    /// Horizontal distance walked by the truth, m.
    distance: f64,
    /// Final horizontal position error, m.
    final_horizontal: f64,
    /// Largest position error, any axis, m.
    max_position: f64,
    /// Largest velocity error (norm), m/s.
    max_velocity: f64,
    /// Largest roll and pitch errors, rad.
    max_roll: f64,
    max_pitch: f64,
    /// Final yaw error, rad.
    final_yaw: f64,
}

fn mat(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| r[i][j])
}

/// z-y-x Euler angles (roll, pitch, yaw).
fn euler(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    (
        r[(2, 1)].atan2(r[(2, 2)]),
        pitch,
        r[(1, 0)].atan2(r[(0, 0)]),
    )
}

fn wrap(a: f64) -> f64 {
    claploc_geometry::wrap_angle(a)
}

/// The simulator's IMU samples go to the filter as written: both use the
/// exact zero-order-hold model (claploc-sim's docs).
fn run(opts: SimOptions) -> Errors {
    run_with(opts, InekfConfig::default(), |_, _| {})
}

/// [`run`] with the filter's config `cfg`, calling `each(t, filter)` after
/// every tick.
fn run_with(opts: SimOptions, cfg: InekfConfig, mut each: impl FnMut(f64, &Inekf)) -> Errors {
    let mut sim = Simulator::new(opts).unwrap();
    let mut f = Inekf::new(&Valid::new(cfg).unwrap(), ImuHold::Previous);
    let s0 = sim.true_state();
    f.reset_state(&mat(&s0.r), &Vector3::from(s0.v), &Vector3::from(s0.p))
        .unwrap();
    let mut e = Errors::default();
    let mut last: Option<TrueState> = None;
    let mut feet = [FootMeasurement::default(); shared_types::MAX_FEET];
    while !sim.finished() {
        let truth = sim.true_state();
        let mut n_feet = None;
        let mut imu = None;
        sim.advance_to(truth.t, &mut |r| match r {
            Record::Imu { t, gyro, accel } => imu = Some((*t, *gyro, *accel)),
            Record::Kinematics { t, feet: fs } => {
                for (dst, src) in feet.iter_mut().zip(fs) {
                    *dst = FootMeasurement::from_record(src);
                }
                n_feet = Some((*t, fs.len()));
            }
            _ => {}
        });
        let (t, gyro, accel) = imu.expect("raw IMU every tick");
        assert_eq!(t, truth.t);
        f.imu(t, gyro, accel).unwrap();
        if let Some((tk, n)) = n_feet {
            f.kinematics(tk, &feet[..n]).unwrap();
        }
        if let Some(prev) = last {
            e.distance += (truth.p[0] - prev.p[0]).hypot(truth.p[1] - prev.p[1]);
        }
        let dp = f.position() - Vector3::from(truth.p);
        let dv = f.velocity() - Vector3::from(truth.v);
        let (r_t, r_e) = (mat(&truth.r), *f.rotation());
        let ((roll_t, pitch_t, yaw_t), (roll_e, pitch_e, yaw_e)) = (euler(&r_t), euler(&r_e));
        e.max_position = e.max_position.max(dp.amax());
        e.max_velocity = e.max_velocity.max(dv.norm());
        e.max_roll = e.max_roll.max(wrap(roll_e - roll_t).abs());
        e.max_pitch = e.max_pitch.max(wrap(pitch_e - pitch_t).abs());
        e.final_horizontal = dp.x.hypot(dp.y);
        e.final_yaw = wrap(yaw_e - yaw_t);
        each(t, &f);
        last = Some(truth);
    }
    assert_eq!(f.counters().total(), 0, "{}", f.counters());
    e
}

fn walk(seed: u64) -> SimOptions {
    SimOptions {
        seed,
        trajectory: TrajectoryKind::Box,
        speed: 0.3,
        duration: Some(DURATION),
        ..SimOptions::default()
    }
}

#[test]
fn noisy_walk_stays_within_the_drift_velocity_and_tilt_bounds() {
    for seed in [1, 2] {
        let e = run(walk(seed));
        eprintln!("seed {seed}: {e:?}");
        assert!(
            e.distance > 0.8 * 0.3 * DURATION,
            "walked only {} m",
            e.distance
        );
        assert!(
            e.final_horizontal < 0.02 * e.distance,
            "seed {seed}: horizontal drift {} m over {} m",
            e.final_horizontal,
            e.distance
        );
        assert!(
            e.max_velocity < 0.05,
            "seed {seed}: velocity error {}",
            e.max_velocity
        );
        let one_degree = 1f64.to_radians();
        assert!(
            e.max_roll < one_degree,
            "seed {seed}: roll error {}",
            e.max_roll
        );
        assert!(
            e.max_pitch < one_degree,
            "seed {seed}: pitch error {}",
            e.max_pitch
        );
    }
}

#[test]
fn noiseless_walk_matches_the_truth_to_a_millimetre() {
    let e = run(walk(1).noiseless());
    eprintln!("noiseless: {e:?}");
    assert!(
        e.distance > 0.8 * 0.3 * DURATION,
        "walked only {} m",
        e.distance
    );
    assert!(e.max_position < 1e-3, "position error {} m", e.max_position);
    assert!(
        e.max_velocity < 1e-3,
        "velocity error {} m/s",
        e.max_velocity
    );
    assert!(e.final_yaw.abs() < 1e-3, "yaw error {} rad", e.final_yaw);
}

/// The per-tick position step of the filter that its velocity does not
/// explain, m (rms over the ticks after `from` s), and the largest variance
/// along the world yaw, rad^2, over the whole walk.
fn unexplained_steps(cfg: InekfConfig, from: f64) -> (f64, f64) {
    let (mut last, mut sum, mut n, mut yaw_var) =
        (None::<(Vector3<f64>, Vector3<f64>)>, 0.0, 0, 0.0f64);
    run_with(walk(1), cfg, |t, f| {
        let (p, v) = (*f.position(), *f.velocity());
        if let Some((p0, v0)) = last
            && t >= from
        {
            let step = p - p0 - (v + v0) * (0.5 / 500.0);
            sum += step.x * step.x + step.y * step.y;
            n += 1;
        }
        last = Some((p, v));
        yaw_var = yaw_var.max(f.covariance()[(2, 2)]);
    });
    ((sum / f64::from(n)).sqrt(), yaw_var)
}

/// A filter that believes its gyro bias poorly (ten times the default walk
/// and initial uncertainty) reaches within a minute the yaw variance that
/// the defaults reach within ten: unbounded, the legs' corrections then
/// rotate the whole state about the odometry frame's origin and the position
/// jumps from tick to tick; bounded, it moves as its velocity says.
#[test]
fn the_unobservable_yaw_is_bounded_and_the_odometry_does_not_jump() {
    let believed = InekfConfig {
        gyro_bias_walk: 0.002,
        initial_gyro_bias_std: 0.03,
        ..InekfConfig::default()
    };
    let bound = believed.unobservable_yaw_std;
    let (bounded, bounded_var) = unexplained_steps(believed.clone(), 40.0);
    let unbounded_cfg = InekfConfig {
        unobservable_yaw_std: 0.0,
        unobservable_position_std: 0.0,
        ..believed
    };
    let (unbounded, unbounded_var) = unexplained_steps(unbounded_cfg, 40.0);
    eprintln!(
        "unexplained step rms after 40 s: bounded {bounded:.2e} m (yaw var <= {bounded_var:.2e}), unbounded {unbounded:.2e} m (yaw var up to {unbounded_var:.2e})"
    );
    // brought back to the bound once 20 % over it in standard deviation
    assert!(
        bounded_var <= 1.44 * bound * bound * (1.0 + 1e-9),
        "{bounded_var}"
    );
    assert!(unbounded_var > 100.0 * bound * bound, "{unbounded_var}");
    // measured: 1.3 mm bounded (the legs' own corrections), 11 mm unbounded
    assert!(bounded < 2e-3, "bounded: {bounded} m per tick");
    assert!(
        unbounded > 5.0 * bounded,
        "unbounded {unbounded}, bounded {bounded}"
    );
}

//! Conformance with the reference implementation's IMU propagation
//! (invariant-ekf by Ross Hartley, data/propagation_speed_test_data.txt,
//! copied with its LICENSE into tests/data).
//!
//! The reference starts at identity orientation, zero velocity and position,
//! zero biases, gravity (0, 0, -9.81), and propagates each sample after the
//! first over dt = t_k - t_{k-1} with the previous sample's measurement when
//! 1e-6 < dt < 1. The test converts the file into a scenario, runs the filter
//! over it, and compares the final state with an independent double-precision
//! loop written here from that description (nalgebra's own rotation
//! exponential, power series for the integrals).

use claploc_inekf::{ImuHold, run_scenario};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rt_config::InekfConfig;
use scenario::{Header, Record, Scenario};

const DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/propagation_speed_test_data.txt"
);

struct Sample {
    t: f64,
    gyro: [f64; 3],
    accel: [f64; 3],
}

fn load() -> Vec<Sample> {
    let text = std::fs::read_to_string(DATA).unwrap_or_else(|e| panic!("{DATA}: {e}"));
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let f: Vec<&str> = l.split_whitespace().collect();
            assert!(f.len() == 8 && f[0] == "IMU", "{DATA}:{}: {l}", i + 1);
            let x: Vec<f64> = f[1..]
                .iter()
                .map(|s| {
                    s.parse()
                        .unwrap_or_else(|e| panic!("{DATA}:{}: {e}", i + 1))
                })
                .collect();
            Sample {
                t: x[0],
                gyro: [x[1], x[2], x[3]],
                accel: [x[4], x[5], x[6]],
            }
        })
        .collect()
}

fn to_scenario(samples: &[Sample]) -> Scenario {
    let header = Header::for_preset("adult-size", None, "invariant-ekf propagation data").unwrap();
    let mut s = Scenario::new(header);
    for x in samples {
        s.push(Record::Imu {
            t: x.t,
            gyro: x.gyro,
            accel: x.accel,
        });
    }
    s
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `sum_n [phi]x^n / (n + m)!`, summed until the terms vanish.
fn gamma_series(phi: &Vector3<f64>, m: u32) -> Matrix3<f64> {
    let k = skew(phi);
    let mut fact: f64 = (1..=m).map(f64::from).product();
    let mut term = Matrix3::identity();
    let mut sum = term / fact;
    for n in 1..30u32 {
        term *= k;
        fact *= f64::from(n + m);
        sum += term / fact;
    }
    sum
}

/// The reference propagation, written out.
fn reference(
    samples: &[Sample],
    hold_previous: bool,
) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut r = Matrix3::identity();
    let mut v = Vector3::zeros();
    let mut p = Vector3::zeros();
    for k in 1..samples.len() {
        let dt = samples[k].t - samples[k - 1].t;
        if !(dt > 1e-6 && dt < 1.0) {
            continue;
        }
        let m = if hold_previous {
            &samples[k - 1]
        } else {
            &samples[k]
        };
        let w = Vector3::from(m.gyro);
        let a = Vector3::from(m.accel);
        let phi = w * dt;
        let r_next = r * Rotation3::from_scaled_axis(phi).into_inner();
        let v_next = v + (r * gamma_series(&phi, 1) * a + g) * dt;
        let p_next = p + v * dt + (r * gamma_series(&phi, 2) * a + 0.5 * g) * dt * dt;
        r = r_next;
        v = v_next;
        p = p_next;
    }
    (r, v, p)
}

fn filtered(samples: &[Sample], hold: ImuHold) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
    let s = to_scenario(samples);
    let mut last = None;
    let summary = run_scenario(&s, &InekfConfig::default(), hold, None, |_, f| {
        last = Some((*f.rotation(), *f.velocity(), *f.position()));
    })
    .unwrap();
    assert_eq!(summary.imu_records, samples.len());
    assert_eq!(summary.rejected.total(), 0, "{}", summary.rejected);
    last.unwrap()
}

fn compare(hold: ImuHold, hold_previous: bool) {
    let samples = load();
    assert_eq!(samples.len(), 10_000);
    // The data's dt (1e-4 s) is far inside both the reference's and the
    // config's guards, so the config's max_dt_s plays no part.
    assert!(samples.windows(2).all(|w| {
        let dt = w[1].t - w[0].t;
        dt > 1e-6 && dt < InekfConfig::default().max_dt_s
    }));
    let (r, v, p) = filtered(&samples, hold);
    let (r_ref, v_ref, p_ref) = reference(&samples, hold_previous);
    // A non-trivial motion: the comparison is not between two zeros.
    assert!(p_ref.norm() > 1.0 && v_ref.norm() > 1.0, "{p_ref} {v_ref}");
    assert!((r_ref - Matrix3::identity()).amax() > 1e-3);
    let err = [(r - r_ref).amax(), (v - v_ref).amax(), (p - p_ref).amax()];
    assert!(
        err.iter().all(|e| *e < 1e-9),
        "R, v, p errors {err:?}\nR {r}\nR_ref {r_ref}\nv {v} v_ref {v_ref}\np {p} p_ref {p_ref}"
    );
}

#[test]
fn previous_sample_hold_matches_the_reference_propagation() {
    compare(ImuHold::Previous, true);
}

#[test]
fn current_sample_hold_matches_its_own_definition() {
    compare(ImuHold::Current, false);
}

#[test]
fn the_two_holds_differ() {
    let samples = load();
    let (_, _, p_prev) = filtered(&samples, ImuHold::Previous);
    let (_, _, p_cur) = filtered(&samples, ImuHold::Current);
    assert!((p_prev - p_cur).amax() > 1e-6);
}

//! Filter invariants after random sequences of propagations, contact changes
//! and corrections: symmetric positive semi-definite covariance (eigenvalues
//! of the active block not below -1e-9 of its largest), a unit rotation,
//! a finite state; and rejected inputs change nothing.

use claploc_inekf::{FootMeasurement, ImuHold, Inekf};
use nalgebra::{DMatrix, Matrix3};
use proptest::prelude::*;
use rt_config::{InekfConfig, Valid};

/// `(id, contact, pos, cov)` of one foot.
type FootSpec = (u8, bool, [f64; 3], Option<[f64; 3]>);

#[derive(Debug, Clone)]
enum Op {
    Imu {
        dt: f64,
        gyro: [f64; 3],
        accel: [f64; 3],
    },
    Kinematics {
        feet: Vec<FootSpec>,
    },
    BadImu {
        which: usize,
    },
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [lo..hi, lo..hi, lo..hi]
}

fn op() -> impl Strategy<Value = Op> {
    let imu = (1e-4..0.03f64, vec3(-4.0, 4.0), vec3(-25.0, 25.0))
        .prop_map(|(dt, gyro, accel)| Op::Imu { dt, gyro, accel });
    let foot = (
        0u8..3,
        any::<bool>(),
        vec3(-0.8, 0.8),
        proptest::option::of(vec3(1e-7, 1e-2)),
    );
    let kin = proptest::collection::vec(foot, 0..3).prop_map(|mut feet| {
        feet.sort_by_key(|f| f.0);
        feet.dedup_by_key(|f| f.0);
        Op::Kinematics { feet }
    });
    let bad = (0usize..3).prop_map(|which| Op::BadImu { which });
    prop_oneof![4 => imu, 3 => kin, 1 => bad]
}

fn check_invariants(f: &Inekf) -> Result<(), TestCaseError> {
    f.check_covariance().map_err(TestCaseError::fail)?;
    let (idx, n) = f.active_blocks();
    let dim = 3 * n;
    let c = f.covariance();
    let m = DMatrix::from_fn(dim, dim, |i, j| {
        c[(3 * idx[i / 3] + i % 3, 3 * idx[j / 3] + j % 3)]
    });
    prop_assert!((&m - m.transpose()).amax() == 0.0);
    let eig = m.symmetric_eigenvalues();
    let max = eig.amax();
    prop_assert!(eig.iter().all(|&e| e >= -1e-9 * max), "eigenvalues {eig}");
    let r = f.rotation();
    prop_assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-9);
    prop_assert!((r.determinant() - 1.0).abs() < 1e-9);
    let finite = r
        .iter()
        .chain(f.velocity().iter())
        .chain(f.position().iter())
        .chain(f.gyro_bias().iter())
        .chain(f.accel_bias().iter())
        .all(|x| x.is_finite());
    prop_assert!(finite);
    let o = f.odometry();
    prop_assert!(o.planar_cov.iter().all(|x| x.is_finite()));
    prop_assert!(o.planar_cov[0] >= 0.0 && o.planar_cov[4] >= 0.0 && o.planar_cov[8] >= 0.0);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_after_any_sequence(ops in proptest::collection::vec(op(), 1..120)) {
        let cfg = InekfConfig::default();
        let mut f = Inekf::new(&Valid::new(cfg).unwrap(), ImuHold::Previous);
        let mut t = 0.0;
        f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        for op in ops {
            match op {
                Op::Imu { dt, gyro, accel } => {
                    t += dt;
                    f.imu(t, gyro, accel).unwrap();
                }
                Op::Kinematics { feet } => {
                    t += 1e-4;
                    let feet: Vec<FootMeasurement> = feet
                        .iter()
                        .map(|&(id, contact, pos, cov)| FootMeasurement { id, contact, pos, cov })
                        .collect();
                    // A correction may be refused (singular innovation): that
                    // is an error value; the invariants hold either way.
                    let before = f.clone();
                    if f.kinematics(t, &feet).is_err() {
                        prop_assert_eq!(f.covariance(), before.covariance());
                        prop_assert_eq!(f.position(), before.position());
                    }
                }
                Op::BadImu { which } => {
                    let before = f.clone();
                    let last = f.time();
                    let (tt, g, a) = match which {
                        0 => (last + 0.002, [f64::NAN, 0.0, 0.0], [0.0; 3]),
                        1 => (last - 0.5, [0.0; 3], [0.0; 3]),
                        _ => (last, [0.0; 3], [0.0; 3]),
                    };
                    prop_assert!(f.imu(tt, g, a).is_err());
                    prop_assert_eq!(f.covariance(), before.covariance());
                    prop_assert_eq!(f.rotation(), before.rotation());
                    prop_assert_eq!(f.velocity(), before.velocity());
                }
            }
            check_invariants(&f)?;
        }
    }
}

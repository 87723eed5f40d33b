//! Correction, touchdown and lift-off.

use super::*;

#[test]
fn touchdown_adds_the_foot_at_p_plus_r_pos_and_lift_off_removes_it() {
    let mut f = filter();
    f.reset(&Pose::new(1.0, -2.0, 0.5));
    f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    let pos = [0.1, 0.2, -0.6];
    let s = f.kinematics(0.0, &[foot(3, true, pos)]).unwrap();
    assert_eq!((s.added, s.corrected), (1, 0));
    let d = f.contact(3).unwrap();
    let expect = f.position() + f.rotation() * Vector3::from(pos);
    assert!((d - expect).norm() < 1e-15);
    let fb = foot_block(0);
    let c = *f.covariance();
    assert_eq!(block(&c, fb, VEL), block(&c, POS, VEL));
    let s = f.kinematics(0.002, &[foot(3, false, pos)]).unwrap();
    assert_eq!(s.removed, 1);
    assert_eq!(f.contact(3), None);
    assert!(
        f.covariance()
            .fixed_rows::<3>(3 * fb)
            .iter()
            .all(|&x| x == 0.0)
    );
    assert!(
        f.covariance()
            .fixed_columns::<3>(3 * fb)
            .iter()
            .all(|&x| x == 0.0)
    );
    assert!(f.check_covariance().is_ok());
}

#[test]
fn max_feet_caps_the_contacts_and_counts_the_rest() {
    let mut f = filter();
    let feet = [
        foot(0, true, [0.0, 0.1, -0.6]),
        foot(1, true, [0.0, -0.1, -0.6]),
        foot(2, true, [0.1, 0.0, -0.6]),
    ];
    let s = f.kinematics(0.0, &feet).unwrap();
    assert_eq!((s.added, s.skipped), (2, 1));
    assert_eq!(f.counters().get(RejectReason::TooManyFeet), 1);
    assert!(f.contact(2).is_none());
}

#[test]
fn bad_kinematics_are_rejected_whole() {
    let mut f = filter();
    f.kinematics(0.0, &[foot(0, true, [0.0, 0.1, -0.6])])
        .unwrap();
    let before = f.clone();
    let cases: [(f64, Vec<FootMeasurement>, RejectReason); 5] = [
        (
            0.01,
            vec![foot(0, true, [f64::NAN, 0.0, 0.0])],
            RejectReason::KinematicsNonFinite,
        ),
        (
            0.01,
            vec![foot(1, true, [0.0; 3]), foot(1, false, [0.0; 3])],
            RejectReason::FootIdDuplicate,
        ),
        (
            0.01,
            vec![FootMeasurement {
                cov: Some([1e-4, -1e-4, 1e-4]),
                ..foot(0, true, [0.0, 0.1, -0.6])
            }],
            RejectReason::FootCovarianceNegative,
        ),
        (
            0.0,
            vec![foot(0, false, [0.0; 3])],
            RejectReason::KinematicsOutOfOrder,
        ),
        (
            0.01,
            vec![foot(0, true, [0.0; 3]); CAPACITY + 1],
            RejectReason::TooManyFeet,
        ),
    ];
    for (t, feet, reason) in cases {
        assert_eq!(f.kinematics(t, &feet), Err(reason));
        assert_eq!(f.contact(0), before.contact(0));
        assert_eq!(f.covariance(), before.covariance());
        assert_eq!(f.counters().get(reason), 1);
    }
    let bad = shared_types::Foot {
        contact: 2,
        ..Default::default()
    };
    assert_eq!(
        FootMeasurement::from_message(&bad),
        Err(RejectReason::FootInvalidFlag)
    );
}

/// A zero measurement noise right after touchdown makes S exactly zero:
/// the update is refused, nothing changes, no NaN.
#[test]
fn singular_innovation_is_an_error_not_a_nan() {
    let mut f = filter();
    let exact = FootMeasurement {
        cov: Some([0.0; 3]),
        ..foot(0, true, [0.0, 0.1, -0.6])
    };
    f.kinematics(0.0, &[exact]).unwrap();
    let before = f.clone();
    assert_eq!(
        f.kinematics(0.002, &[exact]),
        Err(RejectReason::SingularInnovation)
    );
    assert_eq!(f.covariance(), before.covariance());
    assert_eq!(f.position(), before.position());
    assert_eq!(f.counters().get(RejectReason::SingularInnovation), 1);
}

#[test]
fn corrections_drive_the_innovation_to_zero() {
    let mut f = filter();
    f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    f.kinematics(0.0, &[foot(0, true, [0.0, 0.0, -0.6])])
        .unwrap();
    // The foot now appears 2 cm further back.
    let y = Vector3::new(-0.02, 0.0, -0.6);
    for k in 1..200 {
        let t = k as f64 * 0.002;
        f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        f.kinematics(t, &[foot(0, true, y.into())]).unwrap();
    }
    let z = f.rotation() * y + f.position() - f.contact(0).unwrap();
    assert!(z.norm() < 1e-3, "{z}");
    assert!(f.check_covariance().is_ok());
}

/// The stacked correction (monomorphised per number of feet) equals the
/// textbook dense Kalman update `K = P H^T S^-1`, `P' = P - K S K^T`,
/// `delta = K z`, for every number of feet the state can hold.
#[test]
fn correction_matches_the_dense_kalman_update_for_every_foot_count() {
    // The feet jump: with the slip detector off they are holding feet.
    let cfg = InekfConfig {
        max_feet: CAPACITY,
        slip_gate: 1e300,
        ..InekfConfig::default()
    };
    for m in 1..=CAPACITY {
        let mut f = Inekf::new(&Valid::new(cfg.clone()).unwrap(), ImuHold::Previous);
        f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        let body = |k: usize, t: f64| {
            let k = k as f64;
            [0.1 * k - 0.15 + 0.01 * t, 0.1 - 0.07 * k, -0.6 - 0.01 * k]
        };
        let feet = |t: f64| -> Vec<FootMeasurement> {
            (0..m)
                .map(|k| FootMeasurement {
                    cov: (k % 2 == 1).then_some([1e-5, 2e-5, 3e-5]),
                    ..foot(k as u8, true, body(k, t))
                })
                .collect()
        };
        f.kinematics(0.0, &feet(0.0)).unwrap();
        // A few steps correlate everything; the feet appear to drift.
        for n in 1..20 {
            let t = n as f64 * 0.002;
            f.imu(t, [0.3, -0.2, 0.5], [0.4, -0.1, 9.9]).unwrap();
            f.kinematics(t, &feet(t)).unwrap();
        }
        let t = 0.04;
        f.imu(t, [0.3, -0.2, 0.5], [0.4, -0.1, 9.9]).unwrap();
        let before = f.clone();
        let step = f.kinematics(t, &feet(1.0)).unwrap();
        assert_eq!(step.corrected as usize, m);

        // Dense reference on the full storage (inactive slots are zero,
        // the measured feet take slots 0..m).
        let p = before.cov.clone_owned();
        let r = before.rotation;
        let n_meas = 3 * m;
        let mut h = nalgebra::DMatrix::<f64>::zeros(n_meas, DIM);
        let mut noise = nalgebra::DMatrix::<f64>::zeros(n_meas, n_meas);
        let mut z = nalgebra::DVector::<f64>::zeros(n_meas);
        for (k, fm) in feet(1.0).iter().enumerate() {
            for c in 0..3 {
                h[(3 * k + c, 3 * POS + c)] = -1.0;
                h[(3 * k + c, 3 * foot_block(k) + c)] = 1.0;
            }
            let var = before.variance_of(fm);
            let nk = r * Matrix3::from_diagonal(&var) * r.transpose();
            let zk = r * Vector3::from(fm.pos) + before.position - before.contacts[k];
            for a in 0..3 {
                z[3 * k + a] = zk[a];
                for b in 0..3 {
                    noise[(3 * k + a, 3 * k + b)] = nk[(a, b)];
                }
            }
        }
        let pd = nalgebra::DMatrix::from_fn(DIM, DIM, |i, j| p[(i, j)]);
        let s_mat = &h * &pd * h.transpose() + noise;
        let gain = &pd * h.transpose() * s_mat.clone().try_inverse().unwrap();
        let p_ref = &pd - &gain * &s_mat * gain.transpose();
        let delta = &gain * z;
        let scale = pd.amax();
        let err = (0..DIM)
            .flat_map(|i| (0..DIM).map(move |j| (i, j)))
            .map(|(i, j)| (f.cov[(i, j)] - p_ref[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-13 * scale, "{m} feet: covariance error {err}");
        let jl = gamma1(&Vector3::new(delta[0], delta[1], delta[2]));
        let dr = exp(&Vector3::new(delta[0], delta[1], delta[2]));
        let d_pos = Vector3::new(delta[6], delta[7], delta[8]);
        let p_ref = dr * before.position + jl * d_pos;
        assert!(
            (f.position() - p_ref).amax() < 1e-12,
            "{m} feet: position {} vs {p_ref}",
            f.position()
        );
        assert!((before.position - p_ref).amax() > 1e-6, "a real correction");
        assert!(f.check_covariance().is_ok());
    }
}

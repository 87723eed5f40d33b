//! Propagation.

use super::*;

/// The analytic transition `I + E` matches central differences of the
/// nonlinear error propagation, every block, including the bias columns.
#[test]
fn transition_matches_numerical_error_propagation() {
    let mut est = filter();
    est.rotation = exp(&Vector3::new(0.2, -0.1, 0.7));
    est.velocity = Vector3::new(0.3, -0.2, 0.05);
    est.position = Vector3::new(1.0, 2.0, 0.6);
    est.gyro_bias = Vector3::new(0.01, -0.02, 0.005);
    est.accel_bias = Vector3::new(0.1, 0.05, -0.2);
    est.slot_foot[1] = Some(7);
    est.contacts[1] = Vector3::new(1.1, 1.9, 0.0);
    let gyro = [0.8, -1.3, 2.1];
    let accel = [0.7, -0.4, 9.6];
    for dt in [0.002, 0.05] {
        let w = Vector3::from(gyro) - est.gyro_bias;
        let a = Vector3::from(accel) - est.accel_bias;
        let (_, g1, g2) = gammas(&(w * dt));
        let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
        let n = est.transition(&w, &a, dt, &g1, &g2, &mut e);
        let mut phi = SMatrix::<f64, DIM, DIM>::identity();
        for (r, c, b) in &e[..n] {
            phi.fixed_view_mut::<3, 3>(3 * r, 3 * c)
                .copy_from(&b.matrix());
        }
        let mut est1 = est.clone();
        est1.propagate(&gyro, &accel, dt).unwrap();
        let eps = 1e-6;
        let active = est.active();
        for &b in active.as_slice() {
            for k in 0..3 {
                let i = 3 * b + k;
                let mut tp = perturbed(&est, i, eps);
                let mut tm = perturbed(&est, i, -eps);
                tp.propagate(&gyro, &accel, dt).unwrap();
                tm.propagate(&gyro, &accel, dt).unwrap();
                let (ep, em) = (error(&tp, &est1), error(&tm, &est1));
                for &rb in active.as_slice() {
                    for kk in 0..3 {
                        let j = 3 * rb + kk;
                        let num = (ep[j] - em[j]) / (2.0 * eps);
                        let ana = phi[(j, i)];
                        assert!(
                            (num - ana).abs() < 1e-6 * (1.0 + ana.abs()),
                            "dt {dt}: Phi[{j}, {i}] analytic {ana} numerical {num}"
                        );
                    }
                }
            }
        }
    }
}

/// The structured, in-place covariance propagation equals the dense
/// `Phi (P + G Qc G^T dt) Phi^T` with `G = diag(Ad_X, I)`.
#[test]
fn covariance_propagation_matches_the_dense_formula() {
    let mut f = filter();
    f.rotation = exp(&Vector3::new(0.1, 0.2, -0.3));
    f.velocity = Vector3::new(0.3, -0.1, 0.02);
    f.position = Vector3::new(-1.0, 0.5, 0.7);
    for (slot, d) in [
        (0, Vector3::new(-1.0, 0.6, 0.0)),
        (2, Vector3::new(-0.9, 0.4, 0.0)),
    ] {
        f.slot_foot[slot] = Some(slot as u8);
        f.contacts[slot] = d;
    }
    // A dense, correlated, positive definite covariance on the active part.
    let active = f.active();
    let mut p0 = Covariance::zeros();
    for (a, &i) in active.as_slice().iter().enumerate() {
        for (b, &j) in active.as_slice().iter().enumerate() {
            let x = 0.001 * (1.0 + (a as f64 - b as f64).abs()).recip();
            set_block(
                &mut p0,
                i,
                j,
                &(Matrix3::from_fn(|r, c| x * (1.0 + 0.1 * (r + c) as f64))),
            );
        }
    }
    p0 = p0 * p0.transpose() + Covariance::identity() * 1e-4;
    for b in 0..BLOCKS {
        if !active.as_slice().contains(&b) {
            p0.fixed_rows_mut::<3>(3 * b).fill(0.0);
            p0.fixed_columns_mut::<3>(3 * b).fill(0.0);
        }
    }
    *f.cov = p0;
    let (gyro, accel, dt) = ([0.4, -0.2, 0.9], [0.3, 0.1, 9.7], 0.01);
    let w = Vector3::from(gyro) - f.gyro_bias;
    let a = Vector3::from(accel) - f.accel_bias;
    let (_, g1, g2) = gammas(&(w * dt));
    let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
    let n = f.transition(&w, &a, dt, &g1, &g2, &mut e);
    let mut phi = Covariance::identity();
    for (r, c, b) in &e[..n] {
        set_block(&mut phi, *r, *c, &b.matrix());
    }
    let r = f.rotation;
    let mut g = Covariance::identity();
    let mut qc = Covariance::zeros();
    for b in [PHI, VEL, POS, foot_block(0), foot_block(2)] {
        set_block(&mut g, b, b, &r);
        let x = match b {
            PHI => r,
            VEL => skew(&f.velocity) * r,
            POS => skew(&f.position) * r,
            _ => skew(&f.contacts[b - 3]) * r,
        };
        if b != PHI {
            set_block(&mut g, b, PHI, &x);
        }
    }
    set_block(&mut qc, PHI, PHI, &(Matrix3::identity() * f.noise.gyro_var));
    set_block(
        &mut qc,
        VEL,
        VEL,
        &(Matrix3::identity() * f.noise.accel_var),
    );
    for s in [0, 2] {
        set_block(
            &mut qc,
            foot_block(s),
            foot_block(s),
            &(Matrix3::identity() * f.noise.contact_var),
        );
    }
    set_block(
        &mut qc,
        BIAS_G,
        BIAS_G,
        &(Matrix3::identity() * f.noise.gyro_bias_var),
    );
    set_block(
        &mut qc,
        BIAS_A,
        BIAS_A,
        &(Matrix3::identity() * f.noise.accel_bias_var),
    );
    for b in 0..BLOCKS {
        if !active.as_slice().contains(&b) {
            set_block(&mut g, b, b, &Matrix3::zeros());
        }
    }
    let dense = phi * (p0 + g * qc * g.transpose() * dt) * phi.transpose();
    f.propagate(&gyro, &accel, dt).unwrap();
    let err = (*f.cov - dense).amax();
    assert!(err < 1e-15 * dense.amax().max(1.0) * 100.0, "error {err}");
}

#[test]
fn standing_still_stays_put_and_certain_of_tilt() {
    let mut f = filter();
    let feet = [
        foot(0, true, [0.0, 0.1, -0.6]),
        foot(1, true, [0.0, -0.1, -0.6]),
    ];
    for k in 0..2000 {
        let t = k as f64 * 0.002;
        f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        f.kinematics(t, &feet).unwrap();
    }
    assert!(f.position().norm() < 1e-12 && f.velocity().norm() < 1e-12);
    assert!((f.rotation() - Matrix3::identity()).amax() < 1e-12);
    assert_eq!(f.contact_count(), 2);
    let c = f.covariance();
    // Roll and pitch are observed (gravity), yaw is not.
    let initial = InekfConfig::default().initial_orientation_std.powi(2);
    assert!(
        c[(0, 0)] < 0.5 * initial && c[(1, 1)] < 0.5 * initial,
        "{} {}",
        c[(0, 0)],
        c[(1, 1)]
    );
    assert!(c[(2, 2)] >= initial, "{}", c[(2, 2)]);
    assert!(f.check_covariance().is_ok());
    assert_eq!(f.counters().total(), 0);
}

#[test]
fn bad_imu_samples_are_rejected_counted_and_change_nothing() {
    let mut f = filter();
    let acc = [0.3, 0.0, 9.81];
    assert_eq!(f.imu(1.0, [0.0; 3], acc), Ok(ImuStep::Anchored));
    assert_eq!(f.imu(1.002, [0.0; 3], acc), Ok(ImuStep::Propagated));
    let v = *f.velocity();
    assert_eq!(
        f.imu(1.001, [0.0; 3], acc),
        Err(RejectReason::ImuOutOfOrder)
    );
    assert_eq!(
        f.imu(1.002 + 5e-7, [0.0; 3], acc),
        Err(RejectReason::ImuDuplicate)
    );
    assert_eq!(
        f.imu(f64::NAN, [0.0; 3], acc),
        Err(RejectReason::ImuNonFinite)
    );
    assert_eq!(
        f.imu(1.004, [f64::INFINITY, 0.0, 0.0], acc),
        Err(RejectReason::ImuNonFinite)
    );
    assert_eq!(*f.velocity(), v);
    assert_eq!(f.time(), 1.002);
    // A gap: not integrated, the next interval starts at the gap sample.
    assert_eq!(f.imu(2.0, [0.0; 3], acc), Err(RejectReason::ImuGap));
    assert_eq!(*f.velocity(), v);
    assert_eq!(f.time(), 2.0);
    f.imu(2.002, [0.0; 3], acc).unwrap();
    assert!((f.velocity().x - v.x - 0.3 * 0.002).abs() < 1e-15);
    let c = f.counters();
    for r in [
        RejectReason::ImuOutOfOrder,
        RejectReason::ImuDuplicate,
        RejectReason::ImuGap,
    ] {
        assert_eq!(c.get(r), 1, "{r}");
    }
    assert_eq!(c.get(RejectReason::ImuNonFinite), 2);
    assert_eq!(
        f.propagate(&[0.0; 3], &acc, 0.0),
        Err(RejectReason::InvalidInterval)
    );
}

/// The gyro-bias blocks of `v` and `p` take their residual integrals
/// with the 4-point Gauss-Legendre rule: against a 256-panel composite
/// of the same rule it is exact to rounding at 500 Hz and at the gap
/// limit. (Printed for the README: what a 2-point rule would err.)
#[test]
fn residual_integrals_are_exact_at_500_hz_and_at_the_gap_limit() {
    let mut f = filter();
    f.rotation = exp(&Vector3::new(0.2, -0.1, 0.7));
    f.velocity = Vector3::new(0.3, -0.2, 0.05);
    f.position = Vector3::new(1.0, 2.0, 0.6);
    let a = Vector3::new(0.7, -0.4, 9.6);
    let integrals = |w: &Vector3<f64>, dt: f64, rule: &[(f64, f64)], panels: usize| {
        let (mut jv, mut jp) = (Matrix3::zeros(), Matrix3::zeros());
        for k in 0..panels {
            let (lo, len) = (dt * k as f64 / panels as f64, dt / panels as f64);
            for &(x, wt) in rule {
                let s = lo + 0.5 * len * (1.0 + x);
                let (e0, e1, e2) = gammas(&(w * s));
                let u_p = (e1 * ((dt - s) * s) + e2 * (s * s)) * a;
                jv += skew(&(e1 * a * s)) * e0 * (0.5 * len * wt);
                jp += skew(&u_p) * e0 * (0.5 * len * wt);
            }
        }
        (jv, jp)
    };
    let gauss2 = [(-(1.0f64 / 3.0).sqrt(), 1.0), ((1.0f64 / 3.0).sqrt(), 1.0)];
    for (rate, dt) in [(1.0, 0.002), (10.0, 0.002), (2.6, 0.05)] {
        let w = Vector3::new(0.3, -0.5, 0.8).normalize() * rate;
        let (_, g1, g2) = gammas(&(w * dt));
        let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
        let n = f.transition(&w, &a, dt, &g1, &g2, &mut e);
        let entry = |row, col| {
            e[..n]
                .iter()
                .find(|x| (x.0, x.1) == (row, col))
                .map(|x| x.2.matrix())
                .unwrap()
        };
        let (jv, jp) = integrals(&w, dt, &GAUSS4, 256);
        let g = Vector3::from(GRAVITY);
        let r = f.rotation;
        let (v, p) = (f.velocity, f.position);
        let rg1dt = r * g1 * dt;
        let ev = -skew(&(v + g * dt)) * rg1dt - r * jv;
        let ep = -skew(&(p + v * dt + g * (0.5 * dt * dt))) * rg1dt - r * jp;
        let err = [
            (entry(VEL, BIAS_G) - ev).amax() / jv.amax(),
            (entry(POS, BIAS_G) - ep).amax() / jp.amax(),
        ];
        let (jv2, _) = integrals(&w, dt, &gauss2, 1);
        eprintln!(
            "|w| {rate} rad/s, dt {dt} s: J_v {:.2e}, relative error of the 4-point rule \
             (v, p) {:.1e} / {:.1e}, 2-point rule on J_v {:.1e} absolute",
            jv.amax(),
            err[0],
            err[1],
            (jv2 - jv).amax()
        );
        // The 2-point rule errs by 1e-8 relative at 10 rad/s and 500 Hz.
        assert!(err.iter().all(|&x| x < 1e-12), "{err:?}");
    }
}

#[test]
fn all_finite_finds_a_non_finite_entry_anywhere() {
    let mut m = Covariance::from_fn(|i, j| 1e300 * (i as f64 - j as f64));
    assert!(all_finite(&m));
    for at in [0, 5, 8, DIM * DIM - 2, DIM * DIM - 1] {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let keep = m.as_slice()[at];
            m.as_mut_slice()[at] = bad;
            assert!(!all_finite(&m), "{bad} at {at}");
            m.as_mut_slice()[at] = keep;
        }
    }
    assert!(all_finite(&m));
}

#[test]
fn the_gyro_bias_walks_at_the_warm_up_rate_for_a_while_after_the_start_about_roll_and_pitch() {
    let cfg = InekfConfig::default();
    let mut f = filter();
    let rest = [0.0, 0.0, 9.81];
    // the gyro bias block's variance growth over one 2 ms step at time t,
    // roll axis; the yaw axis always grows at the walking gyro's rate
    let growth = |f: &mut Inekf, t: f64| {
        let before = block(&f.cov, BIAS_G, BIAS_G);
        f.imu(t, [0.0; 3], rest).unwrap();
        let after = block(&f.cov, BIAS_G, BIAS_G);
        let yaw = (after[(2, 2)] - before[(2, 2)]) / 0.002;
        let walking = InekfConfig::default().gyro_bias_walk.powi(2);
        assert!((yaw - walking).abs() < 1e-3 * walking, "yaw axis {yaw}");
        (after[(0, 0)] - before[(0, 0)]) / 0.002
    };
    let warm = cfg.gyro_bias_walk_warmup.powi(2);
    let walking = cfg.gyro_bias_walk.powi(2);
    assert!(warm > walking);
    let t0 = 100.0;
    f.imu(t0, [0.0; 3], rest).unwrap();
    let near = |a: f64, b: f64| (a - b).abs() < 1e-3 * b;
    let g = growth(&mut f, t0 + 0.002);
    assert!(near(g, warm), "{g} vs {warm}");
    // step the filter to the end of the warm-up
    let mut t = t0 + 0.002;
    while t < t0 + cfg.gyro_warmup_s + 0.01 {
        t += 0.002;
        f.imu(t, [0.0; 3], rest).unwrap();
    }
    let g = growth(&mut f, t + 0.002);
    assert!(near(g, walking), "{g} vs {walking}");
    // a reset restarts it: the bias is learned again
    f.reset(&Pose::IDENTITY);
    f.imu(t + 1.0, [0.0; 3], rest).unwrap();
    let g = growth(&mut f, t + 1.002);
    assert!(near(g, warm), "after a reset {g} vs {warm}");
}

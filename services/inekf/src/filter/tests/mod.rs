//! Unit tests of the filter's steps against dense formulas and numerical
//! differences.

use super::propagation::{Block, GAUSS4, Transition};
use super::state::{all_finite, block, set_block};
use super::*;
use crate::so3::{exp, gamma1, gammas, skew};
use nalgebra::{Matrix3, Vector3};
use rt_config::{InekfConfig, Valid};

mod correction;
mod propagation;
mod slip;
mod state;

fn filter() -> Inekf {
    Inekf::new(
        &Valid::new(InekfConfig::default()).unwrap(),
        ImuHold::Previous,
    )
}

fn foot(id: u8, contact: bool, pos: [f64; 3]) -> FootMeasurement {
    FootMeasurement {
        id,
        contact,
        pos,
        cov: None,
    }
}

/// `Log` of the right-invariant error `X X_hat^-1` (group part), stacked
/// as `[phi, v, p, d_slots..]` plus the bias difference.
fn error(truth: &Inekf, est: &Inekf) -> [f64; DIM] {
    let dr = truth.rotation * est.rotation.transpose();
    // Log of a rotation near the identity without acos' ill-conditioning.
    let vee = Vector3::new(
        dr[(2, 1)] - dr[(1, 2)],
        dr[(0, 2)] - dr[(2, 0)],
        dr[(1, 0)] - dr[(0, 1)],
    ) * 0.5;
    let theta = vee.norm().atan2(0.5 * (dr.trace() - 1.0));
    let phi = if theta < 1e-12 {
        vee
    } else {
        vee * (theta / theta.sin())
    };
    let jinv = gamma1(&phi).try_inverse().unwrap();
    let mut out = [0.0; DIM];
    let mut put = |b: usize, x: Vector3<f64>| {
        for i in 0..3 {
            out[3 * b + i] = x[i];
        }
    };
    put(PHI, phi);
    put(VEL, jinv * (truth.velocity - dr * est.velocity));
    put(POS, jinv * (truth.position - dr * est.position));
    for s in 0..CAPACITY {
        if est.slot_foot[s].is_some() {
            put(
                foot_block(s),
                jinv * (truth.contacts[s] - dr * est.contacts[s]),
            );
        }
    }
    put(BIAS_G, truth.gyro_bias - est.gyro_bias);
    put(BIAS_A, truth.accel_bias - est.accel_bias);
    out
}

/// `truth = Exp(eps e_i) est` (or `b = b_hat + eps e_i`).
fn perturbed(est: &Inekf, i: usize, eps: f64) -> Inekf {
    let mut t = est.clone();
    let mut e = Vector3::zeros();
    e[i % 3] = eps;
    let b = i / 3;
    let (dr, jl) = if b < 3 + CAPACITY {
        let mut xi = [Vector3::zeros(); BLOCKS];
        xi[b] = e;
        (exp(&xi[PHI]), (gamma1(&xi[PHI]), xi))
    } else {
        (
            Matrix3::identity(),
            (Matrix3::identity(), [Vector3::zeros(); BLOCKS]),
        )
    };
    let (jl, xi) = jl;
    t.rotation = dr * est.rotation;
    t.velocity = dr * est.velocity + jl * xi[VEL];
    t.position = dr * est.position + jl * xi[POS];
    for s in 0..CAPACITY {
        t.contacts[s] = dr * est.contacts[s] + jl * xi[foot_block(s)];
    }
    if b == BIAS_G {
        t.gyro_bias += e;
    }
    if b == BIAS_A {
        t.accel_bias += e;
    }
    t
}

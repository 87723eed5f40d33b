//! Closed-form 2-D rigid registration (weighted Procrustes / Kabsch;
//! Arun, Huang, Blostein 1987 and Umeyama 1991 restricted to the plane).

use claploc_geometry::Pose;

/// One associated pair: a body-frame observation and its field-frame landmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidPair {
    /// Observation, body frame, m.
    pub body: [f64; 2],
    /// Associated landmark, field frame, m.
    pub field: [f64; 2],
    /// Weight (> 0), typically the inverse variance of the observation.
    pub weight: f64,
}

/// The pose `T` (body to field) minimising `sum w |T(body) - field|^2`.
///
/// With one pair (or pairs whose body points coincide) the heading is not
/// observable: `heading_hint` is kept and only the translation is solved.
/// `None` when there is no pair or the total weight is not positive and finite.
pub fn solve_rigid(pairs: &[RigidPair], heading_hint: f64) -> Option<Pose> {
    let mut w_sum = 0.0;
    let (mut bx, mut by, mut fx, mut fy) = (0.0, 0.0, 0.0, 0.0);
    for p in pairs {
        w_sum += p.weight;
        bx += p.weight * p.body[0];
        by += p.weight * p.body[1];
        fx += p.weight * p.field[0];
        fy += p.weight * p.field[1];
    }
    if !(w_sum > 0.0 && w_sum.is_finite()) {
        return None;
    }
    let (bx, by, fx, fy) = (bx / w_sum, by / w_sum, fx / w_sum, fy / w_sum);
    // cross-covariance of the centred point sets: cos and sin parts
    let (mut a, mut b, mut spread) = (0.0, 0.0, 0.0);
    for p in pairs {
        let (ox, oy) = (p.body[0] - bx, p.body[1] - by);
        let (mx, my) = (p.field[0] - fx, p.field[1] - fy);
        a += p.weight * (ox * mx + oy * my);
        b += p.weight * (ox * my - oy * mx);
        spread += p.weight * (ox * ox + oy * oy);
    }
    let theta = if spread > 1e-12 * w_sum && (a != 0.0 || b != 0.0) {
        b.atan2(a)
    } else {
        heading_hint
    };
    let (s, c) = theta.sin_cos();
    let pose = Pose::new(fx - (c * bx - s * by), fy - (s * bx + c * by), theta);
    pose.is_finite().then_some(pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use claploc_geometry::angle_diff;

    #[test]
    fn recovers_a_known_transform_exactly() {
        let truth = Pose::new(-2.0, 1.5, 2.5);
        let body = [[1.0, 0.5], [3.0, -1.0], [2.0, 2.0], [0.5, -0.3]];
        let pairs: Vec<RigidPair> = body
            .iter()
            .enumerate()
            .map(|(i, b)| RigidPair {
                body: *b,
                field: truth.transform_point(*b),
                weight: 1.0 + i as f64,
            })
            .collect();
        let p = solve_rigid(&pairs, 0.0).unwrap();
        assert!(p.distance(&truth) < 1e-12);
        assert!(angle_diff(p.theta, truth.theta).abs() < 1e-12);
    }

    #[test]
    fn one_pair_keeps_the_heading_hint() {
        let pairs = [RigidPair {
            body: [1.0, 0.0],
            field: [3.0, 3.0],
            weight: 1.0,
        }];
        let p = solve_rigid(&pairs, core::f64::consts::FRAC_PI_2).unwrap();
        assert!((p.theta - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((p.transform_point([1.0, 0.0])[0] - 3.0).abs() < 1e-12);
        assert!((p.transform_point([1.0, 0.0])[1] - 3.0).abs() < 1e-12);
        assert_eq!(solve_rigid(&[], 0.0), None);
        let zero = [RigidPair {
            weight: 0.0,
            ..pairs[0]
        }];
        assert_eq!(solve_rigid(&zero, 0.0), None);
    }
}

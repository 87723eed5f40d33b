//! Geometry shared by every algorithm: poses in SE(2), angle wrapping,
//! the weighted circular mean and the combined pose metric of the clustering,
//! the weighted 2-D rigid fit ([`RigidFit`]), the per-detection screening
//! rules of a landmark frame ([`screen`]), the rotations of SO(3) ([`so3`])
//! and typed frames ([`frame`]: a transform knows which frame it maps from
//! and to).
#![warn(missing_docs)]

pub mod frame;
mod history;
mod rigid;
pub mod screen;
pub mod so3;

pub use history::PoseHistory;
pub use rigid::{FitInformation, RigidFit};

use core::f64::consts::{PI, TAU};
pub use shared_types::Pose2d;

/// Wraps an angle to (-pi, pi].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    // one turn off (sums and differences of wrapped angles): no division
    if a > PI && a <= 3.0 * PI {
        let r = a - TAU;
        if r > -PI && r <= PI {
            return r;
        }
    } else if a <= -PI && a > -3.0 * PI {
        let r = a + TAU;
        if r > -PI && r <= PI {
            return r;
        }
    }
    let mut r = a.rem_euclid(TAU);
    if r > PI {
        r -= TAU;
    }
    r
}

/// Shortest signed angle from `b` to `a`, in (-pi, pi].
#[inline]
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// A pose in SE(2) with the operations the algorithms need.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad (kept wrapped by the constructors).
    pub theta: f64,
}

impl Pose {
    /// A pose, heading wrapped.
    #[inline]
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// The identity.
    pub const IDENTITY: Pose = Pose {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// `self * other`: `other` expressed in `self`'s frame, mapped out.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        let (s, c) = self.theta.sin_cos();
        Pose::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )
    }

    /// The inverse transform.
    #[inline]
    pub fn inverse(&self) -> Pose {
        let (s, c) = self.theta.sin_cos();
        Pose::new(
            -(c * self.x + s * self.y),
            s * self.x - c * self.y,
            -self.theta,
        )
    }

    /// `self^-1 * other`: `other` seen from `self` (an odometry increment).
    #[inline]
    pub fn between(&self, other: &Pose) -> Pose {
        self.inverse().compose(other)
    }

    /// Maps a point from this pose's frame to the outer frame.
    #[inline]
    pub fn transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    /// Maps a point from the outer frame into this pose's frame.
    #[inline]
    pub fn inverse_transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        let dx = p[0] - self.x;
        let dy = p[1] - self.y;
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// Whether a camera at this pose, looking along its heading, sees point
    /// `p` (outer frame): within `range` (m) and `half_fov` (rad) of the
    /// heading.
    #[inline]
    pub fn sees(&self, p: [f64; 2], range: f64, half_fov: f64) -> bool {
        let b = self.inverse_transform_point(p);
        b[0].hypot(b[1]) <= range && b[1].atan2(b[0]).abs() <= half_fov
    }

    /// The point mirror through the field centre: (-x, -y, theta + pi).
    #[inline]
    pub fn mirrored(&self) -> Pose {
        Pose::new(-self.x, -self.y, self.theta + PI)
    }

    /// Euclidean distance of the positions, m.
    #[inline]
    pub fn distance(&self, other: &Pose) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Absolute heading difference, rad, in [0, pi].
    #[inline]
    pub fn heading_error(&self, other: &Pose) -> f64 {
        angle_diff(self.theta, other.theta).abs()
    }

    /// True when every component is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

impl From<Pose2d> for Pose {
    fn from(p: Pose2d) -> Self {
        Pose::new(p.x, p.y, p.theta)
    }
}

impl From<Pose> for Pose2d {
    fn from(p: Pose) -> Self {
        Pose2d {
            x: p.x,
            y: p.y,
            theta: p.theta,
        }
    }
}

/// The combined pose metric of the clustering: position distance and heading
/// difference, the heading scaled by `heading_scale` (m per rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseMetric {
    /// Metres that one radian of heading difference counts as.
    pub heading_scale: f64,
}

impl PoseMetric {
    /// Squared distance between two poses under this metric, m^2.
    #[inline]
    pub fn distance_sq(&self, a: &Pose, b: &Pose) -> f64 {
        let dx = a.x - b.x;
        let dy = a.y - b.y;
        let dh = angle_diff(a.theta, b.theta) * self.heading_scale;
        dx * dx + dy * dy + dh * dh
    }

    /// Distance between two poses under this metric, m.
    #[inline]
    pub fn distance(&self, a: &Pose, b: &Pose) -> f64 {
        self.distance_sq(a, b).sqrt()
    }
}

/// Accumulates a weighted mean of poses, heading as a circular mean.
#[derive(Debug, Clone, Copy, Default)]
pub struct PoseMean {
    sum_w: f64,
    sum_x: f64,
    sum_y: f64,
    sum_c: f64,
    sum_s: f64,
    count: u32,
}

impl PoseMean {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a pose with weight `w` (> 0).
    #[inline]
    pub fn add(&mut self, p: &Pose, w: f64) {
        self.sum_w += w;
        self.sum_x += w * p.x;
        self.sum_y += w * p.y;
        let (s, c) = p.theta.sin_cos();
        self.sum_c += w * c;
        self.sum_s += w * s;
        self.count += 1;
    }

    /// Number of poses added.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Sum of the weights.
    pub fn weight(&self) -> f64 {
        self.sum_w
    }

    /// The mean, `None` when nothing (or zero weight) was added or the
    /// headings cancel exactly.
    pub fn mean(&self) -> Option<Pose> {
        if self.count == 0 || self.sum_w <= 0.0 || !self.sum_w.is_finite() {
            return None;
        }
        if self.sum_c == 0.0 && self.sum_s == 0.0 {
            return None;
        }
        Some(Pose::new(
            self.sum_x / self.sum_w,
            self.sum_y / self.sum_w,
            self.sum_s.atan2(self.sum_c),
        ))
    }

    /// Mean resultant length of the headings in [0, 1] (1: all equal).
    pub fn heading_concentration(&self) -> f64 {
        if self.sum_w <= 0.0 {
            return 0.0;
        }
        self.sum_c.hypot(self.sum_s) / self.sum_w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap_edges() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5 + 4.0 * TAU) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn circular_mean_across_pi() {
        let mut m = PoseMean::new();
        m.add(&Pose::new(0.0, 0.0, PI - 0.1), 1.0);
        m.add(&Pose::new(2.0, 0.0, -PI + 0.1), 1.0);
        let p = m.mean().unwrap();
        assert!((p.x - 1.0).abs() < 1e-12);
        assert!(angle_diff(p.theta, PI).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn wrapped_in_range(a in -1e6f64..1e6) {
            let w = wrap_angle(a);
            prop_assert!(w > -PI && w <= PI);
            prop_assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-6);
        }

        #[test]
        fn compose_inverse_is_identity(x in -10.0f64..10.0, y in -10.0f64..10.0, t in -4.0f64..4.0) {
            let p = Pose::new(x, y, t);
            let i = p.compose(&p.inverse());
            prop_assert!(i.x.abs() < 1e-9 && i.y.abs() < 1e-9 && i.theta.abs() < 1e-9);
            let q = Pose::new(y, x, -t);
            let b = p.between(&q);
            let back = p.compose(&b);
            prop_assert!(back.distance(&q) < 1e-9 && back.heading_error(&q) < 1e-9);
        }

        #[test]
        fn point_transforms_invert(x in -10.0f64..10.0, y in -10.0f64..10.0, t in -4.0f64..4.0, px in -5.0f64..5.0, py in -5.0f64..5.0) {
            let p = Pose::new(x, y, t);
            let w = p.transform_point([px, py]);
            let b = p.inverse_transform_point(w);
            prop_assert!((b[0] - px).abs() < 1e-9 && (b[1] - py).abs() < 1e-9);
        }
    }
}

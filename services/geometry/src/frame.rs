//! Typed frames: a [`Transform<To, From>`] maps coordinates given in frame
//! `From` into frame `To`, so a composition the wrong way round (the
//! odometry applied to the field pose from the wrong side, a field pose
//! taken for an odometry pose) does not compile.
//!
//! The frames:
//! - [`Field`]: the map's; origin at the centre mark, x towards the
//!   opponent's goal.
//! - [`Odometry`]: where the InEKF started; it drifts against the field.
//! - [`Body`]: the robot's ground frame under the IMU, x forward.
//!
//! The fused pose is a `Transform<Field, Body>`, the InEKF's odometry a
//! `Transform<Odometry, Body>`, ROS's `map -> odom` a
//! `Transform<Field, Odometry>`, and an odometry increment a [`Motion`]
//! (the body at the end of the interval in the frame of the body at its
//! start).
//!
//! ```
//! use claploc_geometry::frame::{Body, Field, Odometry, Transform};
//! let fused = Transform::<Field, Body>::new(1.0, 2.0, 0.5);
//! let odometry = Transform::<Odometry, Body>::new(0.3, -0.1, 0.2);
//! let map_to_odom: Transform<Field, Odometry> = fused * odometry.inverse();
//! assert!((map_to_odom * odometry).pose().distance(&fused.pose()) < 1e-12);
//! ```
//!
//! ```compile_fail
//! use claploc_geometry::frame::{Body, Field, Odometry, Transform};
//! let fused = Transform::<Field, Body>::new(1.0, 2.0, 0.5);
//! let odometry = Transform::<Odometry, Body>::new(0.3, -0.1, 0.2);
//! let wrong = fused * odometry; // Body is not Odometry: does not compile
//! ```
//!
//! The untyped [`Pose`] stays the numbers of the messages and of the inner
//! loops; [`Transform::pose`] and [`Transform::from_pose`] cross over at
//! the boundaries, where the frames are known.

use crate::Pose;
use core::fmt::Debug;
use core::marker::PhantomData;
use core::ops::Mul;

/// A coordinate frame (a marker type).
pub trait Frame: Copy + Debug + PartialEq + 'static {
    /// The frame's name, as in messages and logs.
    const NAME: &'static str;
}

/// The field's frame (the map's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field;
/// The odometry's frame (where the InEKF started).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Odometry;
/// The robot's ground frame under the IMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Body;

impl Frame for Field {
    const NAME: &'static str = "field";
}
impl Frame for Odometry {
    const NAME: &'static str = "odometry";
}
impl Frame for Body {
    const NAME: &'static str = "body";
}

/// A rigid transform in SE(2) that maps coordinates in `From` into `To`
/// (equivalently: the pose of `From`'s origin and axes in `To`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<To: Frame, From: Frame> {
    pose: Pose,
    frames: PhantomData<fn(From) -> To>,
}

/// An odometry increment: the body at the end of the interval in the frame
/// of the body at its start.
pub type Motion = Transform<Body, Body>;
/// The robot on the field (the fused pose, a local estimate, a centroid).
pub type FieldPose = Transform<Field, Body>;
/// The robot in the odometry's frame (the InEKF's pose).
pub type OdometryPose = Transform<Odometry, Body>;

impl<To: Frame, From: Frame> Transform<To, From> {
    /// The transform of `From`'s origin at (x, y) in `To` with heading
    /// `theta` (wrapped).
    #[inline]
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self::from_pose(Pose::new(x, y, theta))
    }

    /// The transform whose numbers are `pose` (a message's pose, whose
    /// frames the caller knows).
    #[inline]
    pub fn from_pose(pose: Pose) -> Self {
        Self {
            pose,
            frames: PhantomData,
        }
    }

    /// `From` where `To` is: the robot at the frame's origin, or a motion
    /// that did not move.
    #[inline]
    pub fn origin() -> Self {
        Self::from_pose(Pose::IDENTITY)
    }

    /// The numbers, untyped (for messages and inner loops).
    #[inline]
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// The transform back: `To` into `From`.
    #[inline]
    pub fn inverse(&self) -> Transform<From, To> {
        Transform::from_pose(self.pose.inverse())
    }

    /// `self^-1 * other`: `other`'s frame seen from this one's (both given
    /// in `To`); for two odometry poses, the [`Motion`] between them.
    #[inline]
    pub fn between<Other: Frame>(&self, other: &Transform<To, Other>) -> Transform<From, Other> {
        Transform::from_pose(self.pose.between(&other.pose))
    }

    /// Maps a point of `From` into `To`.
    #[inline]
    pub fn apply(&self, p: Point<From>) -> Point<To> {
        let [x, y] = self.pose.transform_point([p.x, p.y]);
        Point::new(x, y)
    }

    /// True when every number is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.pose.is_finite()
    }
}

impl<A: Frame, B: Frame, C: Frame> Mul<Transform<B, C>> for Transform<A, B> {
    type Output = Transform<A, C>;

    /// Composition: `C` into `B`, then `B` into `A`.
    #[inline]
    fn mul(self, rhs: Transform<B, C>) -> Transform<A, C> {
        Transform::from_pose(self.pose.compose(&rhs.pose))
    }
}

/// A point in frame `F`, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point<F: Frame> {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    frame: PhantomData<F>,
}

impl<F: Frame> Point<F> {
    /// The point (x, y) of `F`.
    #[inline]
    pub fn new(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            frame: PhantomData,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composition_follows_the_frames_and_matches_the_untyped_pose() {
        let fused = Transform::<Field, Body>::new(1.0, 2.0, 0.5);
        let odometry = Transform::<Odometry, Body>::new(0.3, -0.1, 0.2);
        let map_to_odom = fused * odometry.inverse();
        assert_eq!(
            map_to_odom.pose(),
            fused.pose().compose(&odometry.pose().inverse())
        );
        let back = map_to_odom * odometry;
        assert!(back.pose().distance(&fused.pose()) < 1e-12);
        assert!(back.pose().heading_error(&fused.pose()) < 1e-12);
    }

    #[test]
    fn a_motion_between_odometry_poses_carries_a_field_pose() {
        let then = Transform::<Odometry, Body>::new(0.0, 0.0, 0.0);
        let now = Transform::<Odometry, Body>::new(1.0, 0.0, core::f64::consts::FRAC_PI_2);
        let d: Motion = then.between(&now);
        // the field pose facing +y carries the 1 m forward step along +y
        let fused_then = Transform::<Field, Body>::new(2.0, 3.0, core::f64::consts::FRAC_PI_2);
        let fused_now = fused_then * d;
        assert!(fused_now.pose().distance(&Pose::new(2.0, 4.0, 0.0)) < 1e-12);
        assert!((fused_now.pose().theta - core::f64::consts::PI).abs() < 1e-12);
        let p = fused_now.apply(Point::<Body>::new(1.0, 0.0));
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 4.0).abs() < 1e-12);
        assert_eq!(Motion::origin() * d, d);
    }
}

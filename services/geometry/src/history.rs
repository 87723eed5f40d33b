//! A bounded, time-ordered history of poses, for looking a stream up at a
//! measurement's own time.
//!
//! The real-time processes receive a landmark frame (or an estimate made
//! from one) some milliseconds after the camera exposure it describes; the
//! pose stream they pair it with has moved on meanwhile. [`PoseHistory`]
//! keeps the last samples of a 500 Hz stream (odometry, fused pose) in a
//! preallocated ring and answers "the pose at time t": linear in position,
//! along the shortest arc in heading, between the two samples around `t`.
//!
//! A history holds transforms of one pair of frames (the odometry's
//! `Transform<Odometry, Body>`, the fused pose's `Transform<Field, Body>`):
//! its increments are motions of `From`, and it carries its poses only by
//! a history of the same `From`.

use crate::frame::{Frame, Transform};
use crate::{Pose, angle_diff};

/// The last `capacity` poses of a stream, oldest first, times non-decreasing.
#[derive(Debug, Clone)]
pub struct PoseHistory<To: Frame, From: Frame> {
    times: Vec<f64>,
    poses: Vec<Pose>,
    /// Physical index of the oldest sample.
    head: usize,
    len: usize,
    frames: core::marker::PhantomData<Transform<To, From>>,
}

impl<To: Frame, From: Frame> PoseHistory<To, From> {
    /// An empty history holding at most `capacity` samples (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            times: vec![0.0; capacity],
            poses: vec![Pose::IDENTITY; capacity],
            head: 0,
            len: 0,
            frames: core::marker::PhantomData,
        }
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets every sample (after a jump of the stream: a reset).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn physical(&self, i: usize) -> usize {
        (self.head + i) % self.times.len()
    }

    fn get(&self, i: usize) -> (f64, Pose) {
        let p = self.physical(i);
        (self.times[p], self.poses[p])
    }

    fn typed(sample: (f64, Pose)) -> (f64, Transform<To, From>) {
        (sample.0, Transform::from_pose(sample.1))
    }

    /// Appends a sample at `t` (s). A sample at the newest time replaces it;
    /// a non-finite one or one older than the newest is refused (`false`,
    /// nothing stored). The oldest sample goes when the history is full.
    pub fn push(&mut self, t: f64, pose: Transform<To, From>) -> bool {
        let pose = pose.pose();
        if !t.is_finite() || !pose.is_finite() {
            return false;
        }
        if let Some((newest, _)) = self.newest() {
            if t < newest {
                return false;
            }
            if t == newest {
                let p = self.physical(self.len - 1);
                self.poses[p] = pose;
                return true;
            }
        }
        let cap = self.times.len();
        let slot = if self.len < cap {
            self.len += 1;
            self.physical(self.len - 1)
        } else {
            let slot = self.head;
            self.head = (self.head + 1) % cap;
            slot
        };
        self.times[slot] = t;
        self.poses[slot] = pose;
        true
    }

    /// The newest sample.
    pub fn newest(&self) -> Option<(f64, Transform<To, From>)> {
        (self.len > 0).then(|| Self::typed(self.get(self.len - 1)))
    }

    /// The oldest sample.
    pub fn oldest(&self) -> Option<(f64, Transform<To, From>)> {
        (self.len > 0).then(|| Self::typed(self.get(0)))
    }

    /// The pose at `t`, interpolated between the samples around it; `None`
    /// outside the span of the samples held.
    pub fn at(&self, t: f64) -> Option<Transform<To, From>> {
        self.untyped_at(t).map(Transform::from_pose)
    }

    fn untyped_at(&self, t: f64) -> Option<Pose> {
        let (t0, _) = self.oldest()?;
        let (t1, p1) = self.newest()?;
        let p1 = p1.pose();
        if !(t >= t0 && t <= t1) {
            return None;
        }
        if t == t1 {
            return Some(p1);
        }
        // first logical index with time > t (exists: t < t1)
        let (mut lo, mut hi) = (0, self.len - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.get(mid).0 <= t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let (ta, a) = self.get(lo - 1);
        let (tb, b) = self.get(lo);
        if tb <= ta {
            return Some(b);
        }
        let u = (t - ta) / (tb - ta);
        Some(Pose::new(
            a.x + u * (b.x - a.x),
            a.y + u * (b.y - a.y),
            a.theta + u * angle_diff(b.theta, a.theta),
        ))
    }

    /// The motion from `from` to `to` (s) in the frame of the pose at
    /// `from` (`at(from)^-1 * at(to)`); `None` unless both are in the span.
    pub fn increment(&self, from: f64, to: f64) -> Option<Transform<From, From>> {
        Some(self.at(from)?.between(&self.at(to)?))
    }

    /// The pose at `t`: interpolated inside the span; outside it, the
    /// nearest sample (the newest for a later `t`, the oldest for an
    /// earlier one) carried to `t` by `carrier`'s increments when `carrier`
    /// covers both times, else that sample as it is. `None` when empty.
    pub fn at_or_carried<C: Frame>(
        &self,
        t: f64,
        carrier: &PoseHistory<C, From>,
    ) -> Option<Transform<To, From>> {
        if let Some(p) = self.at(t) {
            return Some(p);
        }
        let (t1, p1) = self.newest()?;
        let (te, pe) = if t > t1 { (t1, p1) } else { self.oldest()? };
        Some(match carrier.increment(te, t) {
            Some(d) => pe * d,
            None => pe,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{Body, Field, Odometry};
    use core::f64::consts::PI;

    fn close<A: Frame, B: Frame>(a: &Transform<A, B>, b: &Pose) -> bool {
        let a = a.pose();
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && angle_diff(a.theta, b.theta).abs() < 1e-12
    }

    #[test]
    fn interpolates_inside_and_refuses_outside() {
        let mut h = PoseHistory::<Odometry, Body>::new(8);
        assert!(h.at(0.0).is_none());
        h.push(0.0, Transform::from_pose(Pose::new(0.0, 0.0, 0.0)));
        h.push(1.0, Transform::from_pose(Pose::new(1.0, 2.0, 0.2)));
        assert!(close(&h.at(0.5).unwrap(), &Pose::new(0.5, 1.0, 0.1)));
        assert!(close(&h.at(1.0).unwrap(), &Pose::new(1.0, 2.0, 0.2)));
        assert!(close(&h.at(0.0).unwrap(), &Pose::IDENTITY));
        assert!(h.at(1.5).is_none() && h.at(-0.1).is_none() && h.at(f64::NAN).is_none());
    }

    #[test]
    fn heading_takes_the_short_way_across_pi() {
        let mut h = PoseHistory::<Odometry, Body>::new(4);
        h.push(0.0, Transform::from_pose(Pose::new(0.0, 0.0, PI - 0.1)));
        h.push(1.0, Transform::from_pose(Pose::new(0.0, 0.0, -PI + 0.1)));
        let mid = h.at(0.5).unwrap();
        assert!(angle_diff(mid.pose().theta, PI).abs() < 1e-12, "{mid:?}");
    }

    #[test]
    fn ring_keeps_the_newest_and_refuses_old_or_bad_samples() {
        let mut h = PoseHistory::<Odometry, Body>::new(3);
        for i in 0..10 {
            assert!(h.push(
                i as f64,
                Transform::from_pose(Pose::new(i as f64, 0.0, 0.0))
            ));
        }
        assert_eq!(h.len(), 3);
        assert_eq!(h.oldest().unwrap().0, 7.0);
        assert_eq!(h.newest().unwrap().0, 9.0);
        assert!(close(&h.at(7.25).unwrap(), &Pose::new(7.25, 0.0, 0.0)));
        assert!(h.at(6.5).is_none());
        assert!(
            !h.push(8.0, Transform::from_pose(Pose::IDENTITY)),
            "older than the newest"
        );
        assert!(!h.push(f64::NAN, Transform::from_pose(Pose::IDENTITY)));
        assert!(!h.push(
            10.0,
            Transform::from_pose(Pose::new(f64::INFINITY, 0.0, 0.0))
        ));
        assert!(
            h.push(9.0, Transform::from_pose(Pose::new(-1.0, 0.0, 0.0))),
            "same time replaces"
        );
        assert_eq!(h.len(), 3);
        assert!(close(&h.newest().unwrap().1, &Pose::new(-1.0, 0.0, 0.0)));
        h.clear();
        assert!(h.is_empty() && h.newest().is_none());
    }

    #[test]
    fn carries_the_nearest_sample_with_another_stream() {
        // fused poses end at t = 1; odometry goes on to t = 2, 1 m forward
        // along its own x while the fused heading is pi/2 (field +y)
        let mut fused = PoseHistory::<Field, Body>::new(8);
        fused.push(0.0, Transform::from_pose(Pose::new(3.0, 0.0, PI / 2.0)));
        fused.push(1.0, Transform::from_pose(Pose::new(3.0, 1.0, PI / 2.0)));
        let mut odom = PoseHistory::<Odometry, Body>::new(8);
        odom.push(0.0, Transform::from_pose(Pose::new(10.0, 0.0, 0.0)));
        odom.push(1.0, Transform::from_pose(Pose::new(11.0, 0.0, 0.0)));
        odom.push(2.0, Transform::from_pose(Pose::new(12.0, 0.0, 0.0)));
        assert!(close(
            &fused.at_or_carried(2.0, &odom).unwrap(),
            &Pose::new(3.0, 2.0, PI / 2.0)
        ));
        assert!(close(
            &odom.increment(0.0, 2.0).unwrap(),
            &Pose::new(2.0, 0.0, 0.0)
        ));
        // the carrier does not cover t = 5: the newest as it is
        assert!(close(
            &fused.at_or_carried(5.0, &odom).unwrap(),
            &Pose::new(3.0, 1.0, PI / 2.0)
        ));
        assert!(
            PoseHistory::<Field, Body>::new(2)
                .at_or_carried(0.0, &odom)
                .is_none()
        );
    }
}

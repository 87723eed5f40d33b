//! The robot's transforms from `/tf` and `/tf_static`, bounded.

use crate::Reason;
use crate::msgs::TransformStamped;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// Frames a [`TfTree`] holds at most (later new frames are not kept).
pub const MAX_TF_FRAMES: usize = 256;
/// Links walked up from a frame at most (a deeper tree, or a cycle, is
/// not connected).
const MAX_TF_DEPTH: usize = 32;

/// One `parent -> child` transform of the robot's tree.
#[derive(Debug, Clone)]
struct Link {
    child: String,
    parent: String,
    /// The child's pose in the parent.
    pose: Isometry3<f64>,
    /// The services' stamp; 0 for a static transform.
    stamp_ns: u64,
}

/// The newest transform of each frame from `/tf` and `/tf_static`, as
/// tf2's buffer holds them (without the history: the newest wins), and
/// the lookup of one frame in another through their common ancestor.
#[derive(Debug, Default)]
pub struct TfTree {
    links: Vec<Link>,
}

impl TfTree {
    /// Keeps `t` as its child's transform (`stamp_ns` the services' stamp,
    /// 0 for a static one). `Err` for a non-finite translation or no unit
    /// quaternion (not kept); `Ok(false)` when the tree is full and the
    /// frame new.
    pub fn update(
        &mut self,
        t: &TransformStamped,
        stamp_ns: u64,
    ) -> Result<bool, (Reason, String)> {
        let tr = &t.transform.translation;
        let q = &t.transform.rotation;
        let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
        if !(tr.x.is_finite() && tr.y.is_finite() && tr.z.is_finite()) {
            return Err((
                Reason::BadTransform,
                format!(
                    "{} -> {}: translation ({}, {}, {}) is not finite",
                    t.header.frame_id, t.child_frame_id, tr.x, tr.y, tr.z
                ),
            ));
        }
        if !(n.is_finite() && (0.5..=1.5).contains(&n)) {
            return Err((
                Reason::BadTransform,
                format!(
                    "{} -> {}: rotation {q:?} is not a unit quaternion",
                    t.header.frame_id, t.child_frame_id
                ),
            ));
        }
        let pose = Isometry3::from_parts(
            Translation3::new(tr.x, tr.y, tr.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
        );
        if let Some(l) = self.links.iter_mut().find(|l| l.child == t.child_frame_id) {
            if l.parent != t.header.frame_id {
                l.parent.clone_from(&t.header.frame_id);
            }
            l.pose = pose;
            l.stamp_ns = stamp_ns;
            return Ok(true);
        }
        if self.links.len() >= MAX_TF_FRAMES {
            return Ok(false);
        }
        self.links.push(Link {
            child: t.child_frame_id.clone(),
            parent: t.header.frame_id.clone(),
            pose,
            stamp_ns,
        });
        Ok(true)
    }

    /// `frame`'s ancestors with its pose in each: `[(frame, identity),
    /// (parent, pose in parent), ...]` up to the root, and the newest stamp
    /// on the way to each.
    fn up<'a>(&'a self, frame: &'a str, out: &mut Vec<(&'a str, Isometry3<f64>, u64)>) {
        out.clear();
        out.push((frame, Isometry3::identity(), 0));
        let mut at = frame;
        while out.len() <= MAX_TF_DEPTH {
            let Some(l) = self.links.iter().find(|l| l.child == at) else {
                return;
            };
            let (_, pose, stamp) = out[out.len() - 1];
            out.push((&l.parent, l.pose * pose, stamp.max(l.stamp_ns)));
            at = &l.parent;
        }
        // deeper than any robot's tree, or a cycle
        out.clear();
    }

    /// The origin of `frame` in `target` and the newest stamp of the
    /// transforms that connect them (0: static ones only), or `None` when
    /// they are not connected.
    pub fn lookup(&self, target: &str, frame: &str) -> Option<([f64; 3], u64)> {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        self.up(frame, &mut a);
        self.up(target, &mut b);
        for (name, in_common, sa) in &a {
            if let Some((_, target_in_common, sb)) = b.iter().find(|(n, _, _)| n == name) {
                let p = target_in_common.inverse() * in_common;
                let t = p.translation.vector;
                return Some(([t.x, t.y, t.z], (*sa).max(*sb)));
            }
        }
        None
    }
}

//! What the bridge keeps between ticks, and what it does with each message
//! from either side.

use super::MAX_SERVICES;
use super::ports::RosPorts;
use crate::Reason;
use crate::convert::{
    Clock, TfTree, check_age, check_header, check_stamp, diagnostic_status, header, imu_sample,
    kinematics_sample, local_pile, map_to_odom, phase_contacts, planar_pose, pose_message,
    transform,
};
use crate::msgs::{BoundedPoseArray, DiagnosticArray, Imu, Phase, PoseArray, TfMessage};
use claploc_geometry::frame::{Body, FieldPose, Odometry, OdometryPose};
use claploc_geometry::{PoseHistory, PoseMetric};
use claploc_runtime::{Publisher, Runtime, monotonic_ns};
use intake::RejectLog;
use rt_config::Ros2Config;
use scenario::Observation;
use shared_types::stamp::seconds;
use shared_types::{
    FusedPose, Health, Hypotheses, ImuSample, LandmarkFrame, LegKinematics, LocalEstimate,
    ResetRequest, odometry_status, pose_status, reset_kind,
};

/// One service's latest health reports.
pub(super) struct Seen {
    pub(super) latest: Health,
    pub(super) previous: Option<Health>,
    pub(super) at_ns: u64,
}

/// A camera frame's detections waiting for its other half (markings for
/// goalposts, or the other way round).
pub(super) struct Pending {
    pub(super) stamp_ns: u64,
    pub(super) origin_ns: u64,
    pub(super) since_ns: u64,
    pub(super) markings: bool,
    pub(super) goalposts: bool,
}

/// Everything the loop keeps between ticks.
pub(super) struct State<'a> {
    pub(super) c: &'a Ros2Config,
    pub(super) clock: Clock,
    pub(super) rt: &'a Runtime,
    pub(super) log: RejectLog<Reason>,
    pub(super) odometry: PoseHistory<Odometry, Body>,
    pub(super) next_pose_ns: u64,
    pub(super) pose_period_ns: u64,
    pub(super) services: Vec<(String, Seen)>,
    pub(super) next_diagnostics_ns: u64,
    pub(super) pending: Option<Pending>,
    pub(super) observations: Vec<Observation>,
    pub(super) hardware_id: String,
    /// The robot's transforms (`/tf`, `/tf_static`).
    pub(super) tree: TfTree,
    /// The feet in contact (left, right) from the newest support phase.
    pub(super) contacts: Option<(bool, bool)>,
    /// The stamp of the newest kinematics published.
    pub(super) last_kinematics_ns: u64,
    /// The newest local estimate (its frame's pile is published when the
    /// frame's hypotheses arrive: clap-local publishes the estimate first).
    pub(super) local: Option<LocalEstimate>,
    /// clap-local's pose metric and final cluster window.
    pub(super) pile_metric: PoseMetric,
    pub(super) pile_radius: f64,
    /// The pile's message, filled in place.
    pub(super) pile: Box<BoundedPoseArray>,
    pub(super) next_pile_ns: u64,
    pub(super) pile_period_ns: u64,
}

impl State<'_> {
    pub(super) fn reject(&mut self, reason: Reason, what: &str, detail: &str) {
        self.rt.reject(reason);
        if let Some(n) = self.log.note(reason, 1, monotonic_ns()) {
            eprintln!(
                "claploc ros2: {what}: rejected ({}): {detail} ({n} since the last line; counted in the health of service ros2)",
                reason.name()
            );
        }
    }

    pub(super) fn ros_now_ns(&self) -> i64 {
        (monotonic_ns() as i64).saturating_add(self.clock.offset_ns)
    }

    pub(super) fn odometry(&mut self, o: &shared_types::Odometry) {
        if o.status & odometry_status::REINITIALISED != 0 {
            self.odometry.clear();
        }
        let p = OdometryPose::from_pose(o.planar.into());
        // an older or non-finite sample is left out of the history
        self.odometry.push(seconds(o.header.stamp_ns), p);
    }

    pub(super) fn pose(&mut self, p: &FusedPose, ros: &RosPorts) {
        if p.status & pose_status::NOT_LOCALIZED != 0 {
            return;
        }
        let stamp = p.header.stamp_ns;
        let reset = p.status & pose_status::RESET != 0;
        if self.pose_period_ns > 0 && stamp < self.next_pose_ns && !reset {
            return;
        }
        self.next_pose_ns = stamp.saturating_add(self.pose_period_ns);
        let m = pose_message(&self.clock, p, &self.c.map_frame);
        if ros.pose.publish(m).is_err() {
            self.reject(
                Reason::PublishFailed,
                &self.c.pose_topic.clone(),
                "send window full",
            );
        }
        let Some(tf) = &ros.tf else { return };
        // the odometry at the pose's time (the pose is at an odometry sample)
        let Some(odom) = self.odometry.at(seconds(stamp)) else {
            return;
        };
        let mut transforms = Vec::with_capacity(2);
        if self.c.tf {
            let fused = FieldPose::from_pose(p.pose.into());
            transforms.push(transform(
                &self.clock,
                stamp,
                &self.c.map_frame,
                &self.c.odom_frame,
                &map_to_odom(&fused, &odom).pose(),
            ));
        }
        if self.c.odom_tf {
            transforms.push(transform(
                &self.clock,
                stamp,
                &self.c.odom_frame,
                &self.c.base_frame,
                &odom.pose(),
            ));
        }
        if ros.tf_publish(tf, transforms).is_err() {
            self.reject(Reason::PublishFailed, "/tf", "send window full");
        }
    }

    pub(super) fn health(&mut self, h: &Health) {
        let name = h.service_name().to_string();
        let now = monotonic_ns();
        if let Some((_, s)) = self.services.iter_mut().find(|(n, _)| *n == name) {
            s.previous = Some(s.latest);
            s.latest = *h;
            s.at_ns = now;
        } else if self.services.len() < MAX_SERVICES {
            self.services.push((
                name,
                Seen {
                    latest: *h,
                    previous: None,
                    at_ns: now,
                },
            ));
        }
    }

    pub(super) fn diagnostics(&mut self, ros: &RosPorts) {
        let Some(p) = &ros.diagnostics else { return };
        let now = monotonic_ns();
        if now < self.next_diagnostics_ns {
            return;
        }
        self.next_diagnostics_ns =
            now + shared_types::stamp::Nanos::period(self.c.diagnostics_hz).ns();
        // stale after three missed reports at the services' 1 Hz
        let stale_ns = 3_000_000_000;
        let status = self
            .services
            .iter()
            .map(|(_, s)| {
                diagnostic_status(
                    &s.latest,
                    s.previous.as_ref(),
                    now.saturating_sub(s.at_ns),
                    stale_ns,
                    &self.hardware_id,
                )
            })
            .collect();
        let m = DiagnosticArray {
            header: header(&self.clock, now, ""),
            status,
        };
        if p.publish(m).is_err() {
            let topic = self.c.diagnostics_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    pub(super) fn centroids(&mut self, g: &shared_types::GlobalEstimate, ros: &RosPorts) {
        let Some(p) = &ros.centroids else { return };
        if g.valid != 1 {
            return;
        }
        let m = PoseArray {
            header: header(&self.clock, g.header.stamp_ns, &self.c.map_frame),
            poses: g.centroids.iter().map(planar_pose).collect(),
        };
        if p.publish(m).is_err() {
            let topic = self.c.centroids_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    /// The local pile of a frame of hypotheses, when its local estimate
    /// was seen and a pile is due.
    pub(super) fn pile(&mut self, h: &Hypotheses, ros: &RosPorts) {
        let Some(p) = &ros.pile else { return };
        let Some(local) = self.local.filter(|l| l.frame_seq == h.frame_seq) else {
            return;
        };
        let stamp = h.header.stamp_ns;
        if stamp < self.next_pile_ns {
            return;
        }
        let left_out = local_pile(
            h,
            &local,
            &self.pile_metric,
            self.pile_radius,
            &mut self.pile,
        );
        if self.pile.poses().is_empty() {
            return;
        }
        self.next_pile_ns = stamp.saturating_add(self.pile_period_ns);
        self.pile.header.stamp = self.clock.to_ros(stamp);
        if left_out > 0 {
            let topic = self.c.pile_topic.clone();
            self.reject(
                Reason::PileTruncated,
                &topic,
                &format!(
                    "{left_out} hypotheses in the window left out (a message holds {})",
                    crate::msgs::BOUNDED_POSES
                ),
            );
        }
        if p.publish((*self.pile).clone()).is_err() {
            let topic = self.c.pile_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    pub(super) fn reset(
        &mut self,
        mut r: ResetRequest,
        resets: &Publisher<ResetRequest>,
        what: &str,
    ) {
        r.header.origin_ns = monotonic_ns();
        match resets.publish(&r) {
            Ok(_) => eprintln!(
                "claploc ros2: {what}: {} sent",
                reset_kind::name(r.kind).unwrap_or("?")
            ),
            Err(e) => self.reject(Reason::PublishFailed, what, &e.to_string()),
        }
    }

    /// Publishes the pending frame (when there is one).
    pub(super) fn flush(&mut self, detections: &Publisher<LandmarkFrame>) {
        let Some(p) = self.pending.take() else { return };
        let mut f = scenario::messages::landmark_frame(0.0, &self.observations);
        self.observations.clear();
        f.header.stamp_ns = p.stamp_ns;
        f.header.origin_ns = p.origin_ns;
        if let Err(e) = detections.publish(&f) {
            self.reject(Reason::PublishFailed, "claploc/detections", &e.to_string());
        }
    }

    /// One detection message's part of a frame: checked, merged with the
    /// other part of the same stamp, published when complete.
    pub(super) fn detections(
        &mut self,
        h: &crate::msgs::Header,
        what: &str,
        is_markings: bool,
        fill: impl FnOnce(&mut Self),
        detections: &Publisher<LandmarkFrame>,
    ) {
        let now_ros = self.ros_now_ns();
        let stamp = match check_header(
            h,
            &self.clock,
            &self.c.base_frame,
            now_ros,
            shared_types::stamp::Nanos::from_secs(self.c.max_age_s).signed(),
        ) {
            Ok(s) => s,
            Err((reason, detail)) => return self.reject(reason, what, &detail),
        };
        if self.pending.as_ref().is_some_and(|p| {
            p.stamp_ns != stamp || (is_markings && p.markings) || (!is_markings && p.goalposts)
        }) {
            // another frame's (or a resent half): the waiting one goes alone
            self.flush(detections);
        }
        let now = monotonic_ns();
        let p = self.pending.get_or_insert(Pending {
            stamp_ns: stamp,
            origin_ns: now,
            since_ns: now,
            markings: false,
            goalposts: false,
        });
        if is_markings {
            p.markings = true;
        } else {
            p.goalposts = true;
        }
        let complete = (p.markings || self.c.markings_topic.is_empty())
            && (p.goalposts || self.c.goalposts_topic.is_empty());
        fill(self);
        if complete {
            self.flush(detections);
        }
    }

    /// An `Imu` onto `claploc/imu`.
    pub(super) fn imu(&mut self, m: &Imu, out: &Publisher<ImuSample>) {
        let now_ros = self.ros_now_ns();
        let max_age = shared_types::stamp::Nanos::from_secs(self.c.max_age_s).signed();
        match imu_sample(m, &self.clock, &self.c.imu_frame, now_ros, max_age) {
            Ok(mut sample) => {
                sample.header.origin_ns = monotonic_ns();
                if let Err(e) = out.publish(&sample) {
                    self.reject(Reason::PublishFailed, "claploc/imu", &e.to_string());
                }
            }
            Err((reason, detail)) => {
                let topic = self.c.imu_topic.clone();
                self.reject(reason, &topic, &detail);
            }
        }
    }

    /// A support phase: the contacts of the kinematics from now on.
    pub(super) fn phase(&mut self, m: &Phase) {
        let r = check_stamp(m.header.stamp, &self.clock).and_then(|_| phase_contacts(m));
        match r {
            Ok(c) => self.contacts = Some(c),
            Err((reason, detail)) => {
                let topic = self.c.support_phase_topic.clone();
                self.reject(reason, &topic, &detail);
            }
        }
    }

    /// The transforms of a `/tf` (`is_static` false) or `/tf_static`
    /// message into the tree.
    pub(super) fn transforms(&mut self, m: &TfMessage, is_static: bool) {
        let what = if is_static { "/tf_static" } else { "/tf" };
        for t in &m.transforms {
            let stamp = if is_static {
                0
            } else {
                match check_stamp(t.header.stamp, &self.clock) {
                    Ok(s) => s,
                    Err((reason, detail)) => {
                        let d = format!("{} -> {}: {detail}", t.header.frame_id, t.child_frame_id);
                        self.reject(reason, what, &d);
                        continue;
                    }
                }
            };
            if let Err((reason, detail)) = self.tree.update(t, stamp) {
                self.reject(reason, what, &detail);
            }
        }
    }

    /// The soles in the IMU frame at the newest transforms' stamp, with
    /// the support phase's contacts, onto `claploc/kinematics` (once per
    /// stamp, once a phase has arrived).
    pub(super) fn feet(&mut self, out: &Publisher<LegKinematics>) {
        let Some(contacts) = self.contacts else {
            return;
        };
        let c = self.c;
        let mut soles = [[0.0; 3]; 2];
        let mut stamp = 0;
        for (i, sole) in [&c.left_sole_frame, &c.right_sole_frame].iter().enumerate() {
            match self.tree.lookup(&c.imu_frame, sole) {
                Some((p, s)) => {
                    soles[i] = p;
                    stamp = stamp.max(s);
                }
                None => {
                    let d = format!(
                        "{sole} is not connected to {} by the transforms so far",
                        c.imu_frame
                    );
                    return self.reject(Reason::NoTransform, "/tf", &d);
                }
            }
        }
        // nothing moved since the last (or static transforms only)
        if stamp <= self.last_kinematics_ns {
            return;
        }
        self.last_kinematics_ns = stamp;
        let max_age = shared_types::stamp::Nanos::from_secs(c.max_age_s).signed();
        let r = check_age(self.clock.to_ros(stamp), self.ros_now_ns(), max_age)
            .and_then(|_| kinematics_sample(stamp, soles, contacts));
        match r {
            Ok(mut k) => {
                k.header.origin_ns = monotonic_ns();
                if let Err(e) = out.publish(&k) {
                    self.reject(Reason::PublishFailed, "claploc/kinematics", &e.to_string());
                }
            }
            Err((reason, detail)) => self.reject(reason, "/tf", &format!("the soles: {detail}")),
        }
    }

    /// A half frame that waited `merge_wait_ms` goes alone.
    pub(super) fn flush_if_waited(&mut self, detections: &Publisher<LandmarkFrame>) {
        let wait = shared_types::stamp::Nanos::from_millis(self.c.merge_wait_ms).ns();
        if self
            .pending
            .as_ref()
            .is_some_and(|p| monotonic_ns().saturating_sub(p.since_ns) >= wait)
        {
            self.flush(detections);
        }
    }
}

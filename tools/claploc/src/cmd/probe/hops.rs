//! Hop matching of the pipeline probe: from the headers of the messages it
//! reads, which input a message was made from (`origin_ns` is carried along
//! the chain unchanged) and how long each stage took (`publish_ns` of the
//! output minus `publish_ns` of its input).
//!
//! Pure: the caller feeds headers in the order it read them (upstream
//! topics first in each round); no clock reads.

use claploc_runtime::probe::{LatencyStats, latency_histogram};
use hdrhistogram::Histogram;
use shared_types::Header;
use std::collections::{HashMap, VecDeque};

/// One measured hop of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hop {
    /// Detections published -> validated landmarks published (intake).
    SensorIntake,
    /// Landmarks -> local estimate (clap-local).
    IntakeLocal,
    /// Local estimate -> the fused pose carrying the frame's origin (fusion).
    LocalFusion,
    /// IMU sample -> odometry (inekf).
    ImuInekf,
    /// Odometry -> fused pose (fusion).
    InekfFusion,
    /// Detections frame published -> fused pose reflecting it.
    FrameToPose,
    /// IMU sample published -> fused pose.
    ImuToPose,
}

impl Hop {
    /// Every hop, in report order.
    pub const ALL: [Hop; 7] = [
        Hop::SensorIntake,
        Hop::IntakeLocal,
        Hop::LocalFusion,
        Hop::ImuInekf,
        Hop::InekfFusion,
        Hop::FrameToPose,
        Hop::ImuToPose,
    ];

    /// Stable key (JSON, tables).
    pub fn key(self) -> &'static str {
        match self {
            Hop::SensorIntake => "sensor_intake",
            Hop::IntakeLocal => "intake_local",
            Hop::LocalFusion => "local_fusion",
            Hop::ImuInekf => "imu_inekf",
            Hop::InekfFusion => "inekf_fusion",
            Hop::FrameToPose => "frame_to_pose",
            Hop::ImuToPose => "imu_to_pose",
        }
    }

    /// Human label.
    pub fn label(self) -> &'static str {
        match self {
            Hop::SensorIntake => "sensor -> intake",
            Hop::IntakeLocal => "intake -> local",
            Hop::LocalFusion => "local -> fusion",
            Hop::ImuInekf => "imu -> inekf",
            Hop::InekfFusion => "inekf -> fusion",
            Hop::FrameToPose => "frame -> pose (e2e)",
            Hop::ImuToPose => "imu -> pose (e2e)",
        }
    }

    fn index(self) -> usize {
        self as usize
    }

    /// One stage (a service's hop), not an end-to-end chain.
    pub fn is_stage(self) -> bool {
        !matches!(self, Hop::FrameToPose | Hop::ImuToPose)
    }
}

/// Which topic a header was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seen {
    /// `claploc/detections`.
    Detections,
    /// `claploc/landmarks`.
    Landmarks,
    /// `claploc/local-estimate`.
    LocalEstimate,
    /// `claploc/imu`.
    Imu,
    /// `claploc/odometry`.
    Odometry,
    /// `claploc/pose`.
    Pose,
}

/// Recent `origin_ns -> publish_ns` of one topic, bounded.
struct Recent {
    map: HashMap<u64, u64>,
    order: VecDeque<u64>,
    cap: usize,
}

impl Recent {
    fn new(cap: usize) -> Self {
        Self {
            map: HashMap::with_capacity(cap),
            order: VecDeque::with_capacity(cap),
            cap,
        }
    }

    fn insert(&mut self, origin: u64, publish: u64) {
        if self.map.insert(origin, publish).is_none() {
            if self.order.len() == self.cap
                && let Some(old) = self.order.pop_front()
            {
                self.map.remove(&old);
            }
            self.order.push_back(origin);
        }
    }

    fn get(&self, origin: u64) -> Option<u64> {
        self.map.get(&origin).copied()
    }

    fn take(&mut self, origin: u64) -> Option<u64> {
        self.map.remove(&origin)
    }
}

/// Histograms per hop: the whole run and the current interval.
pub struct HopStats {
    total: Vec<Histogram<u64>>,
    interval: Vec<Histogram<u64>>,
    detections: Recent,
    landmarks: Recent,
    local: Recent,
    imu: Recent,
    odometry: Recent,
    /// Fused poses seen.
    pub poses: u64,
    /// Fused poses whose origin is none of the inputs seen (started before
    /// the probe, or by a source it does not read).
    pub unmatched_poses: u64,
}

/// Kept per topic: 4 s of 500 Hz, far longer than any chain takes.
const KEEP: usize = 2048;

impl Default for HopStats {
    fn default() -> Self {
        Self::new()
    }
}

impl HopStats {
    /// Empty.
    pub fn new() -> Self {
        Self {
            total: Hop::ALL.iter().map(|_| latency_histogram()).collect(),
            interval: Hop::ALL.iter().map(|_| latency_histogram()).collect(),
            detections: Recent::new(KEEP),
            landmarks: Recent::new(KEEP),
            local: Recent::new(KEEP),
            imu: Recent::new(KEEP),
            odometry: Recent::new(KEEP),
            poses: 0,
            unmatched_poses: 0,
        }
    }

    fn record(&mut self, hop: Hop, from: u64, to: u64) {
        // a clock step backwards cannot happen on CLOCK_MONOTONIC; a
        // foreign publisher's zero stamp would: count it as 1 ns, never panic
        let ns = to.saturating_sub(from).max(1);
        self.total[hop.index()].saturating_record(ns);
        self.interval[hop.index()].saturating_record(ns);
    }

    /// A frame sent over UDP at `sent_ns` became the landmarks of
    /// `origin` (the intake's arrival time): its hops start at the send,
    /// as those of a frame published on `claploc/detections` start at its
    /// publish. Call it before [`HopStats::observe`] of those landmarks.
    pub fn sent_by_udp(&mut self, origin: u64, sent_ns: u64) {
        self.detections.insert(origin, sent_ns);
    }

    /// Takes one header read from `topic`.
    pub fn observe(&mut self, topic: Seen, h: &Header) {
        let (o, p) = (h.origin_ns, h.publish_ns);
        match topic {
            Seen::Detections => self.detections.insert(o, p),
            Seen::Landmarks => {
                if let Some(d) = self.detections.get(o) {
                    self.record(Hop::SensorIntake, d, p);
                }
                self.landmarks.insert(o, p);
            }
            Seen::LocalEstimate => {
                if let Some(l) = self.landmarks.take(o) {
                    self.record(Hop::IntakeLocal, l, p);
                }
                self.local.insert(o, p);
            }
            Seen::Imu => self.imu.insert(o, p),
            Seen::Odometry => {
                if let Some(i) = self.imu.get(o) {
                    self.record(Hop::ImuInekf, i, p);
                }
                self.odometry.insert(o, p);
            }
            Seen::Pose => {
                self.poses += 1;
                // only the first pose of an origin reflects it
                if let Some(l) = self.local.take(o) {
                    self.record(Hop::LocalFusion, l, p);
                    if let Some(d) = self.detections.take(o) {
                        self.record(Hop::FrameToPose, d, p);
                    }
                } else if let Some(od) = self.odometry.take(o) {
                    self.record(Hop::InekfFusion, od, p);
                    if let Some(i) = self.imu.take(o) {
                        self.record(Hop::ImuToPose, i, p);
                    }
                } else {
                    self.unmatched_poses += 1;
                }
            }
        }
    }

    /// The local estimate of `origin` had no support: it changes no pose,
    /// so no pose reflects its frame (a later pose of the same origin is
    /// the verifier's answer, which carries the newest frame it pooled, and
    /// must not count as the frame's latency).
    pub fn no_estimate(&mut self, origin: u64) {
        self.local.take(origin);
        self.detections.take(origin);
    }

    /// Percentiles of `hop` over the whole run.
    pub fn total(&self, hop: Hop) -> LatencyStats {
        LatencyStats::of(&self.total[hop.index()])
    }

    /// Percentiles of `hop` since the last [`HopStats::next_interval`].
    pub fn interval(&self, hop: Hop) -> LatencyStats {
        LatencyStats::of(&self.interval[hop.index()])
    }

    /// Starts a new interval.
    pub fn next_interval(&mut self) {
        for h in &mut self.interval {
            h.reset();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(origin_ns: u64, publish_ns: u64) -> Header {
        Header {
            seq: 0,
            stamp_ns: 0,
            origin_ns,
            publish_ns,
        }
    }

    #[test]
    fn frame_chain_and_imu_chain_are_matched_by_origin() {
        let mut s = HopStats::new();
        // IMU sample 1000 -> odometry at 1030 -> pose at 1100
        s.observe(Seen::Imu, &h(1000, 1000));
        s.observe(Seen::Odometry, &h(1000, 1030));
        // frame 2000 -> landmarks 2010 -> local 2500 -> pose 2600
        s.observe(Seen::Detections, &h(2000, 2000));
        s.observe(Seen::Landmarks, &h(2000, 2010));
        s.observe(Seen::Pose, &h(1000, 1100));
        s.observe(Seen::LocalEstimate, &h(2000, 2500));
        s.observe(Seen::Pose, &h(2000, 2600));
        // a second pose of the same frame (a global estimate): not counted again
        s.observe(Seen::Pose, &h(2000, 9000));
        // a pose of an origin never seen
        s.observe(Seen::Pose, &h(5, 6000));
        let p50 = |hop| s.total(hop).p50_ns;
        assert_eq!(p50(Hop::ImuInekf), 30);
        assert_eq!(p50(Hop::InekfFusion), 70);
        assert_eq!(p50(Hop::ImuToPose), 100);
        assert_eq!(p50(Hop::SensorIntake), 10);
        assert_eq!(p50(Hop::IntakeLocal), 490);
        assert_eq!(p50(Hop::LocalFusion), 100);
        assert_eq!(p50(Hop::FrameToPose), 600);
        for hop in Hop::ALL {
            assert_eq!(s.total(hop).count, 1, "{hop:?}");
        }
        assert_eq!((s.poses, s.unmatched_poses), (4, 2));
        s.next_interval();
        assert_eq!(s.interval(Hop::ImuToPose).count, 0);
        assert_eq!(s.total(Hop::ImuToPose).count, 1);
    }

    #[test]
    fn a_udp_frame_starts_its_chain_at_the_send() {
        let mut s = HopStats::new();
        // sent at 1000, arrived (the landmarks' origin) at 2200, published
        // at 2250, its estimate at 2400, its pose at 2500
        s.sent_by_udp(2200, 1000);
        s.observe(Seen::Landmarks, &h(2200, 2250));
        s.observe(Seen::LocalEstimate, &h(2200, 2400));
        s.observe(Seen::Pose, &h(2200, 2500));
        assert_eq!(s.total(Hop::SensorIntake).p50_ns, 1250);
        assert_eq!(s.total(Hop::FrameToPose).p50_ns, 1500);
        assert_eq!(s.total(Hop::LocalFusion).p50_ns, 100);
    }

    #[test]
    fn a_frame_without_an_estimate_is_reflected_by_no_pose() {
        let mut s = HopStats::new();
        s.observe(Seen::Detections, &h(100, 100));
        s.observe(Seen::Landmarks, &h(100, 150));
        s.observe(Seen::LocalEstimate, &h(100, 300));
        s.no_estimate(100);
        // the verifier's answer, much later, carries the same origin
        s.observe(Seen::Pose, &h(100, 90_000));
        assert_eq!(s.total(Hop::IntakeLocal).count, 1);
        assert_eq!(s.total(Hop::LocalFusion).count, 0);
        assert_eq!(s.total(Hop::FrameToPose).count, 0);
        assert_eq!(s.unmatched_poses, 1);
    }

    #[test]
    fn old_origins_are_forgotten_and_bad_stamps_do_not_panic() {
        let mut s = HopStats::new();
        for k in 0..(KEEP as u64 + 10) {
            s.observe(Seen::Imu, &h(10 + k, 10 + k));
        }
        s.observe(Seen::Odometry, &h(10, 50));
        assert_eq!(s.total(Hop::ImuInekf).count, 0, "evicted");
        s.observe(Seen::Odometry, &h(10 + KEEP as u64, 5));
        // published "before" its input: recorded as 1 ns
        assert_eq!(s.total(Hop::ImuInekf).max_ns, 1);
    }
}

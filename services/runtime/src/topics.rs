//! The one table of services: name, message type and quality of service.
//!
//! Every process opens a service only through its [`Topic`] constant here, so
//! all of them ask iceoryx2 for the same QoS (a mismatch would be an open
//! error in the second process) and the same payload type (the compiler
//! checks it). Buffer sizes follow the rates and the longest time a reader
//! may be off the CPU without losing a sample: the 500 Hz streams get 1024
//! (2 s at 500 Hz; 0.2 s when a trace is replayed at 10x: a one-hour
//! soak at 10x lost 0.15 % of the IMU samples with 64, in host stalls of up
//! to 250 ms; and with 256, a live stall
//! of 1 s during a turn overflowed the InEKF's buffer when the robot's
//! backlog arrived at once: the lost samples' rotation, 17 deg, was gone),
//! the frame-rate streams 80 (2 s at 40 Hz like the 500 Hz streams, 0.2 s
//! at 10x: a soak at 10x lost 6 frames in the intake with 16, 40 ms there,
//! in a minute when the VM's own timer lateness reached p99 4 ms; only the
//! newest frame matters after a stall, but a lost one counts as a drop). A 100 Hz reader of a 500 Hz
//! stream finds about 5 new samples per wake-up. The messages are small
//! (ImuSample 80 B, LegKinematics 264 B): at most 1024 samples x 8
//! subscribers x 264 B = 2.2 MB of shared memory for the largest 500 Hz stream.

use core::marker::PhantomData;
use iceoryx2::prelude::ZeroCopySend;
use shared_types::{
    Calibration, FusedPose, GlobalEstimate, Health, Hypotheses, ImuSample, LandmarkFrame,
    LegKinematics, LocalEstimate, Odometry, Particles, Progress, ResetRequest, Stamped, TruthPose,
    names,
};

/// A message that can travel through the runtime: a `#[repr(C)]`
/// `ZeroCopySend` struct that starts with a [`shared_types::Header`] the publisher stamps
/// ([`Stamped`]).
pub trait Message: ZeroCopySend + Copy + core::fmt::Debug + Stamped + 'static {}

impl<T: ZeroCopySend + Copy + core::fmt::Debug + Stamped + 'static> Message for T {}

/// Quality of service of one publish-subscribe service (and its event).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples each subscriber queues before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Publishers allowed at once (>= 2 on inputs, so a replay fits next to
    /// the live source).
    pub max_publishers: usize,
    /// Subscribers allowed at once (services, probe, recorder, tests).
    pub max_subscribers: usize,
}

impl Qos {
    /// A 500 Hz stream (IMU, kinematics, odometry, fused pose).
    pub const STREAM: Qos = Qos {
        subscriber_buffer: 1024,
        max_publishers: 2,
        max_subscribers: 8,
    };
    /// A frame-rate stream (landmark frames and the estimates made from them).
    pub const FRAMES: Qos = Qos {
        subscriber_buffer: 80,
        max_publishers: 2,
        max_subscribers: 8,
    };
    /// Large messages at frame rate (hypotheses, 128 KiB each): a short
    /// buffer keeps the shared memory small; the verifier reads every
    /// wake-up. 8 frames: 200 ms at 40 Hz (the one-hour soak at 10x lost one
    /// message with 4, 10 ms at that speed, in a VM stall).
    pub const BULK: Qos = Qos {
        subscriber_buffer: 8,
        max_publishers: 2,
        max_subscribers: 8,
    };
    /// Rare messages with many publishers (health of every process, resets).
    pub const REPORTS: Qos = Qos {
        subscriber_buffer: 16,
        max_publishers: 16,
        max_subscribers: 8,
    };
    /// Notifiers and listeners allowed on the paired event service.
    pub fn max_event_ports(&self) -> usize {
        (self.max_publishers + self.max_subscribers).max(16)
    }
}

/// One service: its name in [`shared_types::names`], its payload type `T`
/// and its QoS. The paired event service is `name` + [`names::NOTIFY_SUFFIX`].
#[derive(Debug)]
pub struct Topic<T> {
    /// Service name.
    pub name: &'static str,
    /// Event service name (`name` + `/notify`).
    pub notify_name: &'static str,
    /// Quality of service.
    pub qos: Qos,
    _payload: PhantomData<fn() -> T>,
}

impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Topic<T> {}

impl<T: Message> Topic<T> {
    /// A topic. `notify_name` must be `name` + [`names::NOTIFY_SUFFIX`]
    /// (`concat!` takes only literals, so it is spelt out; a test over
    /// [`all`] checks the pairing).
    pub const fn new(name: &'static str, notify_name: &'static str, qos: Qos) -> Self {
        Self {
            name,
            notify_name,
            qos,
            _payload: PhantomData,
        }
    }

    /// Name, layout and QoS, without the type parameter.
    pub fn info(&self) -> TopicInfo {
        TopicInfo {
            name: self.name,
            notify_name: self.notify_name,
            layout: shared_types::layout_of::<T>(),
            qos: self.qos,
        }
    }
}

/// A [`Topic`] without its type parameter, for tools that list services.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    /// Service name.
    pub name: &'static str,
    /// Event service name.
    pub notify_name: &'static str,
    /// Payload layout (type name, size, alignment).
    pub layout: shared_types::Layout,
    /// Quality of service.
    pub qos: Qos,
}

/// Raw IMU samples, 500 Hz.
pub const IMU: Topic<ImuSample> = Topic::new(names::IMU, "claploc/imu/notify", Qos::STREAM);
/// Raw leg kinematics, 500 Hz.
pub const KINEMATICS: Topic<LegKinematics> =
    Topic::new(names::KINEMATICS, "claploc/kinematics/notify", Qos::STREAM);
/// Landmark frames from a vision process, 30-100 Hz.
pub const DETECTIONS: Topic<LandmarkFrame> =
    Topic::new(names::DETECTIONS, "claploc/detections/notify", Qos::FRAMES);
/// Validated landmark frames from intake.
pub const LANDMARKS: Topic<LandmarkFrame> =
    Topic::new(names::LANDMARKS, "claploc/landmarks/notify", Qos::FRAMES);
/// InEKF odometry, 500 Hz.
pub const ODOMETRY: Topic<Odometry> =
    Topic::new(names::ODOMETRY, "claploc/odometry/notify", Qos::STREAM);
/// Pair hypotheses per frame (large).
pub const HYPOTHESES: Topic<Hypotheses> =
    Topic::new(names::HYPOTHESES, "claploc/hypotheses/notify", Qos::BULK);
/// Local cluster estimates per frame.
pub const LOCAL_ESTIMATE: Topic<LocalEstimate> = Topic::new(
    names::LOCAL_ESTIMATE,
    "claploc/local-estimate/notify",
    Qos::FRAMES,
);
/// Global verifier estimates.
pub const GLOBAL_ESTIMATE: Topic<GlobalEstimate> = Topic::new(
    names::GLOBAL_ESTIMATE,
    "claploc/global-estimate/notify",
    Qos::FRAMES,
);
/// Fused pose, 500 Hz.
pub const POSE: Topic<FusedPose> = Topic::new(names::POSE, "claploc/pose/notify", Qos::STREAM);
/// A subsample of fusion's particles, at `fusion.particles_hz` (10 Hz;
/// 4 KiB each: the short buffer of the large messages, 0.8 s at 10 Hz).
pub const PARTICLES: Topic<Particles> =
    Topic::new(names::PARTICLES, "claploc/particles/notify", Qos::BULK);
/// Reset requests from outside.
pub const RESET: Topic<ResetRequest> =
    Topic::new(names::RESET, "claploc/reset/notify", Qos::REPORTS);
/// Health of every service, 1 Hz each.
pub const HEALTH: Topic<Health> = Topic::new(names::HEALTH, "claploc/health/notify", Qos::REPORTS);
/// Progress of every service in a lockstep replay (`runtime.lockstep`).
pub const PROGRESS: Topic<Progress> =
    Topic::new(names::PROGRESS, "claploc/progress/notify", Qos::REPORTS);
/// The camera's online calibration, about 1 Hz.
pub const CALIBRATION: Topic<Calibration> = Topic::new(
    names::CALIBRATION,
    "claploc/calibration/notify",
    Qos::REPORTS,
);
/// Ground truth (simulator only), 500 Hz.
pub const TRUTH: Topic<TruthPose> = Topic::new(names::TRUTH, "claploc/truth/notify", Qos::STREAM);

/// Every service of the pipeline, for tools that open them all.
pub fn all() -> [TopicInfo; 15] {
    [
        IMU.info(),
        KINEMATICS.info(),
        DETECTIONS.info(),
        LANDMARKS.info(),
        ODOMETRY.info(),
        HYPOTHESES.info(),
        LOCAL_ESTIMATE.info(),
        GLOBAL_ESTIMATE.info(),
        POSE.info(),
        PARTICLES.info(),
        RESET.info(),
        HEALTH.info(),
        PROGRESS.info(),
        TRUTH.info(),
        CALIBRATION.info(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notify_names_pair_the_data_names() {
        for t in all() {
            assert_eq!(
                t.notify_name,
                format!("{}{}", t.name, names::NOTIFY_SUFFIX),
                "{t:?}"
            );
        }
    }

    #[test]
    fn qos_fits_the_rates_and_replay() {
        for t in all() {
            assert!(t.qos.max_publishers >= 2, "{}: replay needs a slot", t.name);
            assert!(t.qos.max_subscribers >= 8, "{}", t.name);
            assert!(t.qos.subscriber_buffer >= 4, "{}", t.name);
        }
        for t in [IMU.info(), KINEMATICS.info(), ODOMETRY.info(), POSE.info()] {
            // a 100 Hz reader of a 500 Hz stream
            assert!(t.qos.subscriber_buffer >= 8, "{}", t.name);
        }
        assert!(HEALTH.qos.max_publishers >= rt_config::RuntimeConfig::SERVICE_NAMES.len() + 2);
    }

    #[test]
    fn names_are_unique() {
        let all = all();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                assert_ne!(a.name, b.name);
            }
        }
    }
}

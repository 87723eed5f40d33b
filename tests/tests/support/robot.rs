//! The robot's side of a pipeline test: a scenario's sensor records
//! published in real time.

use claploc_runtime::{Publisher, Runtime, topics};
use scenario::Record;
use shared_types::{Foot, ImuSample, LandmarkFrame, LegKinematics, MAX_FEET};
use std::time::{Duration, Instant};

/// Seconds to nanoseconds.
pub fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// An IMU sample at `t` (s).
pub fn imu_message(t: f64, gyro: [f64; 3], accel: [f64; 3]) -> ImuSample {
    let mut m = ImuSample::default();
    m.header.stamp_ns = ns(t);
    m.gyro = gyro;
    m.accel = accel;
    m
}

/// Leg kinematics at `t` (s).
pub fn kinematics_message(t: f64, feet: &[scenario::FootRecord]) -> LegKinematics {
    let mut m = LegKinematics::default();
    m.header.stamp_ns = ns(t);
    for (dst, f) in m.feet.iter_mut().zip(feet) {
        *dst = Foot {
            id: f.id,
            contact: f.contact as u8,
            has_cov: f.cov.is_some() as u8,
            _pad: [0; 5],
            pos: f.pos,
            cov: f.cov.unwrap_or([0.0; 3]),
        };
    }
    m.count = feet.len().min(MAX_FEET) as u32;
    m
}

/// The robot's side of the test: publishes sensor data in real time.
pub struct Robot {
    imu: Publisher<ImuSample>,
    kinematics: Publisher<LegKinematics>,
    detections: Publisher<LandmarkFrame>,
}

impl Robot {
    /// The publishers, on `rt`.
    pub fn new(rt: &Runtime) -> Self {
        Self {
            imu: rt.publisher(&topics::IMU).unwrap(),
            kinematics: rt.publisher(&topics::KINEMATICS).unwrap(),
            detections: rt.publisher(&topics::DETECTIONS).unwrap(),
        }
    }

    /// Plays the records with `t` in `[from, to)` at their time after
    /// `start` (host), kinematics before the IMU sample of the same instant;
    /// calls `between` with the instant's time after every instant. Returns
    /// the IMU samples sent.
    pub fn play(
        &self,
        records: &[Record],
        from: f64,
        to: f64,
        start: Instant,
        landmarks: bool,
        mut between: impl FnMut(f64),
    ) -> usize {
        let mut imu = 0;
        let slice: Vec<&Record> = records
            .iter()
            .filter(|r| r.t() >= from && r.t() < to)
            .collect();
        let mut i = 0;
        while i < slice.len() {
            let t = slice[i].t();
            let mut j = i;
            while j < slice.len() && slice[j].t() == t {
                j += 1;
            }
            let due = start + Duration::from_secs_f64(t);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            for r in &slice[i..j] {
                if let Record::Kinematics { t, feet } = r {
                    self.kinematics
                        .publish(&kinematics_message(*t, feet))
                        .unwrap();
                }
            }
            for r in &slice[i..j] {
                match r {
                    Record::Imu { t, gyro, accel } => {
                        self.imu.publish(&imu_message(*t, *gyro, *accel)).unwrap();
                        imu += 1;
                    }
                    Record::Landmarks { t, observations } if landmarks => {
                        let (frame, _) = intake::adapter::frame_from_observations(*t, observations);
                        self.detections.publish(&frame).unwrap();
                    }
                    _ => {}
                }
            }
            between(t);
            i = j;
        }
        imu
    }
}

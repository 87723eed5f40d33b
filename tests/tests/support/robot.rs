//! The robot's side of a pipeline test: a scenario's sensor records
//! published in real time.

use claploc_runtime::{Publisher, Runtime, topics};
use scenario::Record;
use shared_types::{ImuSample, LandmarkFrame, LegKinematics};
use std::time::{Duration, Instant};

pub use scenario::messages::{imu_message, kinematics_message};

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

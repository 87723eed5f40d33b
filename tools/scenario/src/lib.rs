//! Scenario files (format v1, JSON Lines; the contract is
//! `docs/scenario-format.md`) and poses CSV files.
//!
//! The reader is strict and streaming: it reports the first bad line as
//! `FILE:LINE: what is wrong`, never panics on any input, and holds one line
//! at a time. [`Scenario::load`] collects a whole file into per-type vectors
//! for the offline runner (a large file on two threads, `load.rs`).
#![warn(missing_docs)]

mod canonical;
mod fast;
mod load;
mod poses;
mod reader;
mod writer;

pub use poses::{PoseRow, PosesError, read_poses, read_poses_str};
pub use reader::{ScenarioError, ScenarioReader, json_kind};
pub use writer::ScenarioWriter;

use claploc_geometry::Pose;
use rt_config::FieldDimensions;
use shared_types::Label;
use std::path::Path;

/// The scenario format's `format` value.
pub const FORMAT_NAME: &str = "claploc-scenario";
/// The newest format version this crate reads and writes.
pub const FORMAT_VERSION: u64 = 1;

/// The header line.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The field: preset name as written (`"adult-size"`) or `"custom"`.
    pub field_name: String,
    /// The field's dimensions.
    pub field: FieldDimensions,
    /// Pose known at t = 0, field frame.
    pub initial_pose: Option<Pose>,
    /// Free text.
    pub description: String,
    /// Record types a reader may skip.
    pub ignore_types: Vec<String>,
}

impl Header {
    /// A header for a preset field.
    pub fn for_preset(name: &str, initial_pose: Option<Pose>, description: &str) -> Option<Self> {
        Some(Self {
            field_name: name.to_string(),
            field: FieldDimensions::preset(name)?,
            initial_pose,
            description: description.to_string(),
            ignore_types: Vec::new(),
        })
    }
}

/// One landmark observation, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Class.
    pub label: Label,
    /// x forward, m.
    pub x: f64,
    /// y left, m.
    pub y: f64,
    /// Detector confidence in [0, 1], when given.
    pub confidence: Option<f64>,
}

/// One foot of a kinematics record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootRecord {
    /// Stable small integer per foot.
    pub id: u8,
    /// Contact sensor.
    pub contact: bool,
    /// Contact point in the body frame, m.
    pub pos: [f64; 3],
    /// Variance of `pos` per axis, m^2, when given.
    pub cov: Option<[f64; 3]>,
}

/// One record after the header.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// IMU sample.
    Imu {
        /// Time, s.
        t: f64,
        /// Angular rate, body frame, rad/s.
        gyro: [f64; 3],
        /// Specific force, body frame, m/s^2.
        accel: [f64; 3],
    },
    /// Leg kinematics with contact.
    Kinematics {
        /// Time, s.
        t: f64,
        /// Feet (at most [`shared_types::MAX_FEET`], distinct ids).
        feet: Vec<FootRecord>,
    },
    /// Planar odometry in its own frame.
    Odometry {
        /// Time, s.
        t: f64,
        /// Pose in the odometry frame.
        pose: Pose,
    },
    /// One camera frame of landmarks.
    Landmarks {
        /// Time, s.
        t: f64,
        /// Observations, body frame.
        observations: Vec<Observation>,
    },
    /// Ground truth.
    Truth {
        /// Time, s.
        t: f64,
        /// True pose, field frame.
        pose: Pose,
    },
}

impl Record {
    /// The record's time, s.
    pub fn t(&self) -> f64 {
        match self {
            Record::Imu { t, .. }
            | Record::Kinematics { t, .. }
            | Record::Odometry { t, .. }
            | Record::Landmarks { t, .. }
            | Record::Truth { t, .. } => *t,
        }
    }
}

/// An IMU sample of a loaded scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuRecord {
    /// Time, s.
    pub t: f64,
    /// Angular rate, body frame, rad/s.
    pub gyro: [f64; 3],
    /// Specific force, body frame, m/s^2.
    pub accel: [f64; 3],
}

/// A kinematics sample of a loaded scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicsRecord {
    /// Time, s.
    pub t: f64,
    /// Feet.
    pub feet: Vec<FootRecord>,
}

/// A timed planar pose (odometry or truth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPose {
    /// Time, s.
    pub t: f64,
    /// The pose.
    pub pose: Pose,
}

/// A landmark frame of a loaded scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkRecord {
    /// Time, s.
    pub t: f64,
    /// Observations.
    pub observations: Vec<Observation>,
}

/// A whole scenario in memory, records split by type (each in time order).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The header.
    pub header: Header,
    /// IMU samples.
    pub imu: Vec<ImuRecord>,
    /// Kinematics samples.
    pub kinematics: Vec<KinematicsRecord>,
    /// Odometry records.
    pub odometry: Vec<TimedPose>,
    /// Landmark frames.
    pub landmarks: Vec<LandmarkRecord>,
    /// Ground truth.
    pub truth: Vec<TimedPose>,
}

impl Scenario {
    /// An empty scenario with a header.
    pub fn new(header: Header) -> Self {
        Self {
            header,
            imu: Vec::new(),
            kinematics: Vec::new(),
            odometry: Vec::new(),
            landmarks: Vec::new(),
            truth: Vec::new(),
        }
    }

    /// Adds a record to its vector.
    pub fn push(&mut self, record: Record) {
        match record {
            Record::Imu { t, gyro, accel } => self.imu.push(ImuRecord { t, gyro, accel }),
            Record::Kinematics { t, feet } => self.kinematics.push(KinematicsRecord { t, feet }),
            Record::Odometry { t, pose } => self.odometry.push(TimedPose { t, pose }),
            Record::Landmarks { t, observations } => {
                self.landmarks.push(LandmarkRecord { t, observations })
            }
            Record::Truth { t, pose } => self.truth.push(TimedPose { t, pose }),
        }
    }

    /// Reads a whole scenario file; a large one (4 MiB and more) on two
    /// threads, with the same records and the same first error as
    /// [`Scenario::from_reader`] (`load.rs`).
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        load::load(path)
    }

    /// Reads a whole scenario from any buffered reader; `name` is used in errors.
    pub fn from_reader<R: std::io::BufRead>(
        reader: R,
        name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let mut r = ScenarioReader::new(reader, name)?;
        let mut s = Scenario::new(r.header().clone());
        while let Some(rec) = r.next_record()? {
            s.push(rec);
        }
        Ok(s)
    }

    /// Duration covered by the records, s (last time minus 0).
    pub fn duration(&self) -> f64 {
        let last = |v: Option<f64>| v.unwrap_or(0.0);
        last(self.imu.last().map(|r| r.t))
            .max(last(self.kinematics.last().map(|r| r.t)))
            .max(last(self.odometry.last().map(|r| r.t)))
            .max(last(self.landmarks.last().map(|r| r.t)))
            .max(last(self.truth.last().map(|r| r.t)))
    }

    /// All records merged back into one time-ordered stream (stable: for
    /// equal times, imu, kinematics, odometry, landmarks, truth).
    pub fn records(&self) -> Vec<Record> {
        let mut out = Vec::with_capacity(
            self.imu.len()
                + self.kinematics.len()
                + self.odometry.len()
                + self.landmarks.len()
                + self.truth.len(),
        );
        out.extend(self.imu.iter().map(|r| Record::Imu {
            t: r.t,
            gyro: r.gyro,
            accel: r.accel,
        }));
        out.extend(self.kinematics.iter().map(|r| Record::Kinematics {
            t: r.t,
            feet: r.feet.clone(),
        }));
        out.extend(self.odometry.iter().map(|r| Record::Odometry {
            t: r.t,
            pose: r.pose,
        }));
        out.extend(self.landmarks.iter().map(|r| Record::Landmarks {
            t: r.t,
            observations: r.observations.clone(),
        }));
        out.extend(self.truth.iter().map(|r| Record::Truth {
            t: r.t,
            pose: r.pose,
        }));
        // stable sort keeps the type order above for equal times
        out.sort_by(|a, b| a.t().total_cmp(&b.t()));
        out
    }

    /// Writes the scenario to a file.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let file = std::fs::File::create(path)?;
        let mut w = ScenarioWriter::new(
            std::io::BufWriter::with_capacity(1 << 20, file),
            &self.header,
        )?;
        for r in self.records() {
            w.write(&r)?;
        }
        w.finish()?;
        Ok(())
    }
}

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
pub mod messages;
mod poses;
mod reader;
mod strict;
mod writer;

pub use poses::{PoseRow, PosesError, read_poses, read_poses_str};
pub use reader::{ScenarioError, ScenarioReader};
pub use strict::json_kind;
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

impl Observation {
    /// Map landmark `l` as seen without error from `pose` (body frame), with
    /// no confidence: the exact detections of tests and benchmarks.
    pub fn seen_from(pose: &claploc_geometry::Pose, l: &rt_config::MapLandmark) -> Self {
        let b = pose.inverse_transform_point([l.x, l.y]);
        Self {
            label: l.label,
            x: b[0],
            y: b[1],
            confidence: None,
        }
    }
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
///
/// It also remembers the order in which its records came (the file's order
/// for a loaded scenario, the order of [`Scenario::push`] for one built in
/// code), so that [`Scenario::records`] and [`Scenario::save`] give records
/// of equal time in that order (the format: "Equal times are allowed; their
/// order is kept"). Two scenarios are equal when their records and that
/// order are.
#[derive(Debug, Clone)]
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
    /// The kind (`kind::*`) of every record pushed, in push order: the
    /// merge order of [`Scenario::records`] while it matches the vectors.
    order: Vec<u8>,
}

/// The record kinds of [`Scenario`]'s order, numbered as
/// [`Scenario::records`] orders equal-time records of vectors edited directly.
mod kind {
    pub const IMU: u8 = 0;
    pub const KINEMATICS: u8 = 1;
    pub const ODOMETRY: u8 = 2;
    pub const LANDMARKS: u8 = 3;
    pub const TRUTH: u8 = 4;
}

impl PartialEq for Scenario {
    fn eq(&self, other: &Self) -> bool {
        self.header == other.header
            && self.imu == other.imu
            && self.kinematics == other.kinematics
            && self.odometry == other.odometry
            && self.landmarks == other.landmarks
            && self.truth == other.truth
            && self.merge_order() == other.merge_order()
    }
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
            order: Vec::new(),
        }
    }

    /// Adds a record to its vector (and its place to the order of
    /// [`Scenario::records`]).
    pub fn push(&mut self, record: Record) {
        let k = match record {
            Record::Imu { t, gyro, accel } => {
                self.imu.push(ImuRecord { t, gyro, accel });
                kind::IMU
            }
            Record::Kinematics { t, feet } => {
                self.kinematics.push(KinematicsRecord { t, feet });
                kind::KINEMATICS
            }
            Record::Odometry { t, pose } => {
                self.odometry.push(TimedPose { t, pose });
                kind::ODOMETRY
            }
            Record::Landmarks { t, observations } => {
                self.landmarks.push(LandmarkRecord { t, observations });
                kind::LANDMARKS
            }
            Record::Truth { t, pose } => {
                self.truth.push(TimedPose { t, pose });
                kind::TRUTH
            }
        };
        self.order.push(k);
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

    /// Appends `other`'s records after this scenario's (the second part of
    /// a file read in two).
    pub(crate) fn append(&mut self, other: &mut Scenario) {
        self.imu.append(&mut other.imu);
        self.kinematics.append(&mut other.kinematics);
        self.odometry.append(&mut other.odometry);
        self.landmarks.append(&mut other.landmarks);
        self.truth.append(&mut other.truth);
        self.order.append(&mut other.order);
    }

    fn lens(&self) -> [usize; 5] {
        [
            self.imu.len(),
            self.kinematics.len(),
            self.odometry.len(),
            self.landmarks.len(),
            self.truth.len(),
        ]
    }

    fn time_of(&self, k: u8, i: usize) -> f64 {
        match k {
            kind::IMU => self.imu[i].t,
            kind::KINEMATICS => self.kinematics[i].t,
            kind::ODOMETRY => self.odometry[i].t,
            kind::LANDMARKS => self.landmarks[i].t,
            _ => self.truth[i].t,
        }
    }

    /// The kinds of [`Scenario::records`] in turn: the push order when it
    /// still describes the vectors (as many of each kind, times in order),
    /// otherwise (vectors edited directly) by time, equal times in `kind`
    /// order.
    fn merge_order(&self) -> std::borrow::Cow<'_, [u8]> {
        let lens = self.lens();
        let mut counts = [0usize; 5];
        for &k in &self.order {
            counts[usize::from(k)] += 1;
        }
        if counts == lens {
            let mut next = [0usize; 5];
            let mut last = f64::NEG_INFINITY;
            let in_order = self.order.iter().all(|&k| {
                let t = self.time_of(k, next[usize::from(k)]);
                next[usize::from(k)] += 1;
                let ok = t >= last;
                last = t;
                ok
            });
            if in_order {
                return std::borrow::Cow::Borrowed(&self.order);
            }
        }
        let mut next = [0usize; 5];
        let mut order = Vec::with_capacity(lens.iter().sum());
        loop {
            // the earliest next record; the lowest kind on a tie
            let mut best: Option<(u8, f64)> = None;
            for k in 0..5u8 {
                let i = next[usize::from(k)];
                if i < lens[usize::from(k)] {
                    let t = self.time_of(k, i);
                    if best.is_none_or(|(_, bt)| t < bt) {
                        best = Some((k, t));
                    }
                }
            }
            let Some((k, _)) = best else {
                break;
            };
            next[usize::from(k)] += 1;
            order.push(k);
        }
        std::borrow::Cow::Owned(order)
    }

    /// All records merged back into one time-ordered stream: in the order
    /// they came (a loaded file's order, or the order of [`Scenario::push`]),
    /// equal times included. After the vectors were edited directly: by
    /// time, equal times as imu, kinematics, odometry, landmarks, truth.
    pub fn records(&self) -> Vec<Record> {
        let order = self.merge_order();
        let mut out = Vec::with_capacity(order.len());
        let mut next = [0usize; 5];
        for &k in order.iter() {
            let i = next[usize::from(k)];
            next[usize::from(k)] += 1;
            out.push(match k {
                kind::IMU => {
                    let r = &self.imu[i];
                    Record::Imu {
                        t: r.t,
                        gyro: r.gyro,
                        accel: r.accel,
                    }
                }
                kind::KINEMATICS => {
                    let r = &self.kinematics[i];
                    Record::Kinematics {
                        t: r.t,
                        feet: r.feet.clone(),
                    }
                }
                kind::ODOMETRY => Record::Odometry {
                    t: self.odometry[i].t,
                    pose: self.odometry[i].pose,
                },
                kind::LANDMARKS => {
                    let r = &self.landmarks[i];
                    Record::Landmarks {
                        t: r.t,
                        observations: r.observations.clone(),
                    }
                }
                _ => Record::Truth {
                    t: self.truth[i].t,
                    pose: self.truth[i].pose,
                },
            });
        }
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

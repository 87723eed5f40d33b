//! Scenario <-> trace.
//!
//! A scenario becomes the messages a robot would publish: IMU, kinematics,
//! detections, plus odometry (`Odometry::planar`), truth and resets
//! (`claploc/reset`, only when the scenario has any), each stamped with its
//! time in ns, the trace timestamp being that stamp. The scenario
//! header line is the trace's metadata. Back, every message becomes its
//! record again.
//!
//! Exact both ways for what the messages can hold: times on the ns grid,
//! confidences that are f32 values (an absent confidence travels as 1.0,
//! which reads back as absent), at most `MAX_LANDMARKS` observations and
//! `MAX_FEET` feet. What does not fit is counted in [`ImportLoss`].

use crate::{Payload, ServiceEntry, Trace, TraceRecord, decode, encode};
use claploc_geometry::Pose;
use scenario::messages::{imu_message, kinematics_message, landmark_frame, pose2d, truth_message};
use scenario::{FootRecord, Observation, Record, Scenario, ScenarioWriter};
use shared_types::stamp::stamp_ns;
use shared_types::{
    ImuSample, Label, LandmarkFrame, LegKinematics, MAX_FEET, MAX_LANDMARKS, Odometry, Pose2d,
    ResetRequest, TruthPose, names, odometry_status,
};

/// What a scenario lost on its way into a trace (all zero: exact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ImportLoss {
    /// Record times not on the ns grid (rounded to the ns).
    pub rounded_times: usize,
    /// Confidences not representable as f32, or an explicit 1.0 (which
    /// reads back as absent).
    pub changed_confidences: usize,
    /// Observations beyond a frame's capacity.
    pub dropped_observations: usize,
    /// Feet beyond a message's capacity.
    pub dropped_feet: usize,
}

impl ImportLoss {
    /// Nothing lost.
    pub fn is_exact(&self) -> bool {
        *self == ImportLoss::default()
    }
}

/// Counts a record time that is not on the ns grid (its stamp, as
/// [`stamp_ns`] makes it, reads back as another time).
fn check_time(t: f64, loss: &mut ImportLoss) {
    if time_of(stamp_ns(t)) != t {
        loss.rounded_times += 1;
    }
}

/// Stamp ns as scenario seconds (correctly rounded division: a time with
/// at most 9 decimals reads back as the value it was parsed as).
fn time_of(ns: u64) -> f64 {
    shared_types::stamp::seconds(ns)
}

fn pose_of(p: &Pose2d) -> Pose {
    Pose {
        x: p.x,
        y: p.y,
        theta: p.theta,
    }
}

fn push<T: Payload>(t: &mut Trace, service: u16, m: &T) {
    t.records.push(TraceRecord {
        service,
        timestamp_ns: m.header().stamp_ns,
        payload: encode(m),
    });
}

/// The scenario as a trace (services imu, kinematics, detections,
/// odometry, truth, and reset when it has resets), and what did not fit.
pub fn from_scenario(s: &Scenario) -> Result<(Trace, ImportLoss), String> {
    let mut header_line = Vec::new();
    ScenarioWriter::new(&mut header_line, &s.header)
        .and_then(|w| w.finish())
        .map_err(|e| format!("scenario header: {e}"))?;
    let metadata =
        String::from_utf8(header_line).map_err(|_| "scenario header is not UTF-8".to_string())?;
    let mut t = Trace::new(
        metadata.trim_end().to_string(),
        vec![
            ServiceEntry::of::<ImuSample>(names::IMU),
            ServiceEntry::of::<LegKinematics>(names::KINEMATICS),
            ServiceEntry::of::<LandmarkFrame>(names::DETECTIONS),
            ServiceEntry::of::<Odometry>(names::ODOMETRY),
            ServiceEntry::of::<TruthPose>(names::TRUTH),
        ],
    );
    if !s.resets.is_empty() {
        t.services
            .push(ServiceEntry::of::<ResetRequest>(names::RESET));
    }
    let mut loss = ImportLoss::default();
    for r in s.records() {
        check_time(r.t(), &mut loss);
        match &r {
            Record::Imu {
                t: time,
                gyro,
                accel,
            } => push(&mut t, 0, &imu_message(*time, *gyro, *accel)),
            Record::Kinematics { t: time, feet } => {
                loss.dropped_feet += feet.len().saturating_sub(MAX_FEET);
                push(&mut t, 1, &kinematics_message(*time, feet));
            }
            Record::Landmarks {
                t: time,
                observations,
            } => {
                loss.dropped_observations += observations.len().saturating_sub(MAX_LANDMARKS);
                loss.changed_confidences += observations
                    .iter()
                    .take(MAX_LANDMARKS)
                    .filter_map(|o| o.confidence)
                    .filter(|&c| {
                        let f = c as f32;
                        f64::from(f) != c || f == 1.0
                    })
                    .count();
                push(&mut t, 2, &landmark_frame(*time, observations));
            }
            Record::Odometry { t: time, pose } => {
                let mut m = Odometry::default();
                m.header.stamp_ns = stamp_ns(*time);
                m.planar = pose2d(pose);
                m.status = odometry_status::VALID;
                push(&mut t, 3, &m);
            }
            Record::Truth { t: time, pose } => push(&mut t, 4, &truth_message(*time, pose)),
            Record::Reset { t: time, request } => {
                let mut m = *request;
                m.header = shared_types::Header::default();
                m.header.stamp_ns = stamp_ns(*time);
                push(&mut t, 5, &m);
            }
        }
    }
    Ok((t, loss))
}

/// The trace's sensor messages (and odometry and truth where recorded) as
/// a scenario. The header is the trace's metadata when it holds one (an
/// imported trace), else `fallback` (a recorded trace does not know its
/// field). Records come out ordered by stamp per type.
pub fn to_scenario(trace: &Trace, fallback: Option<scenario::Header>) -> Result<Scenario, String> {
    let header = if trace.metadata.trim().is_empty() {
        fallback.ok_or("the trace holds no scenario header; name the field")?
    } else {
        Scenario::from_reader(trace.metadata.as_bytes(), "trace metadata")
            .map_err(|e| e.to_string())?
            .header
    };
    let mut s = Scenario::new(header);
    let mut records = Vec::new();
    for (i, r) in trace.records.iter().enumerate() {
        let Some(entry) = trace.services.get(r.service as usize) else {
            return Err(format!(
                "record {i}: service index {} out of range",
                r.service
            ));
        };
        let ctx = |e: String| format!("record {i}: {e}");
        let rec = match entry.name.as_str() {
            names::IMU => {
                let m: ImuSample = decode(entry, &r.payload).map_err(ctx)?;
                Record::Imu {
                    t: time_of(m.header.stamp_ns),
                    gyro: m.gyro,
                    accel: m.accel,
                }
            }
            names::KINEMATICS => {
                let m: LegKinematics = decode(entry, &r.payload).map_err(ctx)?;
                Record::Kinematics {
                    t: time_of(m.header.stamp_ns),
                    feet: m
                        .feet()
                        .iter()
                        .map(|f| FootRecord {
                            id: f.id,
                            contact: f.contact == 1,
                            pos: f.pos,
                            cov: (f.has_cov == 1).then_some(f.cov),
                        })
                        .collect(),
                }
            }
            names::DETECTIONS => {
                let m: LandmarkFrame = decode(entry, &r.payload).map_err(ctx)?;
                let mut observations = Vec::with_capacity(m.landmarks().len());
                for l in m.landmarks() {
                    let label = Label::from_code(l.label)
                        .ok_or_else(|| ctx(format!("landmark label code {}", l.label)))?;
                    observations.push(Observation {
                        label,
                        x: l.x,
                        y: l.y,
                        confidence: (l.confidence != 1.0).then_some(f64::from(l.confidence)),
                    });
                }
                Record::Landmarks {
                    t: time_of(m.header.stamp_ns),
                    observations,
                }
            }
            names::ODOMETRY => {
                let m: Odometry = decode(entry, &r.payload).map_err(ctx)?;
                Record::Odometry {
                    t: time_of(m.header.stamp_ns),
                    pose: pose_of(&m.planar),
                }
            }
            names::TRUTH => {
                let m: TruthPose = decode(entry, &r.payload).map_err(ctx)?;
                Record::Truth {
                    t: time_of(m.header.stamp_ns),
                    pose: pose_of(&m.pose),
                }
            }
            names::RESET => {
                let mut m: ResetRequest = decode(entry, &r.payload).map_err(ctx)?;
                let t = time_of(m.header.stamp_ns);
                m.header = shared_types::Header::default();
                Record::Reset { t, request: m }
            }
            _ => continue,
        };
        records.push(rec);
    }
    // stable: per type, the recorded order among equal stamps stays
    records.sort_by(|a, b| a.t().total_cmp(&b.t()));
    for r in records {
        s.push(r);
    }
    Ok(s)
}

//! Odometry sources and the dead-reckoning method.

use crate::{Localizer, PoseOutput, Row, Runner};
use claploc_geometry::Pose;
use claploc_inekf::{ImuHold, Inekf, offline::run_scenario};
use rt_config::InekfConfig;
use scenario::{Observation, Scenario, TimedPose};
use shared_types::pose_status;
use std::fmt;
use std::io;
use std::sync::mpsc::sync_channel;

/// One odometry sample of an offline run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometrySample {
    /// Time, s.
    pub t: f64,
    /// Planar pose in the odometry frame (only increments are meaningful).
    pub pose: Pose,
    /// The source sees the robot down (InEKF tilt beyond `inekf.fall_tilt`).
    pub fallen: bool,
    /// Orientation of the body in the odometry frame, unit quaternion
    /// `(w, x, y, z)`: the InEKF's; [`UPRIGHT`] from odometry records,
    /// which have none.
    pub orientation: [f64; 4],
}

/// The orientation of a source without attitude: upright, yaw 0.
pub const UPRIGHT: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// Where the odometry of an offline run comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryChoice {
    /// The InEKF over the scenario's imu and kinematics records.
    Inekf,
    /// The scenario's odometry records.
    Records,
    /// The InEKF when the scenario has imu and kinematics records, the
    /// odometry records otherwise.
    Auto,
}

/// The odometry source actually used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometrySource {
    /// The InEKF.
    Inekf,
    /// The scenario's odometry records.
    Records,
}

/// The source `choice` stands for on `scenario`, or why there is none.
pub fn choose_source(
    scenario: &Scenario,
    choice: OdometryChoice,
) -> Result<OdometrySource, String> {
    let has_raw = !scenario.imu.is_empty() && !scenario.kinematics.is_empty();
    let source = match choice {
        OdometryChoice::Records => OdometrySource::Records,
        OdometryChoice::Inekf => {
            if !has_raw {
                return Err(
                    "--odometry inekf: the scenario has no imu and kinematics records".into(),
                );
            }
            OdometrySource::Inekf
        }
        OdometryChoice::Auto if has_raw => OdometrySource::Inekf,
        OdometryChoice::Auto => OdometrySource::Records,
    };
    if source == OdometrySource::Records && scenario.odometry.is_empty() {
        return Err(
            "the scenario has no odometry records (and no imu + kinematics for the InEKF)".into(),
        );
    }
    Ok(source)
}

fn record_sample(r: &TimedPose) -> OdometrySample {
    OdometrySample {
        t: r.t,
        pose: r.pose,
        fallen: false,
        orientation: UPRIGHT,
    }
}

/// The InEKF's sample after the IMU record at `t`: planar pose (x, y, yaw in
/// its own frame) and fall flag.
fn inekf_sample(t: f64, filter: &Inekf) -> OdometrySample {
    OdometrySample {
        t,
        pose: filter.odometry().planar,
        fallen: filter.fallen(),
        orientation: filter.odometry().orientation,
    }
}

/// The odometry stream of a scenario for the given choice: the InEKF's
/// planar pose (x, y, yaw in its own frame) and fall flag after every IMU
/// record, or the odometry records.
pub fn odometry_stream(
    scenario: &Scenario,
    choice: OdometryChoice,
    inekf: &InekfConfig,
) -> Result<(OdometrySource, Vec<OdometrySample>), String> {
    let source = choose_source(scenario, choice)?;
    match source {
        OdometrySource::Records => Ok((
            source,
            scenario.odometry.iter().map(record_sample).collect(),
        )),
        OdometrySource::Inekf => {
            let mut out = Vec::with_capacity(scenario.imu.len());
            run_scenario(scenario, inekf, ImuHold::Previous, None, |t, f| {
                out.push(inekf_sample(t, f));
            })
            .map_err(|e| e.to_string())?;
            Ok((source, out))
        }
    }
}

/// Why [`run_scenario_with`] stopped.
#[derive(Debug)]
pub enum RunError {
    /// The odometry source cannot run on this scenario and config.
    Odometry(String),
    /// `on_row` failed (writing the output).
    Output(io::Error),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Odometry(m) => f.write_str(m),
            RunError::Output(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

/// Odometry samples handed from the InEKF thread to the localizer per message.
const CHUNK: usize = 4096;
/// Chunks in flight between the two threads.
const CHUNKS_IN_FLIGHT: usize = 4;

/// [`odometry_stream`] and [`run`] in one: the same rows, in the same
/// order, without the whole odometry stream in memory. With the InEKF as the
/// source, the filter runs on a second thread and hands its samples over in
/// chunks through a bounded queue while the localizer works on the earlier
/// ones; the rows do not depend on the schedule (one producer, one
/// consumer, order kept). Rows come at least at `output_hz`
/// (`localize.output_hz`, see [`Runner`]). Returns the source used.
pub fn run_scenario_with(
    scenario: &Scenario,
    choice: OdometryChoice,
    inekf: &InekfConfig,
    output_hz: f64,
    localizer: &mut dyn Localizer,
    mut on_row: impl FnMut(&Row) -> io::Result<()>,
    mut progress: impl FnMut(f64),
) -> Result<OdometrySource, RunError> {
    let source = choose_source(scenario, choice).map_err(RunError::Odometry)?;
    match source {
        OdometrySource::Records => {
            let mut runner = Runner::new(&scenario.landmarks, scenario.odometry.len(), output_hz)
                .with_resets(&scenario.resets);
            for r in &scenario.odometry {
                runner
                    .sample(localizer, &record_sample(r), &mut on_row)
                    .map_err(RunError::Output)?;
                runner.progress(&mut progress);
            }
        }
        OdometrySource::Inekf => {
            // one callback per IMU record (claploc_inekf::offline::run_scenario)
            let mut runner = Runner::new(&scenario.landmarks, scenario.imu.len(), output_hz)
                .with_resets(&scenario.resets);
            let (full_tx, full_rx) = sync_channel::<Vec<OdometrySample>>(CHUNKS_IN_FLIGHT);
            let (empty_tx, empty_rx) = sync_channel::<Vec<OdometrySample>>(CHUNKS_IN_FLIGHT + 2);
            std::thread::scope(|scope| {
                let filter = scope.spawn(move || {
                    let mut chunk = Vec::with_capacity(CHUNK);
                    let summary = run_scenario(scenario, inekf, ImuHold::Previous, None, |t, f| {
                        chunk.push(inekf_sample(t, f));
                        if chunk.len() == CHUNK {
                            let next = empty_rx
                                .try_recv()
                                .unwrap_or_else(|_| Vec::with_capacity(CHUNK));
                            // a consumer gone after an output error: the filter runs out unheard
                            let _ = full_tx.send(std::mem::replace(&mut chunk, next));
                        }
                    });
                    if !chunk.is_empty() {
                        let _ = full_tx.send(chunk);
                    }
                    summary
                });
                let mut written = Ok(());
                'chunks: for mut chunk in full_rx.iter() {
                    for od in &chunk {
                        if let Err(e) = runner.sample(localizer, od, &mut on_row) {
                            written = Err(RunError::Output(e));
                            break 'chunks;
                        }
                        runner.progress(&mut progress);
                    }
                    chunk.clear();
                    let _ = empty_tx.try_send(chunk);
                }
                // unblocks the filter thread if the loop stopped early
                drop(full_rx);
                match filter.join() {
                    Ok(Ok(_)) => written,
                    Ok(Err(e)) => Err(RunError::Odometry(e.to_string())),
                    Err(_) => Err(RunError::Odometry("the InEKF thread panicked".into())),
                }
            })?;
        }
    }
    progress(1.0);
    Ok(source)
}

/// The `odometry` method: dead reckoning from the header's initial pose.
///
/// Without an initial pose there is nothing to anchor the odometry frame in
/// the field frame: the output starts at the origin and says `not_localized`.
pub struct DeadReckoning {
    anchor: Option<Pose>,
    start: Option<Pose>,
    pose: Pose,
    status: u32,
}

impl DeadReckoning {
    /// Dead reckoning from `initial` (field frame) when known.
    pub fn new(initial: Option<Pose>) -> Self {
        Self {
            anchor: initial,
            start: None,
            pose: initial.unwrap_or(Pose::IDENTITY),
            status: if initial.is_some() {
                pose_status::LOCALIZED | pose_status::ODOMETRY_ONLY
            } else {
                pose_status::NOT_LOCALIZED | pose_status::ODOMETRY_ONLY
            },
        }
    }
}

impl Localizer for DeadReckoning {
    fn odometry(&mut self, _t: f64, odometry: &Pose) {
        let start = *self.start.get_or_insert(*odometry);
        let anchor = self.anchor.unwrap_or(Pose::IDENTITY);
        self.pose = anchor.compose(&start.between(odometry));
    }

    fn landmarks(&mut self, _t: f64, _observations: &[Observation]) {}

    fn output(&self) -> PoseOutput {
        PoseOutput {
            pose: self.pose,
            status: self.status,
            ..PoseOutput::default()
        }
    }
}

//! `claploc trace replay --lockstep`: a trace played into services that run
//! with `runtime.lockstep = true`, one input at a time. After each input
//! the replayer waits until every service has read everything published
//! to it ([`Progress`] reports on `claploc/progress`), so each service sees
//! its inputs in the same order as the nodes of the offline run
//! (`claploc localize`), whatever the scheduling of the processes.
//!
//! The inputs go out in stamp order, and at one stamp a reset first, then
//! kinematics, then the IMU sample, then the landmark frame: the order of
//! the offline run, where a reset comes before the records of its time, a
//! kinematics record corrects the state at the IMU sample of its time and
//! a frame at a sample's time comes after that sample. With
//! `--fused FILE`, the newest fused pose after each IMU sample (and every
//! frame at its stamp) is written in `claploc localize --fused`'s format.

use super::Replayer;
use crate::error::CliError;
use claploc_offline::FusedWriter;
use claploc_runtime::{Runtime, Subscriber, shutdown, topics};
use rt_config::RuntimeConfig;
use shared_types::{FusedPose, MAX_COUNTED, Progress, names};
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};

/// How long the services may take to answer one input, or to report at
/// all, before the replay gives up.
const STEP_TIMEOUT: Duration = Duration::from_secs(10);

/// What the replayer knows of the services' progress.
struct Ledger {
    progress: Subscriber<Progress>,
    poses: Subscriber<FusedPose>,
    /// The newest report of each of [`RuntimeConfig::SERVICE_NAMES`].
    latest: [Option<Progress>; 5],
    /// The newest fused pose read, and how many were read.
    pose: FusedPose,
    poses_read: u64,
}

impl Ledger {
    fn read(&mut self) -> Result<(), String> {
        let latest = &mut self.latest;
        self.progress
            .drain(|p| {
                if let Some(i) = RuntimeConfig::SERVICE_NAMES
                    .iter()
                    .position(|n| *n == p.service_name())
                {
                    latest[i] = Some(*p);
                }
            })
            .map_err(|e| e.to_string())?;
        let (pose, n) = (&mut self.pose, &mut self.poses_read);
        self.poses
            .drain(|p| {
                *pose = *p;
                *n += 1;
            })
            .map_err(|e| e.to_string())?;
        Ok(())
    }

    /// `None` when every message published (by the services and by the
    /// replayer, `sent`) has been read by every service that reads its
    /// topic, and every fused pose by the replayer; else what is missing.
    fn missing(&self, sent: &[u64; MAX_COUNTED]) -> Option<String> {
        let mut total = *sent;
        for p in self.latest.iter() {
            let Some(p) = p else {
                let absent: Vec<&str> = RuntimeConfig::SERVICE_NAMES
                    .iter()
                    .zip(&self.latest)
                    .filter(|(_, p)| p.is_none())
                    .map(|(n, _)| *n)
                    .collect();
                return Some(format!(
                    "no progress report from {} (are the services running with runtime.lockstep = true?)",
                    absent.join(", ")
                ));
            };
            for (t, n) in total.iter_mut().zip(p.published) {
                *t += n;
            }
        }
        for p in self.latest.iter().flatten() {
            for (i, name) in names::COUNTED.iter().enumerate() {
                if p.reads & (1 << i) != 0 && p.received[i] > total[i] {
                    return Some(format!(
                        "{} has read {} messages on {name}, more than the {} this replay and the services sent (restart the services before a lockstep replay: their counts start with them)",
                        p.service_name(),
                        p.received[i],
                        total[i]
                    ));
                }
                if p.reads & (1 << i) != 0 && p.received[i] != total[i] {
                    return Some(format!(
                        "{} has read {} of the {} messages on {name}",
                        p.service_name(),
                        p.received[i],
                        total[i]
                    ));
                }
            }
        }
        let pose = names::counted_index(names::POSE).unwrap_or(0);
        (self.poses_read != total[pose]).then(|| {
            format!(
                "the replayer has read {} of the {} fused poses",
                self.poses_read, total[pose]
            )
        })
    }

    /// Waits until nothing is missing ([`Ledger::missing`]).
    fn settle(&mut self, sent: &[u64; MAX_COUNTED], after: &str) -> Result<(), String> {
        let start = Instant::now();
        loop {
            self.read()?;
            let Some(missing) = self.missing(sent) else {
                return Ok(());
            };
            if shutdown::requested().is_some() {
                return Err(format!("stopped {after}"));
            }
            if start.elapsed() > STEP_TIMEOUT {
                return Err(format!(
                    "lockstep: {after}, nothing moved for {} s: {missing}",
                    STEP_TIMEOUT.as_secs()
                ));
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }
}

/// Plays `replayer`'s trace in lockstep; writes the fused poses to `fused`.
/// Returns the number of inputs sent.
pub(super) fn play(
    rt: &Runtime,
    replayer: &Replayer,
    fused: Option<&Path>,
) -> Result<u64, CliError> {
    let e = |e: claploc_runtime::RuntimeError| e.to_string();
    let mut ledger = Ledger {
        progress: rt.subscriber(&topics::PROGRESS).map_err(e)?,
        poses: rt.subscriber(&topics::POSE).map_err(e)?,
        latest: [None; 5],
        pose: FusedPose::default(),
        poses_read: 0,
    };
    let mut writer = match fused {
        Some(path) => Some(
            std::fs::File::create(path)
                .map(BufWriter::new)
                .and_then(FusedWriter::new)
                .map_err(|e| format!("{}: {e}", path.display()))?,
        ),
        None => None,
    };
    let write_error = |e: std::io::Error| match fused {
        Some(path) => format!("{}: {e}", path.display()),
        None => e.to_string(),
    };
    let mut sent = [0u64; MAX_COUNTED];
    // every service reports once it runs (and every second after)
    ledger.settle(&sent, "before the first input")?;
    if let Some(topic) = replayer.place(0)? {
        sent[topic] += 1;
        ledger.settle(&sent, "after the start placement (SET_POSE)")?;
    }
    let plan = replayer.lockstep_plan();
    // the IMU stamp whose row is still to be written
    let mut row_due: Option<u64> = None;
    for (n, &(stamp, _, i)) in plan.iter().enumerate() {
        if let Some(due) = row_due
            && stamp > due
        {
            if let Some(w) = writer.as_mut() {
                w.write(&ledger.pose).map_err(write_error)?;
            }
            row_due = None;
        }
        let topic = replayer.send_record(i)?;
        sent[topic] += 1;
        if names::COUNTED[topic] == names::IMU {
            row_due = Some(stamp);
        }
        ledger.settle(
            &sent,
            &format!(
                "after input {} of {} ({}, stamp {stamp} ns)",
                n + 1,
                plan.len(),
                names::COUNTED[topic]
            ),
        )?;
    }
    if let Some(w) = writer.as_mut()
        && row_due.is_some()
    {
        w.write(&ledger.pose).map_err(write_error)?;
    }
    if let Some(w) = writer {
        w.finish().map_err(write_error)?;
    }
    Ok(plan.len() as u64)
}

//! The filter over a whole scenario: the offline odometry source and the
//! `claploc inekf` state log.

use crate::filter::{FootMeasurement, ImuHold, Inekf};
use crate::reject::RejectCounters;
use claploc_geometry::Pose;
use rt_config::{ConfigError, InekfConfig, Valid};
use scenario::{Scenario, TimedPose};

/// A record's time as its message's stamp gives it back (the same `f64`
/// for a time with at most nine decimals).
fn message_time(t: f64) -> f64 {
    shared_types::stamp::seconds(shared_types::stamp::stamp_ns(t))
}

/// What a run over a scenario did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSummary {
    /// IMU records seen (one callback each).
    pub imu_records: usize,
    /// Kinematics records seen.
    pub kinematics_records: usize,
    /// Rejections by reason.
    pub rejected: RejectCounters,
}

/// Runs the filter over a scenario's imu and kinematics records in time
/// order, starting at `initial` (level, at rest; the identity when `None`),
/// and calls `on_imu(t, filter)` after each IMU record.
///
/// Order: for each IMU record at `t_k`, the sample is fed first (propagating
/// the state to `t_k`), then every kinematics record with time `<= t_k` not
/// yet fed (kinematics stamped with an IMU sample correct the state at that
/// sample's time), then `on_imu` sees the state. Kinematics after the last IMU
/// sample are fed at the end. Rejected inputs are counted in the summary,
/// never fatal.
pub fn run_scenario(
    s: &Scenario,
    cfg: &InekfConfig,
    hold: ImuHold,
    initial: Option<&Pose>,
    mut on_imu: impl FnMut(f64, &Inekf),
) -> Result<RunSummary, ConfigError> {
    let mut filter = Inekf::new(&Valid::new(cfg.clone())?, hold);
    if let Some(pose) = initial {
        filter.reset(pose);
    }
    let mut feet = [FootMeasurement::default(); shared_types::MAX_FEET];
    let mut next_kin = 0;
    let mut feed_kinematics = |filter: &mut Inekf, upto: f64, next: &mut usize| {
        while let Some(k) = s.kinematics.get(*next) {
            if k.t > upto {
                break;
            }
            // The reader caps a record at MAX_FEET feet; a longer hand-built
            // record is passed whole so the filter rejects and counts it.
            if k.feet.len() <= feet.len() {
                for (dst, src) in feet.iter_mut().zip(&k.feet) {
                    *dst = FootMeasurement::from_record(src);
                }
                let _ = filter.kinematics(message_time(k.t), &feet[..k.feet.len()]);
            } else {
                let all: Vec<FootMeasurement> =
                    k.feet.iter().map(FootMeasurement::from_record).collect();
                let _ = filter.kinematics(message_time(k.t), &all);
            }
            *next += 1;
        }
    };
    for imu in &s.imu {
        // Rejections are counted by the filter; the run goes on. The time
        // as the record's message carries it (ns), as the process reads it.
        let _ = filter.imu(message_time(imu.t), imu.gyro, imu.accel);
        feed_kinematics(&mut filter, imu.t, &mut next_kin);
        on_imu(imu.t, &filter);
    }
    feed_kinematics(&mut filter, f64::INFINITY, &mut next_kin);
    Ok(RunSummary {
        imu_records: s.imu.len(),
        kinematics_records: s.kinematics.len(),
        rejected: *filter.counters(),
    })
}

/// The planar odometry of the filter over a scenario: `(x, y, yaw)` of the
/// filter's pose in its own frame (starting at the identity), one per IMU
/// record. The source `claploc localize --odometry inekf` uses.
pub fn odometry_from_scenario(s: &Scenario, cfg: &InekfConfig) -> Result<Vec<TimedPose>, String> {
    if s.imu.is_empty() {
        return Err("the scenario has no imu records for the InEKF".into());
    }
    let mut out = Vec::with_capacity(s.imu.len());
    run_scenario(s, cfg, ImuHold::Previous, None, |t, f| {
        let o = f.odometry();
        out.push(TimedPose { t, pose: o.planar });
    })
    .map_err(|e| e.to_string())?;
    Ok(out)
}

//! In: the checks every sensor message passes, and the IMU and kinematics
//! samples the intake accepts.

use super::*;
use crate::Reason;
use crate::msgs::{Header, Imu, Phase, Point, Time};
use scenario::FootRecord;
use shared_types::stamp::seconds;
use shared_types::{ImuSample, LegKinematics};

/// The checks every sensor message (detections, IMU) passes before its
/// content is read: its `frame`, a valid stamp, not stale. Returns the
/// services' stamp.
pub fn check_header(
    h: &Header,
    clock: &Clock,
    frame: &str,
    now_ros_ns: i64,
    max_age_ns: i64,
) -> Result<u64, (Reason, String)> {
    if h.frame_id != frame {
        return Err((
            Reason::WrongFrame,
            format!("frame {:?}, not {frame:?}", h.frame_id),
        ));
    }
    let stamp = check_stamp(h.stamp, clock)?;
    check_age(h.stamp, now_ros_ns, max_age_ns)?;
    Ok(stamp)
}

/// A ROS stamp as the services' stamp, or `BadStamp`.
pub fn check_stamp(t: Time, clock: &Clock) -> Result<u64, (Reason, String)> {
    clock.to_stamp(t).ok_or_else(|| {
        (
            Reason::BadStamp,
            format!(
                "stamp {}.{:09} is not a time of the services' clock",
                t.sec, t.nanosec
            ),
        )
    })
}

/// `Stale` when the ROS stamp `t` is more than `max_age_ns` before now.
pub fn check_age(t: Time, now_ros_ns: i64, max_age_ns: i64) -> Result<(), (Reason, String)> {
    let age = now_ros_ns - t.to_nanos().unwrap_or(0);
    if age > max_age_ns {
        return Err((
            Reason::Stale,
            format!("stamp {:.3} s old", age as f64 * 1e-9),
        ));
    }
    Ok(())
}

/// The bridge's reason for a sample the intake's sample check refused.
fn sample_rejection(e: intake::udp::DecodeError) -> (Reason, String) {
    let reason = match e.reason {
        intake::Reason::NonFinite => Reason::NonFinite,
        _ => Reason::BadSample,
    };
    (reason, e.detail)
}

/// An `Imu` as claploc's IMU sample at the services' stamp: its header
/// checked as every sensor message's (frame `imu_frame`), its rate and
/// acceleration by the intake's IMU check (the one of every IMU input).
/// The orientation and the covariances are not used.
pub fn imu_sample(
    m: &Imu,
    clock: &Clock,
    imu_frame: &str,
    now_ros_ns: i64,
    max_age_ns: i64,
) -> Result<ImuSample, (Reason, String)> {
    let stamp = check_header(&m.header, clock, imu_frame, now_ros_ns, max_age_ns)?;
    let v = |p: &Point| [p.x, p.y, p.z];
    let mut s = intake::udp::imu_sample(
        seconds(stamp),
        v(&m.angular_velocity),
        v(&m.linear_acceleration),
    )
    .map_err(sample_rejection)?;
    // exact, not through seconds
    s.header.stamp_ns = stamp;
    Ok(s)
}

/// The feet in contact for a support phase: (left, right).
pub fn phase_contacts(m: &Phase) -> Result<(bool, bool), (Reason, String)> {
    match m.phase {
        Phase::LEFT_STANCE => Ok((true, false)),
        Phase::RIGHT_STANCE => Ok((false, true)),
        Phase::DOUBLE_STANCE => Ok((true, true)),
        p => Err((
            Reason::BadPhase,
            format!("phase {p}, not LEFT_STANCE (0), RIGHT_STANCE (1) or DOUBLE_STANCE (2)"),
        )),
    }
}

/// The kinematics of both soles (positions in the IMU frame, m) at the
/// services' `stamp_ns`, through the intake's kinematics check: the left
/// sole foot id 0, the right 1, contact from the support phase.
pub fn kinematics_sample(
    stamp_ns: u64,
    soles: [[f64; 3]; 2],
    contacts: (bool, bool),
) -> Result<LegKinematics, (Reason, String)> {
    let feet = [
        FootRecord {
            id: 0,
            contact: contacts.0,
            pos: soles[0],
            cov: None,
        },
        FootRecord {
            id: 1,
            contact: contacts.1,
            pos: soles[1],
            cov: None,
        },
    ];
    let mut k =
        intake::udp::kinematics_sample(seconds(stamp_ns), &feet).map_err(sample_rejection)?;
    k.header.stamp_ns = stamp_ns;
    Ok(k)
}

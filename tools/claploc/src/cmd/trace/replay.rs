//! `claploc trace replay` and the [`Replayer`]: a trace's sensor messages
//! published into the live services with the recorded timing.

use super::ReplayArgs;
use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::{Message, Publisher, Runtime, RuntimeError, Subscriber, shutdown, topics};
use claploc_trace::{Payload, ServiceEntry, Trace, decode, restamp};
use shared_types::{
    FusedPose, ImuSample, LandmarkFrame, LegKinematics, Pose2d, ResetRequest, Stamped, TruthPose,
    names, pose_status,
};
use std::time::{Duration, Instant};

/// One replayed service: a sensor's, or the resets (published on
/// [`Replayer::resets`]).
enum Out {
    Imu(Publisher<ImuSample>),
    Kinematics(Publisher<LegKinematics>),
    Detections(Publisher<LandmarkFrame>),
    Reset,
}

fn check_layout<T: Payload>(entry: &ServiceEntry) -> Result<(), String> {
    if entry.carries::<T>() {
        return Ok(());
    }
    let l = shared_types::layout_of::<T>();
    Err(format!(
        "refusing to replay {}: the trace's messages are {} ({} bytes, align {}), the live service carries {} ({} bytes, align {})",
        entry.name, entry.type_name, entry.size, entry.align, l.type_name, l.size, l.align
    ))
}

fn send<T: Message + Payload>(
    p: &Publisher<T>,
    entry: &ServiceEntry,
    bytes: &[u8],
    loop_index: u64,
    period_ns: u64,
) -> Result<(), String> {
    let mut m: T = decode(entry, bytes)?;
    restamp(Stamped::header_mut(&mut m), loop_index, period_ns);
    p.publish(&m).map(|_| ()).map_err(|e| e.to_string())
}

fn stamp_of(entry: &ServiceEntry, bytes: &[u8]) -> Option<u64> {
    // every message starts with its header; stamp_ns is its second u64
    (entry.size >= 16 && bytes.len() >= 16).then(|| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&bytes[8..16]);
        u64::from_ne_bytes(a)
    })
}

pub(super) fn replay(a: ReplayArgs) -> Result<(), CliError> {
    let speed = match a.speed.as_str() {
        "max" => None,
        s => match s.parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 && x <= 1000.0 => Some(x),
            _ => {
                return Err(CliError::Usage(format!(
                    "--speed must be a factor in (0, 1000] or `max` (got {s:?})"
                )));
            }
        },
    };
    if a.loops == 0 {
        return Err("--loop must be at least 1".into());
    }
    let trace = super::load(&a.file, "claploc trace replay")?;
    let prefix = a.stack.load()?.runtime.prefix;
    attach::require_running("claploc trace replay", &prefix, "")?;
    shutdown::install().map_err(|e| e.to_string())?;
    let rt = Runtime::with_prefix("trace-replay", &prefix).map_err(|e| e.to_string())?;
    let replayer = Replayer::new(&rt, trace, &a.file.display().to_string(), !a.no_set_pose)?;
    match replayer.start_pose() {
        Some((from, p)) => println!(
            "each loop starts with SET_POSE ({:.3}, {:.3}, {:.1} deg), the trace's first {from}",
            p.x,
            p.y,
            p.theta.to_degrees()
        ),
        None if !a.no_set_pose => {
            println!("the trace has no fused pose or truth: loops start without SET_POSE")
        }
        None => {}
    }
    let start = Instant::now();
    if a.lockstep {
        if a.loops != 1 {
            return Err(CliError::Usage(
                "--lockstep plays the trace once (--loop 1)".into(),
            ));
        }
        let sent = super::lockstep::play(&rt, &replayer, a.fused.as_deref())?;
        println!(
            "replayed {sent} messages in lockstep in {:.1} s",
            start.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    let mut sent = 0u64;
    let mut failed = 0u64;
    for k in 0..a.loops {
        let (s, f, stopped) = replayer.play(k, speed, start, &mut || true);
        sent += s;
        failed += f;
        if stopped {
            break;
        }
    }
    println!(
        "replayed {sent} messages ({} loops requested) in {:.1} s{}",
        a.loops,
        start.elapsed().as_secs_f64(),
        if failed > 0 {
            format!(", {failed} failed")
        } else {
            String::new()
        }
    );
    if failed > 0 {
        return Err(CliError::failed(format!(
            "{failed} messages could not be published"
        )));
    }
    Ok(())
}

/// A replay later than this behind its schedule (wall time at speed 1,
/// divided by the speed above it) shifts the schedule instead of catching
/// up: the catch-up burst stays within 10 samples of a 500 Hz stream, far
/// inside the readers' 64-sample buffers.
pub(crate) const MAX_LATE: Duration = Duration::from_millis(20);

/// Plays a trace's sensor records (imu, kinematics, detections) and its
/// resets (referee placements, penalty returns, falls reported) into the
/// live services, loop after loop. Each loop can begin with a `SET_POSE`
/// reset to the trace's start pose (its first localized fused pose, else
/// its first truth): the services then begin every loop from the same
/// pose, which is what makes loops comparable (the robot "is placed" at
/// the start again, as the referee does; the trace's end and start are
/// generally not the same place).
pub(crate) struct Replayer {
    trace: Trace,
    outs: Vec<Option<Out>>,
    plan: Vec<usize>,
    /// Where the trace starts (what it came from, the pose, its stamp).
    placement: Option<(&'static str, Pose2d, u64)>,
    /// The publisher of the loop-start placements and the trace's resets.
    resets: Option<Publisher<ResetRequest>>,
    /// Fusion's pose stream, watched for its publisher: fusion opens its
    /// reset subscriber before it, so a reset sent after it is read.
    fusion_up: Option<Subscriber<FusedPose>>,
    /// `stamp_ns` shift per loop.
    pub stamp_period_ns: u64,
    /// Trace time per loop (timestamps), ns.
    pub wall_period_ns: u64,
    t0: u64,
    /// How far the schedule was shifted because the replay fell behind,
    /// and how often.
    slip: std::cell::Cell<(Duration, u64)>,
}

impl Replayer {
    /// Publishers for the trace's sensor services (layouts checked);
    /// `name` names the trace in errors; `set_pose`: place the robot at
    /// the trace's start pose at the start of each loop, when it has one.
    pub(crate) fn new(
        rt: &Runtime,
        trace: Trace,
        name: &str,
        set_pose: bool,
    ) -> Result<Self, String> {
        let e = |e: RuntimeError| e.to_string();
        let mut outs: Vec<Option<Out>> = Vec::with_capacity(trace.services.len());
        for s in &trace.services {
            outs.push(match s.name.as_str() {
                names::IMU => {
                    check_layout::<ImuSample>(s)?;
                    Some(Out::Imu(rt.publisher(&topics::IMU).map_err(e)?))
                }
                names::KINEMATICS => {
                    check_layout::<LegKinematics>(s)?;
                    Some(Out::Kinematics(
                        rt.publisher(&topics::KINEMATICS).map_err(e)?,
                    ))
                }
                names::DETECTIONS => {
                    check_layout::<LandmarkFrame>(s)?;
                    Some(Out::Detections(
                        rt.publisher(&topics::DETECTIONS).map_err(e)?,
                    ))
                }
                names::RESET => {
                    check_layout::<ResetRequest>(s)?;
                    Some(Out::Reset)
                }
                _ => None,
            });
        }
        let mut plan: Vec<usize> = (0..trace.records.len())
            .filter(|&i| outs[trace.records[i].service as usize].is_some())
            .collect();
        plan.sort_by_key(|&i| trace.records[i].timestamp_ns);
        // the time base is the sensors' (a reset may carry no stamp)
        let sensors: Vec<usize> = plan
            .iter()
            .copied()
            .filter(|&i| !matches!(outs[trace.records[i].service as usize], Some(Out::Reset)))
            .collect();
        if sensors.is_empty() {
            return Err(format!(
                "{name}: no imu, kinematics or detections records to replay"
            ));
        }
        let stamps: Vec<u64> = sensors
            .iter()
            .filter_map(|&i| {
                let r = &trace.records[i];
                stamp_of(&trace.services[r.service as usize], &r.payload)
            })
            .collect();
        let times: Vec<u64> = sensors
            .iter()
            .map(|&i| trace.records[i].timestamp_ns)
            .collect();
        let first_stamp = stamps.iter().min().copied().unwrap_or(0);
        let placement = start_pose(&trace, first_stamp).filter(|_| set_pose);
        let any_reset = outs.iter().any(|o| matches!(o, Some(Out::Reset)));
        let resets = match placement.is_some() || any_reset {
            true => Some(rt.publisher(&topics::RESET).map_err(e)?),
            false => None,
        };
        let fusion_up = match &resets {
            Some(_) => Some(rt.subscriber(&topics::POSE).map_err(e)?),
            None => None,
        };
        Ok(Self {
            fusion_up,
            stamp_period_ns: claploc_trace::loop_period_ns(&stamps),
            wall_period_ns: claploc_trace::loop_period_ns(&times),
            t0: times[0],
            slip: std::cell::Cell::new((Duration::ZERO, 0)),
            trace,
            outs,
            plan,
            placement,
            resets,
        })
    }

    /// How far the replay's schedule moved because it fell more than
    /// [`MAX_LATE`] behind (total, times).
    pub(crate) fn slips(&self) -> (Duration, u64) {
        self.slip.get()
    }

    /// The pose each loop starts with (`SET_POSE`), and what it came from.
    pub(crate) fn start_pose(&self) -> Option<(&'static str, Pose2d)> {
        self.placement.as_ref().map(|(from, p, _)| (*from, *p))
    }

    /// Subscribers of the replayed services (imu, detections), for waiting
    /// until the services read them.
    /// (A reset, the loop-start placement's or the trace's, also needs
    /// fusion up to read it.)
    pub(crate) fn readers(&self) -> usize {
        let placement = self
            .fusion_up
            .as_ref()
            .map_or(1, |p| p.publisher_count().min(1));
        self.outs
            .iter()
            .flatten()
            .map(|o| match o {
                Out::Imu(p) => p.subscriber_count().min(1),
                Out::Kinematics(_) | Out::Reset => 1,
                Out::Detections(p) => p.subscriber_count().min(1),
            })
            .min()
            .unwrap_or(0)
            .min(placement)
    }

    /// Sends loop `k`'s start placement (`SET_POSE`) when there is one;
    /// the reset topic's index in [`names::COUNTED`] when it was sent.
    pub(crate) fn place(&self, k: u64) -> Result<Option<usize>, String> {
        let (Some((_, pose, stamp)), Some(publisher)) = (&self.placement, &self.resets) else {
            return Ok(None);
        };
        let mut r = ResetRequest::set_pose(*pose, [0.0; 3]);
        r.header.stamp_ns = *stamp;
        restamp(&mut r.header, k, self.stamp_period_ns);
        r.header.origin_ns = claploc_runtime::monotonic_ns();
        // a command to the services, not a replayed record: not in `sent`
        publisher
            .publish(&r)
            .map_err(|e| format!("loop {k}: SET_POSE not published: {e}"))?;
        Ok(names::counted_index(names::RESET))
    }

    /// The records in the order of a lockstep replay: by stamp, and at one
    /// stamp resets, then kinematics, then IMU, then landmark frames (the
    /// offline run's order); `(stamp, kind, record index)`.
    pub(crate) fn lockstep_plan(&self) -> Vec<(u64, u8, usize)> {
        let mut plan: Vec<(u64, u8, usize)> = self
            .plan
            .iter()
            .map(|&i| {
                let r = &self.trace.records[i];
                let entry = &self.trace.services[r.service as usize];
                let kind = match &self.outs[r.service as usize] {
                    Some(Out::Reset) => 0,
                    Some(Out::Kinematics(_)) => 1,
                    Some(Out::Imu(_)) => 2,
                    _ => 3,
                };
                (stamp_of(entry, &r.payload).unwrap_or(0), kind, i)
            })
            .collect();
        plan.sort();
        plan
    }

    /// Sends record `i` (loop 0's stamps); its topic's index in
    /// [`names::COUNTED`].
    pub(crate) fn send_record(&self, i: usize) -> Result<usize, String> {
        let r = &self.trace.records[i];
        let entry = &self.trace.services[r.service as usize];
        let p = self.stamp_period_ns;
        let (res, name) = match &self.outs[r.service as usize] {
            Some(Out::Imu(o)) => (send(o, entry, &r.payload, 0, p), names::IMU),
            Some(Out::Kinematics(o)) => (send(o, entry, &r.payload, 0, p), names::KINEMATICS),
            Some(Out::Detections(o)) => (send(o, entry, &r.payload, 0, p), names::DETECTIONS),
            Some(Out::Reset) => (self.send_reset(entry, &r.payload, 0), names::RESET),
            None => return Err(format!("record {i} is not a replayed service's")),
        };
        res?;
        Ok(names::counted_index(name).unwrap_or(0))
    }

    /// Publishes a trace's reset record, restamped for loop `k`.
    fn send_reset(&self, entry: &ServiceEntry, bytes: &[u8], k: u64) -> Result<(), String> {
        match &self.resets {
            Some(p) => send(p, entry, bytes, k, self.stamp_period_ns),
            None => Err("no reset publisher".to_string()),
        }
    }

    /// Plays loop `k` (`speed` None: as fast as possible), timed from
    /// `start` (loop `k` begins `k` loop periods after it). `between` runs
    /// before every wait and may stop the replay by returning false.
    /// (sent, failed, stopped).
    pub(crate) fn play(
        &self,
        k: u64,
        speed: Option<f64>,
        start: Instant,
        between: &mut dyn FnMut() -> bool,
    ) -> (u64, u64, bool) {
        let (mut sent, mut failed) = (0u64, 0u64);
        if let Err(e) = self.place(k) {
            eprintln!("claploc trace replay: {e}");
            failed += 1;
        }
        for &i in &self.plan {
            if shutdown::requested().is_some() {
                return (sent, failed, true);
            }
            let r = &self.trace.records[i];
            if let Some(speed) = speed {
                let due_ns = (k * self.wall_period_ns + r.timestamp_ns.saturating_sub(self.t0))
                    as f64
                    / speed;
                let (shift, slips) = self.slip.get();
                let due = start + shift + Duration::from_nanos(due_ns as u64);
                let now = Instant::now();
                // (a burst after a lateness `l` is l x 500 Hz x speed samples
                // per stream: the limit is wall time at speed 1)
                if now > due + MAX_LATE.div_f64(speed.max(1.0)) {
                    // Behind (this process was off the CPU): the schedule
                    // moves on instead of publishing the backlog in a burst
                    // no sensor would send, which would flood the readers'
                    // buffers; the samples keep their spacing and stamps.
                    self.slip.set((shift + (now - due), slips + 1));
                }
                if due > now {
                    if !between() {
                        return (sent, failed, true);
                    }
                    let now = Instant::now();
                    if due > now {
                        std::thread::sleep(due - now);
                    }
                }
            }
            let entry = &self.trace.services[r.service as usize];
            let p = self.stamp_period_ns;
            let res = match &self.outs[r.service as usize] {
                Some(Out::Imu(o)) => send(o, entry, &r.payload, k, p),
                Some(Out::Kinematics(o)) => send(o, entry, &r.payload, k, p),
                Some(Out::Detections(o)) => send(o, entry, &r.payload, k, p),
                Some(Out::Reset) => self.send_reset(entry, &r.payload, k),
                None => Ok(()),
            };
            match res {
                Ok(()) => sent += 1,
                Err(msg) => {
                    if failed == 0 {
                        eprintln!("claploc trace replay: {msg}");
                    }
                    failed += 1;
                }
            }
        }
        (sent, failed, false)
    }
}

/// How far from the first sensor sample a start pose may be stamped: a
/// pose from later in the trace (the robot localized only then) is not
/// where the replay starts.
const START_POSE_WITHIN_NS: u64 = 200_000_000;

/// The trace's start pose: its first localized fused pose (what the
/// services believed when the recording began), else its first truth
/// (imported scenarios); with its `stamp_ns`, which must be within
/// [`START_POSE_WITHIN_NS`] of the first sensor sample's `first_stamp`.
/// Records that do not decode are skipped (a foreign layout is refused
/// elsewhere).
fn start_pose(trace: &Trace, first_stamp: u64) -> Option<(&'static str, Pose2d, u64)> {
    /// A record's pose and stamp, if it has a usable one.
    type Pick<'a> = &'a dyn Fn(&[u8], &ServiceEntry) -> Option<(Pose2d, u64)>;
    let first = |service: &str, pick: Pick| {
        let idx = trace.services.iter().position(|s| s.name == service)?;
        let entry = &trace.services[idx];
        trace
            .records
            .iter()
            .filter(|r| r.service as usize == idx)
            .filter_map(|r| pick(&r.payload, entry).map(|p| (r.timestamp_ns, p)))
            .min_by_key(|(t, _)| *t)
            .map(|(_, p)| p)
            .filter(|(_, stamp)| stamp.abs_diff(first_stamp) <= START_POSE_WITHIN_NS)
    };
    let finite = |p: &Pose2d| p.x.is_finite() && p.y.is_finite() && p.theta.is_finite();
    if let Some((p, s)) = first(names::POSE, &|b, e| {
        let m: FusedPose = decode(e, b).ok()?;
        (m.status & pose_status::LOCALIZED != 0 && finite(&m.pose))
            .then_some((m.pose, m.header.stamp_ns))
    }) {
        return Some(("fused pose", p, s));
    }
    first(names::TRUTH, &|b, e| {
        let m: TruthPose = decode(e, b).ok()?;
        finite(&m.pose).then_some((m.pose, m.header.stamp_ns))
    })
    .map(|(p, s)| ("truth", p, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replay_refuses_another_layout() {
        assert!(check_layout::<ImuSample>(&ServiceEntry::of::<ImuSample>(names::IMU)).is_ok());
        let mut old = ServiceEntry::of::<ImuSample>(names::IMU);
        old.type_name = "claploc::ImuSampleV0".into();
        let e = check_layout::<ImuSample>(&old).unwrap_err();
        assert!(e.contains("refusing to replay claploc/imu"), "{e}");
        assert!(e.contains("claploc::ImuSampleV0") && e.contains("claploc::ImuSampleV1"));
        let mut bigger = ServiceEntry::of::<ImuSample>(names::IMU);
        bigger.size += 8;
        assert!(check_layout::<ImuSample>(&bigger).is_err());
        assert!(
            check_layout::<LandmarkFrame>(&ServiceEntry::of::<ImuSample>(names::DETECTIONS))
                .is_err()
        );
    }

    #[test]
    fn the_start_pose_is_a_localized_pose_or_the_truth_near_the_first_sample() {
        let fused = |stamp_ns: u64, status: u32, x: f64| {
            let mut m = FusedPose::default();
            m.header.stamp_ns = stamp_ns;
            m.status = status;
            m.pose.x = x;
            claploc_trace::encode(&m)
        };
        let truth = |stamp_ns: u64, x: f64| {
            let mut m = TruthPose::default();
            m.header.stamp_ns = stamp_ns;
            m.pose.x = x;
            claploc_trace::encode(&m)
        };
        let record =
            |service: u16, timestamp_ns: u64, payload: Vec<u8>| claploc_trace::TraceRecord {
                service,
                timestamp_ns,
                payload,
            };
        let s = 1_000_000_000u64;
        let trace = |records| Trace {
            metadata: String::new(),
            services: vec![
                ServiceEntry::of::<FusedPose>(names::POSE),
                ServiceEntry::of::<TruthPose>(names::TRUTH),
            ],
            records,
            cut: None,
        };
        // the first localized pose, not an earlier unlocalized one
        let t = trace(vec![
            record(0, s, fused(s, pose_status::NOT_LOCALIZED, 9.0)),
            record(0, s + 1, fused(s + 1, pose_status::LOCALIZED, 1.0)),
            record(1, s, truth(s, 2.0)),
        ]);
        let (from, p, _) = start_pose(&t, s).unwrap();
        assert_eq!((from, p.x), ("fused pose", 1.0));
        // localized only 5 s in: not where the replay starts; the truth is
        let t = trace(vec![
            record(0, 6 * s, fused(6 * s, pose_status::LOCALIZED, 1.0)),
            record(1, s, truth(s, 2.0)),
        ]);
        let (from, p, _) = start_pose(&t, s).unwrap();
        assert_eq!((from, p.x), ("truth", 2.0));
        // neither near the start: no placement
        let t = trace(vec![record(
            0,
            6 * s,
            fused(6 * s, pose_status::LOCALIZED, 1.0),
        )]);
        assert!(start_pose(&t, s).is_none());
    }

    #[test]
    fn stamp_is_read_from_the_payload_header() {
        let mut m = ImuSample::default();
        m.header.stamp_ns = 123_456_789;
        m.header.seq = 7;
        let entry = ServiceEntry::of::<ImuSample>(names::IMU);
        assert_eq!(
            stamp_of(&entry, &claploc_trace::encode(&m)),
            Some(123_456_789)
        );
        assert_eq!(stamp_of(&entry, &[0; 4]), None);
    }
}

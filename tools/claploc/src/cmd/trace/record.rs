//! `claploc trace record`: every message of the chosen services into a
//! trace file, woken by their notifications as the services are.

use super::{RecordArgs, stack_prefix};
use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::{Input, Message, Runtime, RuntimeError, Subscriber, Wake, shutdown, topics};
use claploc_trace::{Payload, ServiceEntry, Trace, append_record};
use shared_types::{Stamped, names};
use std::io::Write;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

/// `imu` or `claploc/imu` -> the topic's full name.
fn full_name(n: &str) -> Result<&'static str, String> {
    let all = topics::all();
    all.iter()
        .find(|t| t.name == n || t.name.strip_prefix("claploc/") == Some(n))
        .map(|t| t.name)
        .ok_or_else(|| {
            format!(
                "unknown service {n:?}; known: {}",
                all.iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
            )
        })
}

/// One recorded service.
trait Tap {
    fn entry(&self) -> ServiceEntry;
    fn input(&self) -> &dyn Input;
    /// Appends every new message to `out`; the count.
    fn drain(&self, index: u16, out: &mut Vec<u8>) -> Result<usize, RuntimeError>;
    fn drops(&self) -> u64;
}

struct Sub<T: Message>(Subscriber<T>);

impl<T: Message + Payload> Tap for Sub<T> {
    fn entry(&self) -> ServiceEntry {
        ServiceEntry::of::<T>(self.0.topic().name)
    }
    fn input(&self) -> &dyn Input {
        &self.0
    }
    fn drain(&self, index: u16, out: &mut Vec<u8>) -> Result<usize, RuntimeError> {
        self.0.drain(|m| {
            let h = Stamped::header(m);
            // the message's own time: publication (or, unpublished, measurement)
            let ts = if h.publish_ns != 0 {
                h.publish_ns
            } else {
                h.stamp_ns
            };
            append_record(out, index, ts, &claploc_trace::encode(m));
        })
    }
    fn drops(&self) -> u64 {
        self.0.drops()
    }
}

fn tap(rt: &Runtime, name: &str) -> Result<Box<dyn Tap>, RuntimeError> {
    fn b<T: Message + Payload>(s: Subscriber<T>) -> Box<dyn Tap> {
        Box::new(Sub(s))
    }
    Ok(match name {
        names::IMU => b(rt.subscriber(&topics::IMU)?),
        names::KINEMATICS => b(rt.subscriber(&topics::KINEMATICS)?),
        names::DETECTIONS => b(rt.subscriber(&topics::DETECTIONS)?),
        names::LANDMARKS => b(rt.subscriber(&topics::LANDMARKS)?),
        names::ODOMETRY => b(rt.subscriber(&topics::ODOMETRY)?),
        names::HYPOTHESES => b(rt.subscriber(&topics::HYPOTHESES)?),
        names::LOCAL_ESTIMATE => b(rt.subscriber(&topics::LOCAL_ESTIMATE)?),
        names::GLOBAL_ESTIMATE => b(rt.subscriber(&topics::GLOBAL_ESTIMATE)?),
        names::POSE => b(rt.subscriber(&topics::POSE)?),
        names::RESET => b(rt.subscriber(&topics::RESET)?),
        names::HEALTH => b(rt.subscriber(&topics::HEALTH)?),
        names::PROGRESS => b(rt.subscriber(&topics::PROGRESS)?),
        names::TRUTH => b(rt.subscriber(&topics::TRUTH)?),
        other => {
            return Err(RuntimeError::InvalidName {
                kind: "service",
                name: other.to_string(),
            });
        }
    })
}

pub(super) fn record(a: RecordArgs) -> Result<(), CliError> {
    if let Some(d) = a.duration
        && !(d.is_finite() && d > 0.0 && d <= 86_400.0)
    {
        return Err(format!("--duration must be within (0, 86400] s (got {d})").into());
    }
    let names: Vec<&'static str> = match &a.services {
        Some(list) => list
            .iter()
            .map(|n| full_name(n.trim()))
            .collect::<Result<_, _>>()?,
        None => topics::all()
            .iter()
            .map(|t| t.name)
            .filter(|n| *n != names::HYPOTHESES)
            .collect(),
    };
    let prefix = stack_prefix(a.prefix, a.config.as_deref())?;
    attach::require_running("claploc trace record", &prefix, "")?;
    shutdown::install().map_err(|e| e.to_string())?;
    let rt = Runtime::with_prefix("trace-record", &prefix).map_err(|e| e.to_string())?;
    let taps: Vec<Box<dyn Tap>> = names
        .iter()
        .map(|n| tap(&rt, n))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let header = Trace::new(String::new(), taps.iter().map(|t| t.entry()).collect());
    let file = std::fs::File::create(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    let io = |e: std::io::Error| format!("{}: {e}", a.out.display());
    w.write_all(&header.header_bytes()).map_err(io)?;
    let mut buf = Vec::with_capacity(1 << 16);
    let mut counts = vec![0u64; taps.len()];
    let start = Instant::now();
    eprintln!(
        "claploc trace record: {} services under prefix {prefix:?} -> {}",
        taps.len(),
        a.out.display()
    );
    // Woken by every recorded service's notification, as the services
    // are (a poll loop falls behind the 16-sample buffers under load); the
    // 50 ms tick ends the recording on time when nothing arrives.
    let inputs: Vec<&dyn Input> = taps.iter().map(|t| t.input()).collect();
    let mut failure: Option<String> = None;
    let drain_all = |buf: &mut Vec<u8>, counts: &mut [u64]| -> Result<(), String> {
        for (i, t) in taps.iter().enumerate() {
            counts[i] += t.drain(i as u16, buf).map_err(|e| e.to_string())? as u64;
        }
        Ok(())
    };
    rt.run(&inputs, Some(Duration::from_millis(50)), |wake| {
        let res = match wake {
            Wake::Input(i) => taps[i]
                .drain(i as u16, &mut buf)
                .map(|n| counts[i] += n as u64)
                .map_err(|e| e.to_string()),
            Wake::Tick { .. } => Ok(()),
        }
        .and_then(|()| w.write_all(&buf).map_err(io));
        buf.clear();
        if let Err(e) = res {
            failure = Some(e);
            return ControlFlow::Break(());
        }
        if a.duration
            .is_some_and(|d| start.elapsed().as_secs_f64() >= d)
        {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .map_err(|e| CliError::failed(e.to_string()))?;
    if let Some(e) = failure {
        return Err(CliError::Failed(e));
    }
    drain_all(&mut buf, &mut counts).map_err(CliError::Failed)?;
    w.write_all(&buf).map_err(io)?;
    w.flush().map_err(io)?;
    for (i, t) in taps.iter().enumerate() {
        println!(
            "{:<26} {:>9} messages, {} lost (sequence gaps)",
            names[i],
            counts[i],
            t.drops()
        );
    }
    if counts.iter().all(|&n| n == 0) && shutdown::requested().is_none() {
        return Err(CliError::Usage(format!(
            "claploc trace record: nothing was published under prefix {prefix:?} in {:.1} s ({} holds no message): the stack runs but nothing feeds it (a robot, `claploc trace replay --prefix {prefix}` or `claploc probe --inject --prefix {prefix}`)",
            start.elapsed().as_secs_f64(),
            a.out.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names_short_and_full() {
        assert_eq!(full_name("imu").unwrap(), names::IMU);
        assert_eq!(full_name("claploc/pose").unwrap(), names::POSE);
        assert!(
            full_name("camera")
                .unwrap_err()
                .contains("known: claploc/imu")
        );
    }
}

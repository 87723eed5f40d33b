//! `claploc trace record`: every message of the chosen services into a
//! trace file (MCAP), woken by their notifications as the services are.
//! The chunk being written goes out to the file every [`FLUSH_EVERY`]:
//! a recorder killed (SIGKILL, power) leaves a file that reads up to its
//! last second ([`claploc_trace::Trace::cut`]).

use super::RecordArgs;
use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::{Input, Message, Runtime, RuntimeError, Subscriber, Wake, shutdown, topics};
use claploc_trace::{Payload, ServiceEntry, TraceWriter};
use shared_types::{Stamped, names};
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

/// How often the chunk being written is ended and written to the file.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// The trace file being written.
type Out = TraceWriter<std::io::BufWriter<std::fs::File>>;

/// One recorded service.
trait Tap {
    fn entry(&self) -> ServiceEntry;
    fn input(&self) -> &dyn Input;
    /// Writes every new message to `out` as service `index`; the count.
    fn drain(&self, index: u16, out: &mut Out) -> Result<usize, String>;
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
    fn drain(&self, index: u16, out: &mut Out) -> Result<usize, String> {
        let mut failed: Option<String> = None;
        let n = self
            .0
            .drain(|m| {
                let h = Stamped::header(m);
                // the message's own time: publication (or, unpublished, measurement)
                let ts = if h.publish_ns != 0 {
                    h.publish_ns
                } else {
                    h.stamp_ns
                };
                if failed.is_none()
                    && let Err(e) = out.write(index, ts, &claploc_trace::encode(m))
                {
                    failed = Some(e);
                }
            })
            .map_err(|e| e.to_string())?;
        failed.map_or(Ok(n), Err)
    }
    fn drops(&self) -> u64 {
        self.0.drops()
    }
}

fn tap(rt: &Runtime, name: &str) -> Result<Box<dyn Tap>, String> {
    fn b<T: Message + Payload>(s: Subscriber<T>) -> Box<dyn Tap> {
        Box::new(Sub(s))
    }
    let e = |e: RuntimeError| e.to_string();
    Ok(match name {
        names::IMU => b(rt.subscriber(&topics::IMU).map_err(e)?),
        names::KINEMATICS => b(rt.subscriber(&topics::KINEMATICS).map_err(e)?),
        names::DETECTIONS => b(rt.subscriber(&topics::DETECTIONS).map_err(e)?),
        names::LANDMARKS => b(rt.subscriber(&topics::LANDMARKS).map_err(e)?),
        names::ODOMETRY => b(rt.subscriber(&topics::ODOMETRY).map_err(e)?),
        names::HYPOTHESES => b(rt.subscriber(&topics::HYPOTHESES).map_err(e)?),
        names::LOCAL_ESTIMATE => b(rt.subscriber(&topics::LOCAL_ESTIMATE).map_err(e)?),
        names::GLOBAL_ESTIMATE => b(rt.subscriber(&topics::GLOBAL_ESTIMATE).map_err(e)?),
        names::POSE => b(rt.subscriber(&topics::POSE).map_err(e)?),
        names::PARTICLES => b(rt.subscriber(&topics::PARTICLES).map_err(e)?),
        names::RESET => b(rt.subscriber(&topics::RESET).map_err(e)?),
        names::HEALTH => b(rt.subscriber(&topics::HEALTH).map_err(e)?),
        names::PROGRESS => b(rt.subscriber(&topics::PROGRESS).map_err(e)?),
        names::TRUTH => b(rt.subscriber(&topics::TRUTH).map_err(e)?),
        names::CALIBRATION => b(rt.subscriber(&topics::CALIBRATION).map_err(e)?),
        other => return Err(format!("claploc trace record: no tap for service {other}")),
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
    let config = a.stack.load()?;
    let prefix = config.runtime.prefix.clone();
    // the field of the Foxglove view: the stack's config's
    let field = config.field.resolve("field").map_err(|e| e.to_string())?;
    attach::require_running("claploc trace record", &prefix, "")?;
    shutdown::install().map_err(|e| e.to_string())?;
    let rt = Runtime::with_prefix("trace-record", &prefix).map_err(|e| e.to_string())?;
    let taps: Vec<Box<dyn Tap>> = names
        .iter()
        .map(|n| tap(&rt, n))
        .collect::<Result<_, _>>()?;
    let entries: Vec<ServiceEntry> = taps.iter().map(|t| t.entry()).collect();
    let file = std::fs::File::create(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let at = |e: String| format!("{}: {e}", a.out.display());
    let mut w = TraceWriter::new(
        std::io::BufWriter::with_capacity(1 << 20, file),
        "",
        &entries,
        Some(&field),
    )
    .map_err(at)?;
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
    let drain_all = |w: &mut Out, counts: &mut [u64]| -> Result<(), String> {
        for (i, t) in taps.iter().enumerate() {
            counts[i] += t.drain(i as u16, w)? as u64;
        }
        Ok(())
    };
    let mut next_flush = Instant::now() + FLUSH_EVERY;
    rt.run(&inputs, Some(Duration::from_millis(50)), |wake| {
        let mut res = match wake {
            Wake::Input(i) => taps[i]
                .drain(i as u16, &mut w)
                .map(|n| counts[i] += n as u64),
            Wake::Tick { .. } | Wake::Readable(_) => Ok(()),
        };
        if res.is_ok() && Instant::now() >= next_flush {
            next_flush = Instant::now() + FLUSH_EVERY;
            res = w.flush();
        }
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
        return Err(CliError::Failed(at(e)));
    }
    drain_all(&mut w, &mut counts).map_err(|e| CliError::Failed(at(e)))?;
    // the summary (indexes, statistics) and the footer
    let file = w.finish().map_err(at)?;
    file.into_inner()
        .map_err(|e| at(e.error().to_string()))?
        .sync_all()
        .map_err(|e| at(e.to_string()))?;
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

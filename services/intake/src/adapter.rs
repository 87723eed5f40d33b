//! Adapters: sources of landmark frames besides the shared-memory input,
//! each on its own thread, handing [`AdapterEvent`]s to the intake's main
//! loop over a bounded channel (the loop polls [`Adapter::try_next`] on its
//! tick; iceoryx2 ports stay on the main thread).
//!
//! The bench adapters here read the scenario format with the strict reader
//! and play the `landmarks` records at their own pace (the first at once,
//! each later one `t - t_first` after it); other record types are skipped.
//! A new adapter (UDP, ...) is one more constructor returning an [`Adapter`].

use scenario::{Observation, Record, Scenario, ScenarioReader};
use shared_types::{LandmarkFrame, MAX_LANDMARKS};
use std::io::BufRead;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, sync_channel};
use std::time::{Duration, Instant};

/// Events queued between an adapter thread and the main loop.
const CHANNEL_DEPTH: usize = 64;
/// A streaming source that fails this many records in a row is given up
/// (its input is not the scenario format at all, or unreadable).
const MAX_BAD_RECORDS_IN_ROW: u32 = 1000;

/// What an adapter hands to the main loop.
// The frame travels by value: boxing it would allocate per frame and free it
// in the main loop.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum AdapterEvent {
    /// A frame to validate; `overflow` detections beyond the message
    /// capacity (the farthest) were left out.
    Frame {
        /// The frame (`stamp_ns` from the record's time).
        frame: LandmarkFrame,
        /// Detections left out.
        overflow: u32,
    },
    /// A record the reader refused: `FILE:LINE: what is wrong`.
    BadRecord(String),
    /// The source ended; `Some(reason)` when it failed.
    Ended(Option<String>),
}

/// One running adapter.
pub struct Adapter {
    name: String,
    rx: Receiver<AdapterEvent>,
    ended: bool,
}

impl Adapter {
    fn spawn(name: &str, body: impl FnOnce(&SyncSender<AdapterEvent>) + Send + 'static) -> Self {
        let (tx, rx) = sync_channel(CHANNEL_DEPTH);
        let report = tx.clone();
        let started = std::thread::Builder::new()
            .name(format!("intake-{name}"))
            .spawn(move || body(&tx));
        if let Err(e) = started {
            // no thread: the adapter reports at once that it ended
            let _ = report.try_send(AdapterEvent::Ended(Some(format!(
                "cannot start its thread: {e}"
            ))));
        }
        Self {
            name: name.to_string(),
            rx,
            ended: false,
        }
    }

    /// Plays the `landmarks` records of a scenario file. The file is read
    /// and checked completely first: an unreadable or invalid file is an
    /// error here (`FILE:LINE: what is wrong`), at start-up.
    pub fn scenario_file(path: &Path) -> Result<Adapter, String> {
        let scenario = Scenario::load(path).map_err(|e| e.to_string())?;
        Ok(Self::spawn("scenario", move |tx| {
            let mut pacer = Pacer::default();
            for rec in &scenario.landmarks {
                std::thread::sleep(pacer.delay(rec.t, Instant::now()));
                let (frame, overflow) = frame_from_observations(rec.t, &rec.observations);
                if tx.send(AdapterEvent::Frame { frame, overflow }).is_err() {
                    return;
                }
            }
            let _ = tx.send(AdapterEvent::Ended(None));
        }))
    }

    /// Plays the `landmarks` records of JSON Lines in the scenario format
    /// (header line first) read from stdin as they arrive. A bad record is
    /// reported and skipped; the stream goes on.
    pub fn stdin() -> Adapter {
        Self::spawn("stdin", |tx| {
            let stdin = std::io::stdin();
            stream_records(stdin.lock(), "<stdin>", tx);
        })
    }

    /// Plays the `landmarks` records of any buffered reader, like
    /// [`Adapter::stdin`] (for tests and pipes).
    pub fn reader(name: &str, input: impl BufRead + Send + 'static) -> Adapter {
        let label = name.to_string();
        Self::spawn(name, move |tx| stream_records(input, &label, tx))
    }

    /// The adapter's name (`scenario`, `stdin`, ...).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// True once the source ended.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// The next event, without blocking; `None` when there is none now.
    pub fn try_next(&mut self) -> Option<AdapterEvent> {
        if self.ended {
            return None;
        }
        match self.rx.try_recv() {
            Ok(ev) => {
                if matches!(ev, AdapterEvent::Ended(_)) {
                    self.ended = true;
                }
                Some(ev)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.ended = true;
                Some(AdapterEvent::Ended(Some(
                    "the adapter thread stopped".into(),
                )))
            }
        }
    }

    /// Waits up to `timeout` for the next event (for tests and tools).
    pub fn next_timeout(&mut self, timeout: Duration) -> Option<AdapterEvent> {
        if self.ended {
            return None;
        }
        let ev = self.rx.recv_timeout(timeout).ok()?;
        if matches!(ev, AdapterEvent::Ended(_)) {
            self.ended = true;
        }
        Some(ev)
    }
}

fn stream_records(input: impl BufRead, name: &str, tx: &SyncSender<AdapterEvent>) {
    let mut reader = match ScenarioReader::new(input, name) {
        Ok(r) => r,
        Err(e) => {
            let _ = tx.send(AdapterEvent::Ended(Some(e.to_string())));
            return;
        }
    };
    let mut pacer = Pacer::default();
    let mut bad_in_row = 0;
    loop {
        let event = match reader.next_record() {
            Ok(None) => break,
            Ok(Some(Record::Landmarks { t, observations })) => {
                bad_in_row = 0;
                std::thread::sleep(pacer.delay(t, Instant::now()));
                let (frame, overflow) = frame_from_observations(t, &observations);
                AdapterEvent::Frame { frame, overflow }
            }
            Ok(Some(_)) => {
                bad_in_row = 0;
                continue;
            }
            Err(e) => {
                bad_in_row += 1;
                if bad_in_row >= MAX_BAD_RECORDS_IN_ROW {
                    let _ = tx.send(AdapterEvent::Ended(Some(format!(
                        "{bad_in_row} bad records in a row, the last: {e}"
                    ))));
                    return;
                }
                AdapterEvent::BadRecord(e.to_string())
            }
        };
        if tx.send(event).is_err() {
            return;
        }
    }
    let _ = tx.send(AdapterEvent::Ended(None));
}

/// A frame from a scenario record at `t` (s): `stamp_ns` = `t` in ns, the
/// detections in record order, confidence 1 where none is given. More than
/// the message capacity: the closest are kept, the number left out returned.
pub fn frame_from_observations(t: f64, observations: &[Observation]) -> (LandmarkFrame, u32) {
    let left_out = observations.len().saturating_sub(MAX_LANDMARKS) as u32;
    (
        scenario::messages::landmark_frame(t, observations),
        left_out,
    )
}

/// Paces records by their times against the host clock: the first record is
/// due at once, a later one `t - t_first` after the first one's host time.
#[derive(Debug, Clone, Copy, Default)]
pub struct Pacer {
    first: Option<(f64, Instant)>,
}

impl Pacer {
    /// How long to wait at `now` before sending the record at `t` (s);
    /// zero when it is already due (a late record is sent at once).
    pub fn delay(&mut self, t: f64, now: Instant) -> Duration {
        let (t0, start) = *self.first.get_or_insert((t, now));
        let offset = (t - t0).clamp(0.0, 1e9);
        (start + Duration::from_secs_f64(offset)).saturating_duration_since(now)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::Label;

    fn obs(label: Label, x: f64, y: f64, confidence: Option<f64>) -> Observation {
        Observation {
            label,
            x,
            y,
            confidence,
        }
    }

    #[test]
    fn records_become_frames() {
        let (f, overflow) = frame_from_observations(
            1.5,
            &[
                obs(Label::T, 1.0, 2.0, None),
                obs(Label::G, 3.0, -1.0, Some(0.25)),
            ],
        );
        assert_eq!(overflow, 0);
        assert_eq!(f.header.stamp_ns, 1_500_000_000);
        assert_eq!(f.landmarks().len(), 2);
        assert_eq!(f.landmarks()[0].label, Label::T as u8);
        assert_eq!(f.landmarks()[0].confidence, 1.0);
        assert_eq!(f.landmarks()[1].confidence, 0.25);
        assert_eq!((f.landmarks()[1].x, f.landmarks()[1].y), (3.0, -1.0));
    }

    #[test]
    fn more_than_the_capacity_keeps_the_closest() {
        let many: Vec<Observation> = (0..40)
            .map(|i| obs(Label::X, 40.0 - i as f64, 0.0, None))
            .collect();
        let (f, overflow) = frame_from_observations(0.0, &many);
        assert_eq!(overflow, 8);
        assert_eq!(f.landmarks().len(), MAX_LANDMARKS);
        assert!(f.landmarks().iter().all(|l| l.x <= MAX_LANDMARKS as f64));
    }

    #[test]
    fn the_pacer_follows_record_time_and_never_waits_for_late_records() {
        let mut p = Pacer::default();
        let t0 = Instant::now();
        assert_eq!(p.delay(10.0, t0), Duration::ZERO, "the first at once");
        let d = p.delay(10.5, t0 + Duration::from_millis(100));
        assert_eq!(d, Duration::from_millis(400));
        assert_eq!(p.delay(10.6, t0 + Duration::from_secs(5)), Duration::ZERO);
    }

    #[test]
    fn a_stream_yields_frames_bad_records_and_its_end() {
        let text = concat!(
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"adult-size"}"#,
            "\n",
            r#"{"type":"imu","t":0.0,"gyro":[0,0,0],"accel":[0,0,9.81]}"#,
            "\n",
            r#"{"type":"landmarks","t":0.0,"observations":[{"label":"L","x":1.0,"y":0.5}]}"#,
            "\n",
            r#"{"type":"landmarks","t":0.01,"observations":[{"label":"Q","x":1.0,"y":0.5}]}"#,
            "\n",
            "not json\n",
            r#"{"type":"landmarks","t":0.02,"observations":[]}"#,
            "\n",
        );
        let mut a = Adapter::reader("test", std::io::Cursor::new(text.as_bytes().to_vec()));
        let mut events = Vec::new();
        while let Some(ev) = a.next_timeout(Duration::from_secs(10)) {
            events.push(ev);
        }
        assert!(a.ended());
        assert_eq!(events.len(), 5, "{events:?}");
        assert!(matches!(&events[0], AdapterEvent::Frame { frame, .. } if frame.count == 1));
        assert!(
            matches!(&events[1], AdapterEvent::BadRecord(m) if m.contains("test:4")),
            "{events:?}"
        );
        assert!(
            matches!(&events[2], AdapterEvent::BadRecord(m) if m.contains("test:5")),
            "{events:?}"
        );
        assert!(
            matches!(&events[3], AdapterEvent::Frame { frame, .. } if frame.count == 0 && frame.header.stamp_ns == 20_000_000)
        );
        assert_eq!(events[4], AdapterEvent::Ended(None));
        assert_eq!(a.try_next(), None);
    }

    #[test]
    fn a_stream_without_a_header_ends_with_the_reason() {
        let mut a = Adapter::reader(
            "test",
            std::io::Cursor::new(b"{\"type\":\"imu\"}\n".to_vec()),
        );
        match a.next_timeout(Duration::from_secs(10)) {
            Some(AdapterEvent::Ended(Some(m))) => assert!(m.contains("header"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_missing_scenario_file_is_a_start_up_error() {
        let e = Adapter::scenario_file(Path::new("/nonexistent/run.jsonl"))
            .err()
            .unwrap();
        assert!(e.contains("/nonexistent/run.jsonl"), "{e}");
    }
}

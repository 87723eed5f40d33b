//! Scenario -> trace -> scenario is exact; bad bytes never panic.

use claploc_geometry::Pose;
use claploc_trace::{Trace, from_scenario, to_scenario};
use proptest::prelude::*;
use scenario::{FootRecord, Observation, Record, Scenario};
use shared_types::Label;

fn scenario() -> Scenario {
    scenario_of(400)
}

/// `n` 2 ms steps of every kind, a frame every 12 steps.
fn scenario_of(n: u64) -> Scenario {
    let header =
        scenario::Header::for_preset("kid-size", Some(Pose::new(-1.0, 0.5, 0.3)), "trace test")
            .expect("a preset");
    let mut s = Scenario::new(header);
    for k in 0..n {
        // times on the ns grid, as a 500 Hz recorder writes them
        let t = (k * 2_000_000) as f64 / 1e9;
        s.push(Record::Imu {
            t,
            gyro: [0.01 * k as f64, -0.2, 1e-300],
            accel: [0.1, -0.05, 9.81],
        });
        s.push(Record::Kinematics {
            t,
            feet: vec![
                FootRecord {
                    id: 0,
                    contact: k % 2 == 0,
                    pos: [0.0, 0.05, -0.4],
                    cov: None,
                },
                FootRecord {
                    id: 1,
                    contact: true,
                    pos: [0.01, -0.05, -0.4],
                    cov: Some([1e-4, 2e-4, 3e-4]),
                },
            ],
        });
        s.push(Record::Odometry {
            t,
            pose: Pose::new(0.001 * k as f64, 0.0, 0.0),
        });
        s.push(Record::Truth {
            t,
            pose: Pose::new(-1.0 + 0.001 * k as f64, 0.5, 0.3),
        });
        if k % 12 == 0 {
            s.push(Record::Landmarks {
                t: (k * 2_000_000 + 500) as f64 / 1e9,
                observations: vec![
                    Observation {
                        label: Label::L,
                        x: 1.25,
                        y: -0.5,
                        confidence: None,
                    },
                    Observation {
                        label: Label::X,
                        x: 3.0,
                        y: 0.1,
                        confidence: Some(0.75),
                    },
                ],
            });
        }
    }
    s
}

#[test]
fn scenario_trace_scenario_is_exact() {
    let s = scenario();
    let (trace, loss) = from_scenario(&s).unwrap();
    assert!(loss.is_exact(), "{loss:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.mcap");
    trace.save(&path).unwrap();
    let back = to_scenario(&Trace::load(&path).unwrap(), None).unwrap();
    assert_eq!(back, s);
    let info = trace.info();
    assert_eq!(info[0].count, 400);
    assert!(
        (info[0].rate_hz - 500.0).abs() < 1e-6,
        "{}",
        info[0].rate_hz
    );
    assert_eq!(info[2].count, 34);
}

/// Reset records travel as `claploc/reset` messages (a channel only when
/// the scenario has resets) and come back as the same records.
#[test]
fn reset_records_round_trip_through_a_trace() {
    use shared_types::{Pose2d, ResetRequest, names, reset_kind};
    let plain = scenario_of(100);
    let mut s = Scenario::new(plain.header.clone());
    let resets = [
        (
            0.0503,
            ResetRequest::candidates(
                &[
                    Pose2d {
                        x: -3.0,
                        y: 3.0,
                        theta: -1.5,
                    },
                    Pose2d {
                        x: -3.0,
                        y: -3.0,
                        theta: 1.5,
                    },
                ],
                [0.2, 0.2, 0.15],
            ),
        ),
        (0.1207, ResetRequest::of_kind(reset_kind::OWN_HALF)),
    ];
    let mut next = 0;
    for r in plain.records() {
        while next < resets.len() && resets[next].0 <= r.t() {
            s.push(Record::Reset {
                t: resets[next].0,
                request: resets[next].1,
            });
            next += 1;
        }
        s.push(r);
    }
    assert_eq!(s.resets.len(), 2);
    let (trace, loss) = from_scenario(&s).unwrap();
    assert!(loss.is_exact(), "{loss:?}");
    assert_eq!(trace.services.len(), 6);
    assert_eq!(trace.services[5].name, names::RESET);
    let (without, _) = from_scenario(&plain).unwrap();
    assert!(without.services.iter().all(|e| e.name != names::RESET));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.mcap");
    trace.save(&path).unwrap();
    let back = to_scenario(&Trace::load(&path).unwrap(), None).unwrap();
    assert_eq!(back.resets, s.resets);
    assert_eq!(back, s);
}

/// Many chunks (1 MiB each before compression): the order of the records
/// and the channels' ids survive the chunking.
#[test]
fn a_long_scenario_round_trips_through_many_chunks() {
    let s = scenario_of(20_000);
    let (trace, loss) = from_scenario(&s).unwrap();
    assert!(loss.is_exact(), "{loss:?}");
    let bytes = trace.to_bytes().unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() > 10,
        "{}",
        summary.chunk_indexes.len()
    );
    let back = Trace::from_bytes(&bytes).unwrap();
    assert_eq!(back, trace);
    assert_eq!(to_scenario(&back, None).unwrap(), s);
    // compressed: a simulated walk's messages take well under their raw size
    let raw: usize = trace.records.iter().map(|r| r.payload.len()).sum();
    assert!(
        bytes.len() * 3 < raw,
        "{} bytes for {raw} of messages",
        bytes.len()
    );
}

#[test]
fn what_does_not_fit_is_counted() {
    let mut s = Scenario::new(scenario::Header::for_preset("kid-size", None, "").unwrap());
    s.push(Record::Landmarks {
        t: 0.1 + 1e-12,
        observations: vec![
            Observation {
                label: Label::T,
                x: 1.0,
                y: 0.0,
                confidence: Some(0.1),
            };
            40
        ],
    });
    let (_, loss) = from_scenario(&s).unwrap();
    assert_eq!(loss.rounded_times, 1);
    assert_eq!(loss.changed_confidences, 32, "0.1 is not an f32");
    assert_eq!(loss.dropped_observations, 8);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_give_an_error_not_a_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = Trace::from_bytes(&bytes);
        let mut with_magic = b"\x89MCAP0\r\n".to_vec();
        with_magic.extend_from_slice(&bytes);
        if let Err(e) = Trace::from_bytes(&with_magic) {
            prop_assert!(e.offset as usize <= with_magic.len());
        }
    }

    #[test]
    fn mutated_and_truncated_files_never_panic(
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6),
        cut in any::<usize>(),
    ) {
        let mut s = scenario();
        s.imu.truncate(20);
        s.kinematics.truncate(20);
        s.odometry.truncate(5);
        s.truth.truncate(5);
        s.landmarks.truncate(2);
        let bytes = from_scenario(&s).unwrap().0.to_bytes().unwrap();
        let mut v = bytes.clone();
        for (at, x) in flips {
            let i = at % v.len();
            v[i] ^= x | 1;
        }
        v.truncate(cut % (v.len() + 1));
        match Trace::from_bytes(&v) {
            Ok(t) => {
                // whatever parsed must convert or fail cleanly
                let _ = to_scenario(&t, None);
            }
            Err(e) => prop_assert!(e.offset as usize <= v.len(), "{e}"),
        }
    }
}

/// A trace whose metadata names the field carries the Foxglove view:
/// the field scene once, the truth as `foxglove.PoseInFrame` at most 50 Hz;
/// reading skips it.
#[test]
fn the_foxglove_view_is_written_and_skipped_on_reading() {
    let s = scenario();
    let (trace, _) = from_scenario(&s).unwrap();
    let bytes = trace.to_bytes().unwrap();
    let mut scenes = Vec::new();
    let mut truths = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        match m.channel.topic.as_str() {
            "/foxglove/field" => {
                assert_eq!(schema.name, "foxglove.SceneUpdate");
                assert_eq!(m.channel.message_encoding, "json");
                scenes.push(serde_json::from_slice::<serde_json::Value>(&m.data).unwrap());
            }
            "/foxglove/truth" => {
                assert_eq!(schema.name, "foxglove.PoseInFrame");
                truths.push((
                    m.log_time,
                    serde_json::from_slice::<serde_json::Value>(&m.data).unwrap(),
                ));
            }
            t => assert!(t.starts_with("claploc/"), "{t}"),
        }
    }
    assert_eq!(scenes.len(), 1);
    let entity = &scenes[0]["entities"][0];
    assert_eq!(entity["frame_id"], "field");
    assert_eq!(
        entity["texts"].as_array().unwrap().len(),
        31,
        "the map's landmarks"
    );
    assert!(entity["lines"].as_array().unwrap().len() >= 8);
    // 400 truth records at 2 ms: every 20 ms of them
    assert_eq!(truths.len(), 40);
    let (t, p) = &truths[1];
    assert_eq!(*t, 20_000_000);
    assert_eq!(p["timestamp"]["nsec"], 20_000_000);
    let x = p["pose"]["position"]["x"].as_f64().unwrap();
    assert!((x - (-1.0 + 0.01)).abs() < 1e-12, "{x}");
    let (qz, qw) = (
        p["pose"]["orientation"]["z"].as_f64().unwrap(),
        p["pose"]["orientation"]["w"].as_f64().unwrap(),
    );
    assert!((2.0 * qz.atan2(qw) - 0.3).abs() < 1e-12);
    // skipped on reading: the trace reads back as it was
    assert_eq!(Trace::from_bytes(&bytes).unwrap(), trace);
}

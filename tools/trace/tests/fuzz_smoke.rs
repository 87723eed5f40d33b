//! The `trace_cut` fuzz target's properties as proptest runs (the short
//! fuzz smoke of `cargo test`; `fuzz/` runs them for longer): a recording
//! as the recorder writes it (chunk after chunk, the Foxglove view beside
//! the services' channels) cut anywhere reads as every complete chunk
//! before the cut with the cut's offset named, or, before its channels, as
//! an error at the cut; cut and mutated, it reads or gives an error naming
//! an offset within the bytes; never a panic.

use claploc_trace::{ServiceEntry, Trace, TraceWriter, encode};
use proptest::prelude::*;
use shared_types::{FusedPose, Health, ImuSample, Particles, Pose2d, names};
use std::sync::OnceLock;

/// A recording of 2 s: IMU and poses at 500 Hz, particles at 10 Hz,
/// health at 1 Hz, a chunk ended every 0.25 s; its bytes and its trace.
fn recording() -> &'static (Vec<u8>, Trace) {
    static R: OnceLock<(Vec<u8>, Trace)> = OnceLock::new();
    R.get_or_init(|| {
        let services = vec![
            ServiceEntry::of::<ImuSample>(names::IMU),
            ServiceEntry::of::<FusedPose>(names::POSE),
            ServiceEntry::of::<Particles>(names::PARTICLES),
            ServiceEntry::of::<Health>(names::HEALTH),
        ];
        let field = rt_config::Config::default().field_dimensions().unwrap();
        let mut w = TraceWriter::new(
            std::io::Cursor::new(Vec::new()),
            "",
            &services,
            Some(&field),
        )
        .unwrap();
        for k in 0..1000u64 {
            let ns = 1_000_000_000 + k * 2_000_000;
            let mut imu = ImuSample::default();
            imu.header.stamp_ns = ns;
            imu.header.publish_ns = ns;
            imu.gyro = [0.001 * k as f64, 0.0, 0.1];
            w.write(0, ns, &encode(&imu)).unwrap();
            let mut p = FusedPose::default();
            p.header.stamp_ns = ns;
            p.pose = Pose2d {
                x: 0.001 * k as f64,
                y: -1.0,
                theta: 0.2,
            };
            p.cov[0] = 0.01;
            p.cov[4] = 0.01;
            p.cov[8] = 0.001;
            w.write(1, ns, &encode(&p)).unwrap();
            if k % 50 == 0 {
                let mut s = Particles {
                    total: 100,
                    count: 100,
                    modes: 1,
                    ..Particles::default()
                };
                for (i, h) in s.samples[..100].iter_mut().enumerate() {
                    h.pose = Pose2d {
                        x: p.pose.x + 0.001 * i as f64,
                        ..p.pose
                    };
                    h.weight = 0.01;
                }
                s.header.stamp_ns = ns;
                w.write(2, ns, &encode(&s)).unwrap();
            }
            if k % 500 == 0 {
                let mut h = Health::default();
                h.set_service("fusion");
                h.header.stamp_ns = ns;
                h.cpu_ns = k * 1_000_000;
                w.write(3, ns, &encode(&h)).unwrap();
            }
            if k % 125 == 124 {
                w.flush().unwrap();
            }
        }
        let bytes = w.finish().unwrap().into_inner();
        let trace = Trace::from_bytes(&bytes).unwrap();
        assert!(trace.cut.is_none());
        (bytes, trace)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn a_recording_cut_anywhere_reads_up_to_the_cut(at in any::<usize>()) {
        let (bytes, whole) = recording();
        let len = at % bytes.len();
        match Trace::from_bytes(&bytes[..len]) {
            Ok(part) => {
                let cut = part.cut.as_ref().expect("a cut file says so");
                prop_assert!(cut.offset as usize <= len, "{}", cut);
                prop_assert!(cut.what.starts_with("truncated"), "{}", cut);
                prop_assert_eq!(&part.services[..], &whole.services[..part.services.len()]);
                prop_assert_eq!(&part.records[..], &whole.records[..part.records.len()]);
                // past the middle of the file, a good share of it is there
                if len > bytes.len() / 2 {
                    prop_assert!(part.records.len() > whole.records.len() / 4);
                }
            }
            Err(e) => {
                prop_assert!(e.offset as usize <= len, "{}", e);
                // cut inside the 8-byte magic: not an MCAP file at all;
                // after it, a cut before the first channel
                if len < 8 {
                    prop_assert!(e.what.contains("no MCAP magic"), "{}", e);
                } else {
                    prop_assert!(e.what.contains("no channel before it"), "{}", e);
                }
                prop_assert!(len < bytes.len() / 4, "{}: {}", len, e);
            }
        }
    }

    #[test]
    fn a_recording_cut_and_mutated_gives_a_trace_or_an_offset(
        at in any::<usize>(),
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
    ) {
        let (bytes, _) = recording();
        let mut v = bytes[..at % (bytes.len() + 1)].to_vec();
        for (i, x) in flips {
            if !v.is_empty() {
                let n = v.len();
                v[i % n] ^= x | 1;
            }
        }
        match Trace::from_bytes(&v) {
            Ok(t) => {
                if let Some(cut) = &t.cut {
                    prop_assert!(cut.offset as usize <= v.len(), "{}", cut);
                }
                for r in &t.records {
                    prop_assert_eq!(r.payload.len(), t.services[r.service as usize].size as usize);
                }
            }
            Err(e) => {
                prop_assert!(e.offset as usize <= v.len(), "{}", e);
                prop_assert!(!e.what.is_empty());
                let head = format!("trace file, byte {}: ", e.offset);
                prop_assert!(e.to_string().starts_with(&head), "{}", e);
            }
        }
    }
}

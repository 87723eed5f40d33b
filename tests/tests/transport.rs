//! The runtime over real shared memory between two real processes: this test
//! process and `claploc-test-peer`. Every test has its own iceoryx2 prefix
//! and ends with a teardown that checks no `<prefix>*` file is left.

use claploc_integration_tests::{Peer, TestPrefix, field, is_test_sample, test_sample};
use claploc_runtime::admin::{self, NodeLiveness};
use claploc_runtime::{Runtime, Wake, topics};
use std::ops::ControlFlow;
use std::time::Duration;

const PEER: &str = env!("CARGO_BIN_EXE_claploc-test-peer");

fn publisher_peer(prefix: &TestPrefix, name: &str) -> Peer {
    let mut p = Peer::spawn(
        PEER,
        &["publish", "--prefix", prefix.as_str(), "--name", name],
    );
    p.expect("ready");
    p
}

fn subscriber_peer(prefix: &TestPrefix, name: &str) -> Peer {
    let mut p = Peer::spawn(
        PEER,
        &["subscribe", "--prefix", prefix.as_str(), "--name", name],
    );
    p.expect("ready");
    p
}

#[test]
fn samples_arrive_in_order_with_their_content_through_the_event_loop() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("content");
    {
        let rt = Runtime::with_prefix("observer", prefix.as_str()).unwrap();
        let imu = rt.subscriber(&topics::IMU).unwrap();
        let mut peer = publisher_peer(&prefix, "sensor");
        // Paced at 500 Hz, so the loop wakes for (nearly) every sample.
        peer.send("send 200 every_us 2000");
        let mut got = Vec::new();
        let mut ticks = 0;
        rt.run(&[&imu], Some(Duration::from_millis(100)), |w| {
            match w {
                Wake::Input(0) => {
                    imu.drain(|s| got.push(*s)).unwrap();
                }
                Wake::Tick { .. } => ticks += 1,
                Wake::Input(_) | Wake::Readable(_) => unreachable!("one input"),
            }
            // Bound against hanging (200 ticks = 20 s), not a timing check.
            if got.len() >= 200 || ticks > 200 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert_eq!(got.len(), 200, "all samples arrive");
        for (k, s) in got.iter().enumerate() {
            assert_eq!(s.header.seq, k as u64);
            assert!(is_test_sample(s), "sample {k}: {s:?}");
            assert_eq!(s.header.origin_ns, s.header.publish_ns, "a sensor message");
        }
        assert!(
            got.windows(2)
                .all(|w| w[0].header.publish_ns <= w[1].header.publish_ns)
        );
        assert_eq!(imu.drops(), 0);
        assert!(rt.health().cycles() >= 1);
        peer.expect("sent next_seq=200");
        peer.send("exit");
        peer.expect("bye");
        assert!(peer.wait().success());
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

#[test]
fn sequence_gaps_are_counted_as_drops_and_reported_in_health() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("drops");
    {
        let rt = Runtime::with_prefix("observer", prefix.as_str()).unwrap();
        let imu = rt.subscriber(&topics::IMU).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        let mut peer = publisher_peer(&prefix, "sensor");

        peer.send("send 1");
        peer.expect("sent next_seq=1");
        assert_eq!(imu.drain(|_| {}).unwrap(), 1, "the baseline sample");

        // 50 more than the buffer while nobody reads: it keeps the newest.
        let buffer = topics::IMU.qos.subscriber_buffer as u64;
        let n = buffer + 50;
        peer.send(&format!("send {n}"));
        peer.expect(&format!("sent next_seq={}", n + 1));
        let mut seqs = Vec::new();
        imu.drain(|s| seqs.push(s.header.seq)).unwrap();
        assert_eq!(seqs, ((n + 1 - buffer)..(n + 1)).collect::<Vec<u64>>());
        assert_eq!(imu.drops(), 50);

        rt.publish_health(&[&imu]);
        let report = health.latest().unwrap().expect("a health report");
        assert_eq!(report.service_name(), "observer");
        assert_eq!(report.drops, 50);
        assert!(report.rss_bytes > 0);

        peer.send("exit");
        assert!(peer.wait().success());
    }
    assert!(prefix.finish().was_clean());
}

#[test]
fn a_stopped_subscriber_does_not_block_the_publisher() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("sigstop");
    {
        let mut peer = subscriber_peer(&prefix, "stalled");
        let rt = Runtime::with_prefix("sensor", prefix.as_str()).unwrap();
        let imu = rt.publisher(&topics::IMU).unwrap();
        assert_eq!(imu.subscriber_count(), 1);

        // The baseline: the subscriber has seen seq 0.
        imu.publish(&test_sample(0)).unwrap();
        peer.expect("got received=1");

        peer.signal(libc::SIGSTOP);
        // Far more than the subscriber's buffer: with safe overflow every
        // send returns at once, the stalled reader loses its oldest samples.
        for k in 1..=2000 {
            imu.publish(&test_sample(k))
                .expect("publishing never blocks or fails");
        }
        peer.signal(libc::SIGCONT);
        // It wakes for the notifications sent while it was stopped, finds
        // the newest `buffer` samples, and keeps receiving afterwards.
        while field(&peer.expect("got"), "last_seq") != 2000 {}
        imu.publish(&test_sample(2001)).unwrap();
        while field(&peer.expect("got"), "last_seq") != 2001 {}

        peer.signal(libc::SIGTERM);
        let summary = peer.expect("summary");
        assert!(peer.wait().success(), "{summary}");
        let buffer = topics::IMU.qos.subscriber_buffer as u64;
        assert_eq!(field(&summary, "bad"), 0, "{summary}");
        assert_eq!(field(&summary, "received"), 1 + buffer + 1, "{summary}");
        assert_eq!(field(&summary, "drops"), 2000 - buffer, "{summary}");
    }
    assert!(prefix.finish().was_clean());
}

#[test]
fn a_killed_publisher_is_cleaned_up_and_its_restart_publishes_again() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("sigkill");
    {
        let rt = Runtime::with_prefix("supervisor", prefix.as_str()).unwrap();
        let imu = rt.subscriber(&topics::IMU).unwrap();

        let mut peer = publisher_peer(&prefix, "sensor");
        peer.send("send 5");
        peer.expect("sent next_seq=5");
        assert_eq!(imu.drain(|_| {}).unwrap(), 5);
        peer.signal(libc::SIGKILL);
        assert!(!peer.wait().success());

        let nodes = admin::list_nodes(prefix.as_str()).unwrap();
        assert!(
            nodes
                .iter()
                .any(|n| n.name == "sensor" && n.liveness == NodeLiveness::Dead),
            "{nodes:?}"
        );
        assert_eq!(
            imu.publisher_count(),
            1,
            "the dead publisher still holds its slot"
        );

        let report = rt.cleanup_dead_nodes();
        assert_eq!((report.cleaned, report.failed), (1, 0));
        assert_eq!(imu.publisher_count(), 0);
        let nodes = admin::list_nodes(prefix.as_str()).unwrap();
        assert!(
            nodes.iter().all(|n| n.liveness == NodeLiveness::Alive),
            "{nodes:?}"
        );

        // Samples the dead publisher delivered stay readable; none here.
        let mut restarted = publisher_peer(&prefix, "sensor");
        restarted.send("send 5");
        restarted.expect("sent next_seq=5");
        let mut got = Vec::new();
        imu.drain(|s| got.push(*s)).unwrap();
        assert_eq!(got.len(), 5);
        assert!(got.iter().all(is_test_sample));
        assert_eq!(imu.drops(), 0, "a new publisher starts a new baseline");
        restarted.send("exit");
        assert!(restarted.wait().success());
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

#[test]
fn sigterm_exits_cleanly_and_leaves_nothing_stale() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("sigterm");
    {
        let mut peer = subscriber_peer(&prefix, "listener");
        let rt = Runtime::with_prefix("sensor", prefix.as_str()).unwrap();
        let imu = rt.publisher(&topics::IMU).unwrap();
        for k in 0..10 {
            imu.publish(&test_sample(k)).unwrap();
        }
        peer.signal(libc::SIGTERM);
        let summary = peer.expect("summary");
        let status = peer.wait();
        assert!(status.success(), "{status:?}: {summary}");
        assert_eq!(field(&summary, "exit"), libc::SIGTERM as u64, "{summary}");
        assert_eq!(field(&summary, "bad"), 0, "{summary}");

        let nodes = admin::list_nodes(prefix.as_str()).unwrap();
        assert_eq!(nodes.len(), 1, "only this process's node: {nodes:?}");
        assert_eq!(nodes[0].name, "sensor");
        assert_eq!(imu.subscriber_count(), 0, "its subscriber port is gone");
    }
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

//! `claploc view` against real services over real shared memory, with
//! clients that are not claploc's code: the real intake, clap-local,
//! global-verifier and fusion under
//! this test's own prefix, fed by this test process (a robot standing at a
//! known pose: its odometry, a `SET_POSE` reset, the landmark frames it
//! would see), `claploc view` as its own process, and
//!
//! - a tungstenite client speaking `foxglove.sdk.v1` (the Foxglove
//!   WebSocket protocol as the Foxglove SDK's server speaks it): serverInfo,
//!   the advertised channels, the fused pose decoded at the robot's pose,
//!   the detections placed on the map's landmarks, the hypotheses and the
//!   particles as point clouds, the local pile and the verifier's
//!   centroids, each service's CPU time and fusion's latency percentiles,
//!   the reset as a log entry and a marker, bad input answered with a
//!   status and counted;
//! - the Python client `tools/python/view_client.py` (the `websockets`
//!   package from PyPI) when `CLAPLOC_PY` names a Python that has it
//!   (`tools/python/ci_check.sh` runs this test so); with
//!   `CLAPLOC_PY_REQUIRED=1` its absence fails the test.
//!
//! And `claploc view` under a prefix where nothing runs exits 2 at once.

use claploc_integration_tests::{Services, StandingOdometry, TestPrefix, claploc_command};
use claploc_runtime::{Runtime, topics};
use serde_json::{Value, json};
use shared_types::{Landmark, LandmarkFrame, Pose2d, ResetRequest};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(30);
/// Where the test's robot stands.
const POSE: Pose2d = Pose2d {
    x: -2.0,
    y: 1.0,
    theta: 0.3,
};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// The landmark frames a robot at [`POSE`] sees (the map's landmarks
/// within 4 m, in its body frame), published at 40 Hz from a thread.
struct Camera {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Camera {
    fn start(prefix: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let prefix = prefix.to_string();
        let field = rt_config::Config::default().field_dimensions().unwrap();
        let thread = std::thread::spawn(move || {
            let rt = Runtime::with_prefix("camera", &prefix).unwrap();
            let detections = rt.publisher(&topics::DETECTIONS).unwrap();
            let (s, c) = POSE.theta.sin_cos();
            let mut frame = LandmarkFrame::default();
            for l in &field.landmark_map().landmarks {
                let (dx, dy) = (l.x - POSE.x, l.y - POSE.y);
                if dx.hypot(dy) < 4.0 {
                    frame.push(Landmark {
                        label: l.label as u8,
                        confidence: 1.0,
                        x: c * dx + s * dy,
                        y: -s * dx + c * dy,
                        ..Landmark::default()
                    });
                }
            }
            assert!(frame.count >= 3, "the robot sees {} landmarks", frame.count);
            let start = Instant::now();
            while !flag.load(Ordering::Relaxed) {
                frame.header.stamp_ns = start.elapsed().as_nanos() as u64 + 1;
                detections.publish(&frame).unwrap();
                std::thread::sleep(Duration::from_millis(25));
            }
        });
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Camera {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// `claploc view` on a free port; its address from its first line.
fn start_view(prefix: &str) -> (Child, String, std::thread::JoinHandle<Vec<String>>) {
    let mut child = claploc_command()
        .args([
            "view",
            "--prefix",
            prefix,
            "--address",
            "127.0.0.1:0",
            "--wait",
            "20",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start claploc view");
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines
        .next()
        .expect("a line from claploc view")
        .expect("UTF-8");
    let addr = first
        .split("ws://")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap_or_else(|| panic!("no address in {first:?}"))
        .to_string();
    // the rest of its output, for the end
    let rest = std::thread::spawn(move || lines.map_while(Result::ok).collect());
    (child, addr, rest)
}

fn connect(addr: &str) -> Ws {
    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (ws, resp) = tungstenite::connect(req).expect("connect to claploc view");
    assert_eq!(
        resp.headers().get("Sec-WebSocket-Protocol").unwrap(),
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(t) = ws.get_ref() {
        t.set_read_timeout(Some(WAIT)).unwrap();
    }
    ws
}

/// Reads until every topic of `want` has sent a message (subscribing to
/// each advertised channel); the first message of each topic, and the
/// statuses seen.
fn collect(ws: &mut Ws, want: &[&str]) -> (std::collections::HashMap<String, Value>, Vec<Value>) {
    let deadline = Instant::now() + WAIT;
    let mut topics = std::collections::HashMap::new(); // channel id -> topic
    let mut first = std::collections::HashMap::new();
    let mut statuses = Vec::new();
    let mut next_sub = 1u32;
    let mut subs = std::collections::HashMap::new();
    while !want.iter().all(|t| first.contains_key(*t)) {
        assert!(
            Instant::now() < deadline,
            "only {:?} of {want:?} in time",
            first.keys().collect::<Vec<_>>()
        );
        match ws.read().expect("a message") {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                match v["op"].as_str() {
                    Some("advertise") => {
                        let mut list = Vec::new();
                        for c in v["channels"].as_array().unwrap() {
                            let id = c["id"].as_u64().unwrap() as u32;
                            topics.insert(id, c["topic"].as_str().unwrap().to_string());
                            subs.insert(next_sub, id);
                            list.push(json!({"id": next_sub, "channelId": id}));
                            next_sub += 1;
                        }
                        ws.send(Message::text(
                            json!({"op": "subscribe", "subscriptions": list}).to_string(),
                        ))
                        .unwrap();
                    }
                    Some("status") => statuses.push(v),
                    _ => {}
                }
            }
            Message::Binary(b) => {
                assert_eq!(b[0], 1);
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let topic = &topics[&subs[&sub]];
                let v: Value = serde_json::from_slice(&b[13..]).unwrap();
                first.entry(topic.clone()).or_insert(v);
            }
            _ => {}
        }
    }
    (first, statuses)
}

#[test]
fn the_view_serves_real_services_to_foxglove_clients() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("view");
    let p = prefix.as_str().to_string();
    {
        let services = Services::start(&["intake", "clap-local", "global-verifier", "fusion"], &p);
        let odometry = StandingOdometry::start(&p);
        let camera = Camera::start(&p);
        let rt = Runtime::with_prefix("view-test", &p).unwrap();
        let reset = rt.publisher(&topics::RESET).unwrap();
        let (mut view, addr, rest) = start_view(&p);
        // place the robot (again, until the view shows it: fusion's reset
        // reader may connect after the first)
        let mut ws = connect(&addr);
        let info = loop {
            if let Message::Text(t) = ws.read().unwrap() {
                break serde_json::from_str::<Value>(t.as_str()).unwrap();
            }
        };
        assert_eq!(info["op"], "serverInfo");
        assert_eq!(info["metadata"]["prefix"], p.as_str());
        let deadline = Instant::now() + WAIT;
        let mut pose;
        let mut first;
        loop {
            reset
                .publish(&ResetRequest::set_pose(POSE, [0.01, 0.01, 0.01]))
                .unwrap();
            std::thread::sleep(Duration::from_millis(200));
            let mut c = connect(&addr);
            (first, _) = collect(
                &mut c,
                &[
                    "/foxglove/field",
                    "/foxglove/pose",
                    "/foxglove/pose_status",
                    "/foxglove/pose_uncertainty",
                    "/foxglove/detections",
                    "/foxglove/log",
                    "/foxglove/health/fusion",
                    "/foxglove/health/intake",
                    "/foxglove/health/clap-local",
                    "/foxglove/health/global-verifier",
                    "/foxglove/hypotheses",
                    "/foxglove/local_estimate",
                    "/foxglove/local_support",
                    "/foxglove/global_estimate",
                    "/foxglove/global_support",
                    "/foxglove/particles",
                ],
            );
            pose = first["/foxglove/pose"].clone();
            let x = pose["pose"]["position"]["x"].as_f64().unwrap();
            if (x - POSE.x).abs() < 0.1 {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the pose never showed the reset: {pose}"
            );
        }
        assert_eq!(pose["frame_id"], "field");
        let y = pose["pose"]["position"]["y"].as_f64().unwrap();
        assert!((y - POSE.y).abs() < 0.1, "{pose}");
        let q = &pose["pose"]["orientation"];
        let theta = 2.0 * q["z"].as_f64().unwrap().atan2(q["w"].as_f64().unwrap());
        assert!((theta - POSE.theta).abs() < 0.1, "{pose}");
        assert!(
            first["/foxglove/log"]["message"]
                .as_str()
                .unwrap()
                .contains("reset"),
            "{}",
            first["/foxglove/log"]
        );
        // a reset once the view follows fusion's reset count: a marker
        // that expires (the newest, replayed to a new subscriber)
        reset
            .publish(&ResetRequest::set_pose(POSE, [0.01, 0.01, 0.01]))
            .unwrap();
        let (events, _) = collect(&mut connect(&addr), &["/foxglove/events"]);
        let e = &events["/foxglove/events"]["entities"][0];
        let label = e["texts"][0]["text"].as_str().unwrap();
        assert!(
            label.starts_with("reset ") || label.starts_with("merge "),
            "{e}"
        );
        assert_eq!(e["lifetime"]["sec"], 10, "{e}");
        assert_eq!(first["/foxglove/health/fusion"]["service"], "fusion");
        let cpu = first["/foxglove/health/fusion"]["cpu_s"].as_f64().unwrap();
        assert!(
            cpu > 0.0,
            "fusion used no CPU? {}",
            first["/foxglove/health/fusion"]
        );
        let h = &first["/foxglove/health/fusion"];
        assert!(h["latency_count"].is_u64(), "{h}");
        if h["latency_count"].as_u64().unwrap() > 0 {
            let (p50, max) = (h["latency_p50_ms"].as_f64(), h["latency_max_ms"].as_f64());
            assert!(p50.unwrap() <= max.unwrap(), "{h}");
        }
        // the point clouds: the frame's hypotheses and fusion's particles
        for t in ["/foxglove/hypotheses", "/foxglove/particles"] {
            let c = &first[t];
            assert_eq!(c["frame_id"], "field", "{t}");
            assert_eq!(c["point_stride"], 20, "{t}");
            assert!(!c["data"].as_str().unwrap().is_empty(), "{t}: no points");
        }
        assert!(
            first["/foxglove/local_support"]["total"].as_u64().unwrap() > 0,
            "{}",
            first["/foxglove/local_support"]
        );
        assert!(first["/foxglove/global_support"]["pooled"].is_u64());
        // the detections sit on the map's landmarks (the robot is where
        // fusion says): every sphere matched, full colour
        let spheres = first["/foxglove/detections"]["entities"][0]["spheres"]
            .as_array()
            .unwrap()
            .clone();
        assert!(spheres.len() >= 3, "{spheres:?}");
        for sp in &spheres {
            assert_eq!(sp["color"]["a"], 1.0, "an unmatched detection: {sp}");
        }

        // bad input on the first connection: answered, counted, still served
        ws.send(Message::text("{oops")).unwrap();
        ws.send(Message::text(
            json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 4242}]}).to_string(),
        ))
        .unwrap();
        let mut statuses = Vec::new();
        let deadline = Instant::now() + WAIT;
        while statuses.len() < 2 {
            assert!(Instant::now() < deadline, "no status answers");
            if let Message::Text(t) = ws.read().unwrap() {
                let v: Value = serde_json::from_str(t.as_str()).unwrap();
                if v["op"] == "status" {
                    statuses.push(v["message"].as_str().unwrap().to_string());
                }
            }
        }
        assert!(statuses[0].contains("Invalid message"), "{statuses:?}");
        assert!(statuses[1].contains("4242"), "{statuses:?}");

        // the independent Python client (websockets from PyPI)
        match std::env::var("CLAPLOC_PY") {
            Ok(py) => {
                let script = concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/../tools/python/view_client.py"
                );
                let out = std::process::Command::new(&py)
                    .args([
                        script,
                        "--url",
                        &format!("ws://{addr}"),
                        "--expect",
                        "/foxglove/field,/foxglove/pose,/foxglove/pose_status,/foxglove/detections,/foxglove/hypotheses,/foxglove/local_estimate,/foxglove/local_support,/foxglove/global_estimate,/foxglove/global_support,/foxglove/particles,/foxglove/health/fusion",
                        "--timeout",
                        "20",
                    ])
                    .output()
                    .expect("run the Python client");
                let text = format!(
                    "{}{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
                assert!(out.status.success(), "view_client.py: {text}");
                assert!(text.contains("view_client: ok"), "{text}");
                eprintln!("{text}");
            }
            Err(_) => {
                assert!(
                    std::env::var("CLAPLOC_PY_REQUIRED").is_err(),
                    "CLAPLOC_PY_REQUIRED is set but CLAPLOC_PY is not"
                );
                eprintln!(
                    "the Python client was not run: set CLAPLOC_PY to a Python with websockets (tools/python/ci_check.sh does)"
                );
            }
        }
        drop(ws);

        // SIGTERM: the view stops cleanly and reports what it counted
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(view.id() as i32, libc::SIGTERM) };
        let status = view.wait().unwrap();
        assert_eq!(status.code(), Some(0), "claploc view: {status}");
        let tail = rest.join().unwrap().join("\n");
        assert!(tail.contains("bad client messages"), "{tail}");
        assert!(!tail.contains(" 0 bad client messages"), "{tail}");
        drop((camera, odometry, reset, rt));
        let statuses = services.stop();
        for (name, s) in statuses {
            assert_eq!(s.code(), Some(0), "{name}: {s}");
        }
    }
    prefix.finish();
}

#[test]
fn the_view_refuses_a_prefix_where_nothing_runs() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("view_none");
    let out = claploc_command()
        .args([
            "view",
            "--prefix",
            prefix.as_str(),
            "--address",
            "127.0.0.1:0",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("claploc view: nothing runs under prefix") && err.contains(prefix.as_str()),
        "{err}"
    );
    prefix.finish();
}

//! The view's channels, made from claploc messages.

use super::pose::ELLIPSE_SIGMAS;
use super::*;
use rt_config::FieldDimensions;
use serde_json::Value;
use shared_types::{
    Calibration, FusedPose, GlobalEstimate, Health, Hypotheses, Hypothesis, Label, LandmarkFrame,
    LocalEstimate, Particles, Pose2d, ResetRequest, pose_status,
};
use shared_types::{Landmark, MAX_LANDMARKS};

fn json_of(b: &[u8]) -> Value {
    serde_json::from_slice(b).unwrap()
}

fn field() -> FieldDimensions {
    rt_config::Config::default().field_dimensions().unwrap()
}

fn fused(stamp: u64, x: f64, y: f64, theta: f64) -> FusedPose {
    let mut m = FusedPose::default();
    m.header.stamp_ns = stamp;
    m.pose = Pose2d { x, y, theta };
    m.cov = [0.04, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0025];
    m.status = pose_status::LOCALIZED;
    m
}

fn collect(view: &mut View, input: Input<'_>, ns: u64) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    let topics: Vec<String> = view.channels().iter().map(|c| c.topic.clone()).collect();
    view.on(input, ns, &mut |id, b| {
        out.push((topics[id].clone(), json_of(&b)))
    });
    out
}

#[test]
fn channels_follow_the_sources() {
    let all = View::new(&field(), Sources::ALL);
    let topics: Vec<&str> = all.channels().iter().map(|c| c.topic.as_str()).collect();
    assert_eq!(topics[0], FIELD_TOPIC);
    for t in [
        POSE_TOPIC,
        TRUTH_TOPIC,
        UNCERTAINTY_TOPIC,
        STATUS_TOPIC,
        DETECTIONS_TOPIC,
        LOG_TOPIC,
        HYPOTHESES_TOPIC,
        LOCAL_TOPIC,
        LOCAL_SUPPORT_TOPIC,
        GLOBAL_TOPIC,
        GLOBAL_SUPPORT_TOPIC,
        PARTICLES_TOPIC,
        CALIBRATION_TOPIC,
    ] {
        assert!(topics.contains(&t), "{t}");
    }
    assert!(topics.contains(&"/foxglove/health/fusion"));
    assert!(topics.iter().all(|t| t.starts_with(VIEW_PREFIX)));
    let truth_only = View::new(
        &field(),
        Sources::of_services(["claploc/truth", "claploc/imu"]),
    );
    let t: Vec<&str> = truth_only
        .channels()
        .iter()
        .map(|c| c.topic.as_str())
        .collect();
    assert_eq!(t, [FIELD_TOPIC, TRUTH_TOPIC]);
}

#[test]
fn a_pose_gives_pose_status_and_ellipse_at_their_rates() {
    let mut v = View::new(&field(), Sources::ALL);
    let mut topics = Vec::new();
    // 1 s of poses at 500 Hz
    for k in 0..500u64 {
        let ns = 1_000_000_000 + k * 2_000_000;
        for (t, _) in collect(&mut v, Input::Pose(&fused(ns, 1.0, 2.0, 0.5)), ns) {
            topics.push(t);
        }
    }
    let n = |t: &str| topics.iter().filter(|x| *x == t).count();
    assert_eq!(n(POSE_TOPIC), 50);
    assert_eq!(n(STATUS_TOPIC), 10);
    assert_eq!(n(UNCERTAINTY_TOPIC), 10);
    let out = collect(
        &mut v,
        Input::Pose(&fused(3_000_000_000, 1.0, 2.0, 0.5)),
        3_000_000_000,
    );
    let status = &out.iter().find(|(t, _)| t == STATUS_TOPIC).unwrap().1;
    assert_eq!(status["status"], "localized");
    assert!((status["std_x"].as_f64().unwrap() - 0.2).abs() < 1e-12);
    let scene = &out.iter().find(|(t, _)| t == UNCERTAINTY_TOPIC).unwrap().1;
    let pts = scene["entities"][0]["lines"][0]["points"]
        .as_array()
        .unwrap();
    // the ellipse's x half-axis: 2.45 sigma of 0.2 m around x = 1
    let max_x = pts
        .iter()
        .map(|p| p["x"].as_f64().unwrap())
        .fold(f64::MIN, f64::max);
    assert!(
        (max_x - (1.0 + ELLIPSE_SIGMAS * 0.2)).abs() < 1e-9,
        "{max_x}"
    );
    assert_eq!(scene["entities"][0]["texts"][0]["text"], "localized");
}

#[test]
fn detections_sit_under_the_pose_of_their_frame() {
    let f = field();
    let mut v = View::new(&f, Sources::ALL);
    // no pose yet: nothing
    let mut frame = LandmarkFrame::default();
    let target = f
        .landmark_map()
        .landmarks
        .iter()
        .find(|l| l.label == Label::X)
        .copied()
        .unwrap();
    // the robot at (tx - 1, ty) facing +x sees the X one metre ahead,
    // and a false T two metres to its left
    frame.push(Landmark {
        label: Label::X as u8,
        confidence: 1.0,
        x: 1.0,
        y: 0.0,
        ..Default::default()
    });
    frame.push(Landmark {
        label: Label::T as u8,
        confidence: 1.0,
        x: 0.0,
        y: 2.0,
        ..Default::default()
    });
    frame.header.stamp_ns = 5_000;
    assert!(collect(&mut v, Input::Landmarks(&frame), 6_000).is_empty());
    let _ = collect(
        &mut v,
        Input::Pose(&fused(4_000, target.x - 1.0, target.y, 0.0)),
        4_000,
    );
    // a later pose far away must not be used for the frame
    let _ = collect(&mut v, Input::Pose(&fused(9_000, 0.0, 0.0, 2.0)), 9_000);
    let out = collect(&mut v, Input::Landmarks(&frame), 9_500);
    assert_eq!(out.len(), 1);
    let e = &out[0].1["entities"][0];
    assert_eq!(out[0].0, DETECTIONS_TOPIC);
    let s = e["spheres"].as_array().unwrap();
    assert_eq!(s.len(), 2);
    let x = s[0]["pose"]["position"]["x"].as_f64().unwrap();
    assert!((x - target.x).abs() < 1e-9);
    assert_eq!(s[0]["color"]["a"], 1.0, "the X matches the map");
    assert_eq!(s[1]["color"]["a"], 0.4, "the false T does not");
    assert_eq!(e["texts"][0]["text"], "T?");
    // a full frame of garbage never panics
    let mut bad = LandmarkFrame {
        count: u32::MAX,
        ..Default::default()
    };
    for l in &mut bad.landmarks[..MAX_LANDMARKS] {
        *l = Landmark {
            label: 200,
            x: f64::NAN,
            y: 1e308,
            ..Default::default()
        };
    }
    let out = collect(&mut v, Input::Landmarks(&bad), 10_000);
    assert_eq!(
        out[0].1["entities"][0]["spheres"].as_array().unwrap().len(),
        0
    );
}

#[test]
fn resets_and_health_are_logged_and_plotted() {
    let mut v = View::new(&field(), Sources::ALL);
    let r = ResetRequest::candidates(
        &[
            Pose2d {
                x: -3.0,
                y: 2.0,
                theta: 0.0,
            },
            Pose2d {
                x: -3.0,
                y: -2.0,
                theta: 0.0,
            },
        ],
        [0.0; 3],
    );
    let out = collect(&mut v, Input::Reset(&r), 7);
    assert_eq!(out[0].0, LOG_TOPIC);
    let m = out[0].1["message"].as_str().unwrap();
    assert!(m.contains("set_pose") && m.contains(" or "), "{m}");
    let mut p = fused(1, 0.0, 0.0, 0.0);
    let _ = collect(&mut v, Input::Pose(&p), 1);
    p.resets = 1;
    let out = collect(&mut v, Input::Pose(&p), 2);
    assert!(
        out.iter()
            .any(|(t, j)| t == LOG_TOPIC && j["message"].as_str().unwrap().contains("reset 1"))
    );
    let mut h = Health::default();
    h.set_service("clap-local");
    h.rejected[0] = 2;
    h.rejected[3] = 3;
    h.worst_cycle_ns = 1_500_000;
    let out = collect(&mut v, Input::Health(&h), 3);
    assert_eq!(out[0].0, "/foxglove/health/clap-local");
    assert_eq!(out[0].1["rejected"], 5);
    assert_eq!(out[0].1["worst_cycle_ms"], 1.5);
    h.set_service("intruder");
    assert!(collect(&mut v, Input::Health(&h), 4).is_empty());
    assert_eq!(v.other_health(), 1);
}

#[test]
fn resets_and_merges_are_told_apart_logged_and_marked() {
    let mut v = View::new(&field(), Sources::ALL);
    let s = 1_000_000_000u64;
    let _ = collect(&mut v, Input::Pose(&fused(1, 1.0, 1.0, 0.0)), s);
    // a request, then fusion's count goes up: a reset
    let r = ResetRequest::set_pose(
        Pose2d {
            x: -3.0,
            y: 2.0,
            theta: 0.5,
        },
        [0.01; 3],
    );
    let _ = collect(&mut v, Input::Reset(&r), 2 * s);
    let mut p = fused(2, -3.0, 2.0, 0.5);
    p.resets = 1;
    let out = collect(&mut v, Input::Pose(&p), 2 * s + 10_000_000);
    let log = &out.iter().find(|(t, _)| t == LOG_TOPIC).unwrap().1;
    let m = log["message"].as_str().unwrap();
    assert!(
        m.starts_with("reset (fusion's reset 1): on request (set_pose)"),
        "{m}"
    );
    assert!(m.contains("moved 4.12 m"), "{m}");
    let e = &out.iter().find(|(t, _)| t == EVENTS_TOPIC).unwrap().1["entities"][0];
    assert_eq!(e["id"], "event-1");
    assert_eq!(e["texts"][0]["text"], "reset 1");
    assert_eq!(e["lifetime"]["sec"], EVENT_LIFETIME_S);
    assert_eq!(e["frame_locked"], false);
    assert_eq!(e["arrows"][0]["pose"]["position"]["x"], -3.0);
    // the jump from the pose before
    let pts = &e["lines"][0]["points"];
    assert_eq!(
        (pts[0]["x"].clone(), pts[1]["x"].clone()),
        (1.0.into(), (-3.0).into())
    );
    // no request: the verifier's answer re-anchored the particles, a merge
    let mut q = fused(3, -3.5, 2.0, 0.5);
    q.resets = 2;
    let out = collect(&mut v, Input::Pose(&q), 5 * s);
    let m = out.iter().find(|(t, _)| t == LOG_TOPIC).unwrap().1["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        m.starts_with("merge (fusion's reset 2): the verifier's centroid"),
        "{m}"
    );
    let e = &out.iter().find(|(t, _)| t == EVENTS_TOPIC).unwrap().1["entities"][0];
    assert_eq!(
        (e["id"].clone(), e["texts"][0]["text"].clone()),
        ("event-2".into(), "merge 2".into())
    );
    // a request older than the window is not the cause
    let _ = collect(&mut v, Input::Reset(&r), 6 * s);
    let mut c = fused(4, -3.0, 2.0, 0.5);
    c.resets = 3;
    c.status = pose_status::LOCALIZED;
    let out = collect(&mut v, Input::Pose(&c), 6 * s + REQUEST_WINDOW_NS + 1);
    let e = &out.iter().find(|(t, _)| t == EVENTS_TOPIC).unwrap().1["entities"][0];
    assert_eq!(e["texts"][0]["text"], "merge 3");
    // after undecided candidates, the verifier decides
    let mut d = fused(5, -3.0, 2.0, 0.5);
    d.status = pose_status::CANDIDATES;
    let _ = collect(&mut v, Input::Pose(&d), 8 * s);
    d.resets = 4;
    d.status = pose_status::LOCALIZED;
    let out = collect(&mut v, Input::Pose(&d), 9 * s);
    let m = out.iter().find(|(t, _)| t == LOG_TOPIC).unwrap().1["message"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        m.contains("merge") && m.contains("decided between the candidates"),
        "{m}"
    );
    // the same count again: nothing
    let out = collect(&mut v, Input::Pose(&d), 10 * s);
    assert!(out.iter().all(|(t, _)| t != LOG_TOPIC && t != EVENTS_TOPIC));
}

#[test]
fn health_carries_its_services_latency_percentiles_since_its_previous_report() {
    let mut v = View::new(&field(), Sources::ALL);
    for k in 1..=100u64 {
        let mut p = fused(k, 0.0, 0.0, 0.0);
        p.header.origin_ns = 1_000_000 * k;
        p.header.publish_ns = p.header.origin_ns + k * 100_000; // 0.1 .. 10 ms
        let _ = collect(&mut v, Input::Pose(&p), p.header.publish_ns);
    }
    let mut h = Health::default();
    h.set_service("fusion");
    h.header.stamp_ns = 1;
    let out = collect(&mut v, Input::Health(&h), 1);
    let j = &out[0].1;
    assert_eq!(j["latency_count"], 100);
    assert_eq!(j["latency_max_ms"], 10.0);
    let p50 = j["latency_p50_ms"].as_f64().unwrap();
    let p99 = j["latency_p99_ms"].as_f64().unwrap();
    assert!((5.0..=5.0 * 1.125).contains(&p50), "{j}");
    assert!((9.9..=10.0).contains(&p99), "{j}");
    // another service's report has its own (empty) window
    h.set_service("intake");
    let out = collect(&mut v, Input::Health(&h), 2);
    assert_eq!(out[0].1["latency_count"], 0);
    assert!(out[0].1["latency_p50_ms"].is_null());
    // and fusion's next report starts over
    h.set_service("fusion");
    let out = collect(&mut v, Input::Health(&h), 3);
    assert_eq!(out[0].1["latency_count"], 0);
}

#[test]
fn a_pose_that_is_not_finite_writes_no_number_json_cannot_hold() {
    let mut v = View::new(&field(), Sources::ALL);
    let mut p = fused(1, f64::NAN, 0.0, 0.0);
    p.cov[0] = f64::INFINITY;
    let out = collect(&mut v, Input::Pose(&p), 1);
    let topics: Vec<&str> = out.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(topics, [STATUS_TOPIC]);
    assert!(out[0].1["x"].is_null() && out[0].1["std_x"].is_null());
}

/// Standard base64 decoding, for the point clouds' data.
fn unbase64(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let mut out = Vec::new();
    for q in s.as_bytes().chunks(4) {
        let pad = q.iter().filter(|&&c| c == b'=').count();
        let n = q
            .iter()
            .map(|&c| if c == b'=' { 0 } else { u32::from(value(c)) })
            .fold(0u32, |a, v| (a << 6) | v);
        out.extend_from_slice(&n.to_be_bytes()[1..4 - pad]);
    }
    out
}

/// The point cloud's points, each its float32 fields.
fn points(cloud: &Value) -> Vec<Vec<f32>> {
    let stride = cloud["point_stride"].as_u64().unwrap() as usize;
    let data = unbase64(cloud["data"].as_str().unwrap());
    assert_eq!(data.len() % stride, 0);
    data.chunks(stride)
        .map(|p| {
            p.chunks(4)
                .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
                .collect()
        })
        .collect()
}

#[test]
fn base64_is_the_standard_one() {
    for (raw, enc) in [
        (&b""[..], ""),
        (b"f", "Zg=="),
        (b"fo", "Zm8="),
        (b"foo", "Zm9v"),
        (b"foobar", "Zm9vYmFy"),
        (&[0xff, 0xfe, 0x00][..], "//4A"),
    ] {
        assert_eq!(super::json::base64(raw), enc);
        assert_eq!(unbase64(enc), raw);
    }
}

fn weighted(x: f64, y: f64, theta: f64, weight: f64) -> Hypothesis {
    Hypothesis {
        pose: Pose2d { x, y, theta },
        weight,
    }
}

#[test]
fn hypotheses_and_particles_are_point_clouds_with_heading_and_weight() {
    let mut v = View::new(&field(), Sources::ALL);
    let mut h = Hypotheses::empty();
    h.poses[0] = weighted(1.5, -2.0, 0.25, 3.0);
    h.poses[1] = weighted(f64::NAN, 0.0, 0.0, 1.0);
    h.poses[2] = weighted(-4.0, 1.0, -3.0, 0.5);
    h.count = 3;
    let out = collect(&mut v, Input::Hypotheses(&h), 1_000);
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].0, HYPOTHESES_TOPIC);
    let c = &out[0].1;
    assert_eq!(c["frame_id"], FRAME);
    let names: Vec<&str> = c["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["x", "y", "z", "theta", "weight"]);
    let p = points(c);
    assert_eq!(p.len(), 2, "the NaN one is left out");
    assert_eq!(p[0], [1.5, -2.0, 0.03, 0.25, 3.0]);
    assert_eq!(p[1][0], -4.0);
    // at most STATUS_HZ: the next frame 50 ms later is skipped
    assert!(collect(&mut v, Input::Hypotheses(&h), 50_001_000).is_empty());
    assert_eq!(collect(&mut v, Input::Hypotheses(&h), 100_001_000).len(), 1);
    // a hostile count is clamped, never a panic
    h.count = u32::MAX;
    let out = collect(&mut v, Input::Hypotheses(&h), 300_000_000);
    assert_eq!(points(&out[0].1).len(), shared_types::MAX_HYPOTHESES - 1);

    let mut particles = Particles {
        total: 100,
        count: 2,
        modes: 1,
        ..Particles::default()
    };
    particles.samples[0] = weighted(0.5, 0.5, 1.0, 0.01);
    particles.samples[1] = weighted(0.6, 0.4, 1.1, 0.02);
    let out = collect(&mut v, Input::Particles(&particles), 7);
    assert_eq!(out[0].0, PARTICLES_TOPIC);
    let p = points(&out[0].1);
    assert_eq!(p.len(), 2);
    assert_eq!(p[1], [0.6, 0.4, 0.06, 1.1, 0.02]);
}

#[test]
fn the_pile_and_the_centroids_are_drawn_and_plotted() {
    let mut v = View::new(&field(), Sources::ALL);
    let mut l = LocalEstimate {
        pose: Pose2d {
            x: 1.0,
            y: 2.0,
            theta: 0.5,
        },
        cov: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.001],
        prior: Pose2d {
            x: 1.1,
            y: 2.1,
            theta: 0.4,
        },
        support: 12,
        total: 30,
        valid: 1,
        observations: 7,
        fitting: 5,
        ..LocalEstimate::default()
    };
    let out = collect(&mut v, Input::Local(&l), 5);
    let topics: Vec<&str> = out.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(topics, [LOCAL_TOPIC, LOCAL_SUPPORT_TOPIC]);
    let e = &out[0].1["entities"][0];
    assert_eq!(e["arrows"].as_array().unwrap().len(), 2, "prior and pile");
    assert_eq!(e["lines"].as_array().unwrap().len(), 1, "the ellipse");
    assert_eq!(e["texts"][0]["text"], "pile 12/30");
    assert_eq!(out[1].1["support"], 12);
    assert_eq!(out[1].1["observations"], 7);
    assert_eq!(out[1].1["fitting"], 5);
    assert_eq!(out[1].1["x"], 1.0);
    l.valid = 0;
    l.pose.x = f64::NAN;
    let out = collect(&mut v, Input::Local(&l), 6);
    let e = &out[0].1["entities"][0];
    assert_eq!(e["arrows"].as_array().unwrap().len(), 1, "the prior only");
    assert_eq!(e["texts"][0]["text"], "no pile 12/30");
    assert!(out[1].1["x"].is_null());

    let g = GlobalEstimate {
        centroids: [
            Pose2d {
                x: -2.0,
                y: 1.0,
                theta: 0.0,
            },
            Pose2d {
                x: 2.0,
                y: -1.0,
                theta: std::f64::consts::PI,
            },
        ],
        support: [40, 38],
        chosen: 1,
        pooled: 90,
        valid: 1,
        prior_support: 37,
        ..GlobalEstimate::default()
    };
    let out = collect(&mut v, Input::Global(&g), 8);
    let topics: Vec<&str> = out.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(topics, [GLOBAL_TOPIC, GLOBAL_SUPPORT_TOPIC]);
    let e = &out[0].1["entities"][0];
    assert_eq!(e["arrows"][1]["color"]["a"], 1.0, "the chosen one bright");
    assert_eq!(e["arrows"][0]["color"]["a"], 0.35);
    assert_eq!(e["texts"][1]["text"], "centroid 1: 38 (chosen)");
    assert_eq!(
        (
            out[1].1["support_0"].as_u64(),
            out[1].1["prior_support"].as_u64()
        ),
        (Some(40), Some(37))
    );
}

#[test]
fn health_plots_the_cpu_share_since_the_previous_report() {
    let mut v = View::new(&field(), Sources::ALL);
    let mut h = Health::default();
    h.set_service("fusion");
    h.header.stamp_ns = 1_000_000_000;
    h.cpu_ns = 300_000_000;
    let out = collect(&mut v, Input::Health(&h), 1);
    assert!(out[0].1["cpu_percent"].is_null(), "no previous report");
    assert_eq!(out[0].1["cpu_s"], 0.3);
    h.header.stamp_ns = 3_000_000_000;
    h.cpu_ns = 400_000_000;
    let out = collect(&mut v, Input::Health(&h), 2);
    let pct = out[0].1["cpu_percent"].as_f64().unwrap();
    assert!((pct - 5.0).abs() < 1e-9, "{pct}");
    // another service keeps its own
    h.set_service("inekf");
    assert!(collect(&mut v, Input::Health(&h), 3)[0].1["cpu_percent"].is_null());
    // a restarted process (its CPU time went back) has no share
    h.set_service("fusion");
    h.header.stamp_ns = 4_000_000_000;
    h.cpu_ns = 1_000;
    assert!(collect(&mut v, Input::Health(&h), 4)[0].1["cpu_percent"].is_null());
}

#[test]
fn the_calibration_is_plotted_in_readable_units() {
    let mut v = View::new(&field(), Sources::ALL);
    let c = Calibration {
        applied: [1.02, 0.01, 0.03, 0.8],
        applied_std: [0.005, 0.002, 0.004, 0.01],
        estimate: [1.03, 0.0, 0.0, 0.0],
        sigma_factor: 1.2,
        frames_used: 400,
        status: shared_types::calibration_status::ENABLED
            | shared_types::calibration_status::SCALE_LEARNED,
        ..Calibration::default()
    };
    let out = collect(&mut v, Input::Calibration(&c), 9);
    assert_eq!(out[0].0, CALIBRATION_TOPIC);
    let j = &out[0].1;
    assert_eq!(j["status"], "enabled,scale-learned");
    assert_eq!(j["range_scale"], 1.02);
    assert!((j["bearing_offset_deg"].as_f64().unwrap() - 0.01f64.to_degrees()).abs() < 1e-12);
    assert!((j["latency_ms"].as_f64().unwrap() - 30.0).abs() < 1e-9);
    assert_eq!(j["estimate_range_scale"], 1.03);
    assert!(j["estimate_latency_ms"].is_null(), "not learned");
    assert_eq!(j["tilt_per_m"], 0.8);
    assert!(j["estimate_tilt_per_m"].is_null(), "not learned");
    assert_eq!(j["frames_used"], 400);
}

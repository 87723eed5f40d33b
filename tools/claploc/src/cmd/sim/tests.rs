use super::*;
use crate::cmd::parse_args;
use claploc_sim::{KidnapTarget, TrajectoryKind};

fn parse(args: &[&str]) -> Args {
    let mut v = vec!["sim"];
    v.extend_from_slice(args);
    parse_args(&v).unwrap()
}

#[test]
fn defaults_are_the_library_defaults() {
    let a = parse(&["--out", "x.jsonl"]);
    let o = a.options();
    let d = SimOptions::default();
    assert_eq!(o.fov.to_degrees().round(), 110.0);
    assert!((o.head_pan_amplitude - d.head_pan_amplitude).abs() < 1e-12);
    assert_eq!(
        SimOptions {
            fov: d.fov,
            head_pan_amplitude: d.head_pan_amplitude,
            ..o
        },
        d
    );
}

#[test]
fn flags_reach_the_options() {
    let a = parse(&[
        "--out",
        "x.jsonl",
        "--trajectory",
        "kidnap",
        "--kidnap-to",
        "same-half",
        "--noise",
        "paper-real",
        "--outlier-ratio",
        "1.2",
        "--neighbour-field",
        "--bystanders",
        "3",
        "--no-raw-imu",
        "--fall-at",
        "30",
        "--fall-heading-change",
        "-0.5",
        "--max-landmarks",
        "5",
        "--no-initial-pose",
        "--field",
        "kid-size",
    ]);
    let o = a.options();
    assert_eq!(o.trajectory, TrajectoryKind::Kidnap);
    assert_eq!(o.kidnap_target, KidnapTarget::SameHalf);
    assert_eq!(o.noise, VisionNoise::PaperReal);
    assert_eq!(o.outlier_ratio, 1.2);
    assert!(o.neighbour_field && !o.raw_imu && !o.initial_pose);
    assert_eq!(o.bystanders, 3);
    assert_eq!(o.fall_at, Some(30.0));
    assert_eq!(o.fall_heading_change, -0.5);
    assert_eq!(o.max_landmarks, 5);
    assert_eq!(o.field, "kid-size");
}

#[test]
fn output_has_a_short_form_and_the_old_name() {
    for args in [
        ["-o", "x.jsonl"],
        ["--output", "x.jsonl"],
        ["--out", "x.jsonl"],
    ] {
        assert_eq!(parse(&args).output, PathBuf::from("x.jsonl"));
    }
}

#[test]
fn realistic_turns_the_effects_on_and_explicit_flags_override_it() {
    let o = parse(&["-o", "x.jsonl", "--realistic"]).options();
    assert_eq!(o, SimOptions::default().realistic());
    let o = parse(&[
        "-o",
        "x.jsonl",
        "--realistic",
        "--slip-backward",
        "0.1",
        "--noise",
        "uniform",
        "--odom-scale-error",
        "0.02",
        "--other-robots",
        "0",
        "--bearing-offset-deg",
        "-2",
        "--gyro-bias-walk",
        "0.6",
    ])
    .options();
    assert_eq!(o.slip_backward, 0.1);
    assert_eq!(o.noise, VisionNoise::Uniform { amp: 0.5 });
    assert_eq!(o.odom_scale_error, 0.02);
    assert_eq!(o.other_robots, 0);
    assert!((o.bearing_offset + 2f64.to_radians()).abs() < 1e-15);
    assert!((o.gyro_bias_walk - 2.0 * claploc_sim::REALISTIC_GYRO_BIAS_WALK).abs() < 1e-15);
    // the rest of the preset stays
    assert_eq!(o.slip_random, 0.01);
    assert!(o.frame_latency > 0.0);
    // the halves
    let odo = parse(&["-o", "x.jsonl", "--realistic-odometry"]).options();
    assert_eq!(odo, SimOptions::default().realistic_odometry());
    assert_eq!(odo.frame_latency, 0.0);
    let cam = parse(&["-o", "x.jsonl", "--realistic-camera"]).options();
    assert_eq!(cam, SimOptions::default().realistic_camera());
    assert!(!cam.walking_errors());
    // each flag alone
    let one = parse(&["-o", "x.jsonl", "--gyro-scale-error", "0.01,-0.02,0.03"]).options();
    assert_eq!(
        one.gyro_scale_error,
        GyroScale::PerAxis([0.01, -0.02, 0.03])
    );
    assert_eq!(
        SimOptions {
            gyro_scale_error: GyroScale::Typical(0.0),
            ..one
        },
        SimOptions::default()
    );
    let mut v = vec!["sim", "-o", "x.jsonl", "--realistic", "--noiseless"];
    assert!(parse_args::<Args>(&v).is_err());
    v.truncate(3);
    v.extend(["--gyro-scale-error", "0.01,0.02"]);
    let e = parse_args::<Args>(&v).err().unwrap().to_string();
    assert!(e.contains("three comma-separated"), "{e}");
}

#[test]
fn bad_values_name_the_flag() {
    let a = parse(&["--out", "x.jsonl", "--outlier-ratio", "9"]);
    let e = run(a).unwrap_err();
    assert!(e.contains("--outlier-ratio") && e.contains("within"), "{e}");
    let a = parse(&["--out", "x.jsonl", "--fov-deg", "0"]);
    assert!(run(a).unwrap_err().contains("--fov-deg"));
    let a = parse(&["--out", "x.jsonl", "--config", "/nonexistent/c.toml"]);
    assert!(run(a).unwrap_err().contains("/nonexistent/c.toml"));
    let a = parse(&["--out", "x.jsonl", "--frame-latency-jitter", "0.05"]);
    assert!(run(a).unwrap_err().contains("--frame-latency-jitter"));
}

#[test]
fn writes_a_file_the_strict_reader_accepts_and_draws_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.jsonl");
    let svg = dir.path().join("s.svg");
    let (o, s) = (out.to_str().unwrap(), svg.to_str().unwrap());
    let a = parse(&[
        "--out",
        o,
        "--svg",
        s,
        "--duration",
        "12",
        "--outlier-ratio",
        "0.5",
        "--realistic",
    ]);
    let opts = a.options();
    run(a).unwrap();
    let back = scenario::Scenario::load(&out).unwrap();
    assert_eq!(back, claploc_sim::generate(&opts).unwrap());
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
}

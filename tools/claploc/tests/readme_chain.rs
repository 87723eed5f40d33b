//! The README's offline chain through the built binary: `claploc sim` ->
//! `claploc localize --method odometry` -> `claploc eval --json`, and
//! `localize.output_hz` from a `--config` file.

use std::path::Path;
use std::process::Command;

/// Runs the binary; its stdout, or a panic with its stderr.
fn claploc(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(args)
        .output()
        .expect("run claploc");
    assert!(
        out.status.success(),
        "claploc {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_string()
}

/// `localize --method odometry` of `scenario` into `poses`.
fn localize_odometry(scenario: &str, poses: &str) {
    claploc(&[
        "localize",
        "--scenario",
        scenario,
        "--output",
        poses,
        "--method",
        "odometry",
    ]);
}

/// `eval --json` of `poses` against `scenario`, with the 12 stable keys
/// checked present.
fn eval(scenario: &str, poses: &str) -> serde_json::Value {
    let out = claploc(&["eval", "--scenario", scenario, "--poses", poses, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("a JSON report");
    for key in [
        "pos_mae_m",
        "pos_std_m",
        "heading_mae_deg",
        "heading_std_deg",
        "pos_p95_m",
        "pos_max_m",
        "divergence_pct",
        "jumps_any",
        "jumps_both",
        "coverage",
        "output_hz",
        "recovery_s",
    ] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
    v
}

fn number(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} not a number: {v}"))
}

#[test]
fn sim_localize_eval_as_in_the_readme() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, poses) = (path(dir.path(), "c.jsonl"), path(dir.path(), "odo.csv"));
    claploc(&[
        "sim",
        "--out",
        &scenario,
        "--trajectory",
        "c",
        "--noise",
        "paper-real",
        "--duration",
        "20",
        "--no-raw-imu",
    ]);
    localize_odometry(&scenario, &poses);
    let v = eval(&scenario, &poses);
    // 100 Hz odometry records over 20 s, one row each
    assert!((number(&v, "output_hz") - 100.0).abs() < 0.5, "{v}");
    assert!(number(&v, "coverage") > 0.99, "{v}");
    for key in ["pos_mae_m", "pos_std_m", "heading_mae_deg", "pos_p95_m"] {
        let x = number(&v, key);
        assert!(x.is_finite() && x >= 0.0, "{key}: {v}");
    }
    let (mae, p95, max) = (
        number(&v, "pos_mae_m"),
        number(&v, "pos_p95_m"),
        number(&v, "pos_max_m"),
    );
    // dead reckoning drifts, but not by metres in 20 s
    assert!(mae <= p95 && p95 <= max && max < 1.0, "{v}");
    assert!(v["recovery_s"].is_null(), "no kidnap: {v}");
    assert_eq!(v["jumps_any"], 0, "{v}");
}

#[test]
fn localize_writes_rows_at_the_configured_output_rate() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, poses, config) = (
        path(dir.path(), "s.jsonl"),
        path(dir.path(), "p.csv"),
        path(dir.path(), "fast.toml"),
    );
    claploc(&[
        "sim",
        "--out",
        &scenario,
        "--duration",
        "10",
        "--no-raw-imu",
    ]);
    // 100 Hz odometry records: one more row on the 200 Hz grid between two
    std::fs::write(&config, "[localize]\noutput_hz = 200.0\n").unwrap();
    for method in ["odometry", "clap"] {
        claploc(&[
            "localize",
            "--scenario",
            &scenario,
            "--output",
            &poses,
            "--method",
            method,
            "--config",
            &config,
        ]);
        let v = eval(&scenario, &poses);
        assert!(
            (number(&v, "output_hz") - 200.0).abs() < 1.0,
            "{method}: {v}"
        );
        assert!(number(&v, "coverage") > 0.99, "{method}: {v}");
    }
}

/// A write error of `localize --fused` names the fused-pose file, not the
/// poses file (`/dev/full` takes the open and fails every write).
#[test]
fn a_fused_write_error_names_the_fused_file() {
    if !Path::new("/dev/full").exists() {
        eprintln!("skipped: no /dev/full on this system");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (scenario, poses) = (path(dir.path(), "s.jsonl"), path(dir.path(), "p.csv"));
    claploc(&[
        "sim",
        "--output",
        &scenario,
        "--trajectory",
        "c",
        "--duration",
        "4",
        "--seed",
        "2",
    ]);
    let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(["localize", "--scenario", &scenario, "--output", &poses])
        .args(["--method", "clap", "--fused", "/dev/full"])
        .output()
        .expect("run claploc");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("/dev/full"), "{err}");
    assert!(!err.contains("p.csv"), "{err}");
}

#[test]
fn a_reader_that_closes_the_pipe_early_ends_eval_without_a_panic() {
    // `claploc eval ... | head -c 10`: the reader is gone before eval
    // writes; the process ends as a Unix filter does (SIGPIPE), not with a
    // panic in `println!`
    let dir = tempfile::tempdir().unwrap();
    let (scenario, poses) = (path(dir.path(), "s.jsonl"), path(dir.path(), "p.csv"));
    claploc(&["sim", "--out", &scenario, "--duration", "5", "--no-raw-imu"]);
    localize_odometry(&scenario, &poses);
    let mut child = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(["eval", "--scenario", &scenario, "--poses", &poses])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run claploc");
    // close the read end before eval has read its files
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for claploc");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
}

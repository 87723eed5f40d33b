//! `claploc soak`: a short trace (3 s simulated, imported) looped at 10x
//! into services it starts itself; the report has every part and its
//! verdict agrees with the exit status. Also the trace commands around it:
//! import, info, export back to the identical scenario file.

use std::process::Command;

fn claploc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(args)
        .output()
        .expect("run claploc")
}

#[test]
fn soak_reports_every_part_and_gates_on_its_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let out = claploc(&[
        "sim",
        "--out",
        &p("s.jsonl"),
        "--duration",
        "3",
        "--field",
        "kid-size",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = claploc(&[
        "trace",
        "import",
        "--scenario",
        &p("s.jsonl"),
        "--output",
        &p("s.mcap"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = claploc(&["trace", "info", "--trace", &p("s.mcap")]);
    let info = String::from_utf8_lossy(&out.stdout);
    assert!(
        info.contains("claploc/imu") && info.contains("500.0"),
        "{info}"
    );
    let out = claploc(&[
        "trace",
        "export",
        "--trace",
        &p("s.mcap"),
        "--output",
        &p("back.jsonl"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read(p("s.jsonl")).unwrap(),
        std::fs::read(p("back.jsonl")).unwrap(),
        "scenario -> trace -> scenario file is byte-identical"
    );

    let out = claploc(&[
        "soak",
        "--trace",
        &p("s.mcap"),
        "--duration",
        "4",
        "--speed",
        "10",
        "--report-every",
        "2",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stdout.contains("claploc soak:"),
        "no summary:\n{stdout}\n{stderr}"
    );
    for part in [
        "interval latency:",
        "overall latency:",
        "frame -> pose (e2e)",
        "imu -> pose (e2e)",
        "inekf -> fusion",
        "rss start MB",
        "determinism:",
        "each loop starts with SET_POSE",
        "raw iceoryx2 hop in the same run",
        "p99 / raw p99 =",
        "restarts 0",
    ] {
        assert!(stdout.contains(part), "missing {part:?}:\n{stdout}");
    }
    for service in ["intake", "inekf", "clap-local", "global-verifier", "fusion"] {
        assert!(
            stdout.lines().any(|l| l.starts_with(service)),
            "no health row of {service}:\n{stdout}"
        );
    }
    // 3 s of trace at 10x loops about 13 times in 4 s
    let loops: u64 = stdout
        .split(" loops started")
        .next()
        .and_then(|s| s.rsplit(", ").next())
        .and_then(|s| s.trim().parse().ok())
        .expect("loop count");
    assert!(loops >= 5, "{stdout}");
    let pass = stdout.contains("verdict: PASS");
    assert!(pass || stdout.contains("verdict: FAIL ("), "{stdout}");
    assert_eq!(
        out.status.success(),
        pass,
        "exit status follows the verdict"
    );
}

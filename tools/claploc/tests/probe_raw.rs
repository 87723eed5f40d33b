//! `claploc probe --raw`: two real processes, a short run, a JSON report,
//! and nothing of its own prefix left in /dev/shm afterwards.

use std::process::Command;

#[test]
fn raw_probe_reports_both_latencies_and_cleans_up() {
    let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args([
            "probe",
            "--raw",
            "--duration",
            "0.5",
            "--rate",
            "200",
            "--json",
        ])
        .output()
        .expect("run claploc");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    assert_eq!(v["mode"], "raw");
    assert_eq!(v["sent"], 100, "0.5 s at 200 Hz");
    let answered = v["answered"].as_u64().unwrap();
    let drops = v["drops"].as_u64().unwrap();
    assert!(answered > 0 && answered + drops <= 100, "{v}");
    for hop in ["one_hop", "round_trip"] {
        let h = &v[hop];
        assert_eq!(h["count"].as_u64(), Some(answered), "{hop}");
        let (p50, p99, max) = (
            h["p50_us"].as_f64().unwrap(),
            h["p99_us"].as_f64().unwrap(),
            h["max_us"].as_f64().unwrap(),
        );
        assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{hop}: {h}");
    }
    // one lateness per tick: every ping's tick and the grace ticks after
    let late = &v["timer_lateness"];
    assert!(late["count"].as_u64().unwrap() >= 100, "{late}");
    assert!(
        late["p50_us"].as_f64().unwrap() <= late["p99_us"].as_f64().unwrap()
            && late["p99_us"].as_f64().unwrap() <= late["max_us"].as_f64().unwrap(),
        "{late}"
    );
    assert!(
        v["one_hop"]["p50_us"].as_f64() <= v["round_trip"]["p50_us"].as_f64(),
        "one hop is part of the round trip: {v}"
    );
    let prefix = v["prefix"].as_str().unwrap();
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn probe_without_a_stack_says_what_exists() {
    // the pipeline probe under a prefix where nothing runs: refused at once
    // (bad input, exit code 2), with and without --inject
    let prefix = format!("claploc_probe_nostack_{}_", std::process::id());
    for inject in [false, true] {
        let mut args = vec!["probe", "--duration", "5", "--prefix", &prefix];
        if inject {
            args.push("--inject");
        }
        let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
            .args(&args)
            .output()
            .expect("run claploc");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(&format!("nothing runs under prefix {prefix:?}")),
            "{stderr}"
        );
        assert!(
            stderr.contains("claploc run") && stderr.contains("--raw"),
            "{stderr}"
        );
    }
}

#[test]
fn bad_rate_is_refused_before_anything_starts() {
    let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(["probe", "--raw", "--rate", "0"])
        .output()
        .expect("run claploc");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate"));
}

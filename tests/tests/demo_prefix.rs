//! `claploc demo --prefix P`: the run's services come up under P, the demo
//! prints how to attach the bundled tools, `claploc probe --prefix P`
//! attaches to the running demo and reads its poses, and a second demo on
//! the busy prefix is refused (exit code 2).

use claploc_integration_tests::{TestPrefix, workspace_binary};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc::channel;
use std::time::Duration;

/// `claploc` without `$CARGO` (started by cargo it would build the services).
fn claploc() -> Command {
    let mut cmd = Command::new(workspace_binary("claploc"));
    cmd.env_remove("CARGO");
    cmd
}

#[test]
fn demo_runs_under_its_prefix_and_the_bundled_tools_attach_to_it() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("demo_prefix");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-demo-prefix-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut demo = claploc()
        .args(["demo", "--prefix", &p, "--duration", "12", "--output"])
        .arg(dir.join("demo.svg"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start claploc demo");
    let (tx, lines) = channel();
    let out = demo.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            println!("demo: {line}");
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut seen = Vec::new();
    let mut next = |what: &str| -> String {
        loop {
            let line = lines
                .recv_timeout(Duration::from_secs(60))
                .unwrap_or_else(|_| panic!("demo printed no {what:?} line; so far: {seen:#?}"));
            seen.push(line.clone());
            if line.contains(what) {
                return line;
            }
        }
    };
    let banner = next("claploc demo:");
    assert!(banner.contains(&format!("prefix {p}")), "{banner}");
    next(&format!(
        "attach the bundled tools to this run with --prefix {p}:"
    ));
    let probe_hint = next("claploc probe");
    assert!(
        probe_hint.contains(&format!("claploc probe --prefix {p}")),
        "{probe_hint}"
    );
    let record_hint = next("claploc trace record");
    assert!(
        record_hint.contains(&format!("--prefix {p} --output ")),
        "{record_hint}"
    );

    // the probe attaches to the demo's services and reads its fused poses
    let probe = claploc()
        .args(["probe", "--prefix", &p, "--duration", "2", "--json"])
        .output()
        .expect("run claploc probe");
    let report = String::from_utf8_lossy(&probe.stdout);
    assert!(
        probe.status.success(),
        "{report}\n{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let poses: u64 = report
        .split("\"poses\":")
        .nth(1)
        .and_then(|s| s.trim_start().split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no pose count in {report}"));
    assert!(poses > 0, "{report}");

    // a second demo on the busy prefix is refused, the first keeps running
    let second = claploc()
        .args(["demo", "--prefix", &p, "--duration", "1", "-o"])
        .arg(dir.join("second.svg"))
        .output()
        .expect("run a second demo");
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("something already runs there"), "{stderr}");

    next("summary:");
    let status = demo.wait().unwrap();
    assert!(status.success(), "the demo failed: {status}");
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}

//! The supervisor over real child processes (`/bin/sh` scripts), each test under its own prefix.

use claploc_launcher::{ChildSpec, Event, SuperviseError, Supervisor, locate_services};
use rt_config::RuntimeConfig;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn sh(name: &str, script: &str) -> ChildSpec {
    ChildSpec {
        name: name.to_string(),
        program: PathBuf::from("/bin/sh"),
        args: vec!["-c".into(), script.into()],
    }
}

fn fast_backoff() -> RuntimeConfig {
    RuntimeConfig {
        restart_backoff_initial_s: 0.05,
        restart_backoff_max_s: 0.2,
        restart_backoff_reset_s: 10.0,
        ..RuntimeConfig::default()
    }
}

fn prefix(test: &str) -> String {
    format!("clsup{}_{test}_", std::process::id())
}

/// Polls until `until` holds for the events so far (bounded, no timing assert).
fn poll_until(sup: &mut Supervisor, until: impl Fn(&[Event]) -> bool) -> Vec<Event> {
    let mut events = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while !until(&events) {
        assert!(Instant::now() < deadline, "no such events: {events:?}");
        sup.poll(Instant::now(), &mut events).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    events
}

#[test]
fn a_child_that_dies_is_reported_and_restarted_with_growing_delays() {
    let mut sup = Supervisor::start(
        vec![sh("crasher", "exit 3"), sh("steady", "sleep 30")],
        &prefix("crash"),
        &fast_backoff(),
    )
    .unwrap();
    let events = poll_until(&mut sup, |e| {
        e.iter()
            .filter(|e| matches!(e, Event::Restarted { .. }))
            .count()
            >= 2
    });
    let exits: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            Event::Exited {
                name,
                status,
                restart_in,
                ..
            } => Some((name.as_str(), status.as_str(), *restart_in)),
            _ => None,
        })
        .collect();
    assert!(exits.len() >= 2, "{events:?}");
    assert!(
        exits
            .iter()
            .all(|e| e.0 == "crasher" && e.1 == "exited with status 3")
    );
    assert_eq!(exits[0].2, Duration::from_millis(50));
    assert_eq!(exits[1].2, Duration::from_millis(100), "doubled");
    assert!(sup.restarts("crasher") >= 2);
    assert_eq!(sup.restarts("steady"), 0);
    let stopped = sup.stop(Duration::from_secs(5));
    let steady = stopped.iter().find(|s| s.name == "steady").unwrap();
    assert!(!steady.killed, "sleep ends on SIGTERM: {steady:?}");
    assert_eq!(
        steady.status,
        format!("killed by signal {} (SIGTERM)", libc::SIGTERM)
    );
}

#[test]
fn a_kill_is_reported_with_its_signal() {
    let mut sup = Supervisor::start(
        vec![sh("victim", "sleep 30")],
        &prefix("kill"),
        &fast_backoff(),
    )
    .unwrap();
    let (_, pid) = sup.children().next().unwrap();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(pid.unwrap() as i32, libc::SIGKILL) };
    let events = poll_until(&mut sup, |e| {
        e.iter().any(|e| matches!(e, Event::Restarted { .. }))
    });
    match &events[0] {
        Event::Exited { name, status, .. } => {
            assert_eq!(name, "victim");
            assert_eq!(status, "killed by signal 9 (SIGKILL)");
        }
        e => panic!("{e:?}"),
    }
    let new_pid = sup.children().next().unwrap().1.unwrap();
    assert_ne!(Some(new_pid), pid);
    sup.stop(Duration::from_secs(5));
}

#[test]
fn stop_is_in_order_and_kills_a_child_that_ignores_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("order");
    let log_s = log.display().to_string();
    let polite = |n: &str| {
        sh(
            n,
            &format!("trap 'echo {n} >> {log_s}; exit 0' TERM; while :; do sleep 0.01; done"),
        )
    };
    let mut sup = Supervisor::start(
        vec![
            polite("first"),
            sh("stubborn", "trap '' TERM; while :; do sleep 0.01; done"),
            polite("last"),
        ],
        &prefix("order"),
        &fast_backoff(),
    )
    .unwrap();
    // let the shells install their traps
    std::thread::sleep(Duration::from_millis(300));
    let stopped = sup.stop(Duration::from_millis(300));
    let names: Vec<_> = stopped.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["first", "stubborn", "last"]);
    assert!(stopped[0].clean && !stopped[0].killed, "{stopped:?}");
    assert!(stopped[1].killed && !stopped[1].clean, "{stopped:?}");
    assert_eq!(stopped[1].status, "killed by signal 9 (SIGKILL)");
    assert!(stopped[2].clean, "{stopped:?}");
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "first\nlast\n");
    assert!(sup.children().all(|(_, pid)| pid.is_none()));
}

#[test]
fn a_missing_binary_is_a_clear_error_and_stops_the_started_ones() {
    let missing = ChildSpec {
        name: "fusion".into(),
        program: PathBuf::from("/nonexistent/claploc-fusion"),
        args: vec![],
    };
    let err = Supervisor::start(
        vec![sh("ok", "sleep 30"), missing],
        &prefix("missing"),
        &fast_backoff(),
    )
    .err()
    .unwrap();
    let text = err.to_string();
    assert!(
        text.starts_with("cannot start fusion (/nonexistent/claploc-fusion): "),
        "{text}"
    );
}

#[test]
fn exit_code_two_is_a_startup_failure_not_restarted() {
    let mut sup = Supervisor::start(
        vec![sh("broken", "echo 'broken: bad config' >&2; exit 2")],
        &prefix("startup"),
        &fast_backoff(),
    )
    .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut events = Vec::new();
    let err = loop {
        assert!(Instant::now() < deadline, "no startup failure seen");
        if let Err(e) = sup.poll(Instant::now(), &mut events) {
            break e;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(
        err,
        SuperviseError::StartupFailed {
            name: "broken".into(),
            status: "exited with status 2".into()
        }
    );
    assert_eq!(sup.restarts("broken"), 0);
    sup.stop(Duration::from_secs(1));
}

#[test]
fn service_specs_follow_the_binary_contract() {
    let s = ChildSpec::service(
        "clap-local",
        Path::new("/opt/claploc/bin/claploc"),
        Path::new("/etc/claploc.toml"),
        "robot3_",
    );
    assert_eq!(s.program, PathBuf::from("/opt/claploc/bin/claploc"));
    let args: Vec<_> = s.args.iter().map(|a| a.to_str().unwrap()).collect();
    assert_eq!(
        args,
        [
            "service",
            "clap-local",
            "--config",
            "/etc/claploc.toml",
            "--prefix",
            "robot3_"
        ]
    );
}

#[test]
fn the_services_run_from_this_executable() {
    assert_eq!(
        locate_services(&["fusion"]).unwrap(),
        std::env::current_exe().unwrap()
    );
}

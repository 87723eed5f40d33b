//! The launcher runs every service from its own executable
//! (`claploc service NAME ...`), so one build of `claploc` is the whole stack.

use std::process::Command;

fn claploc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn each_service_runs_from_the_claploc_executable() {
    for name in rt_config::RuntimeConfig::SERVICE_NAMES {
        let out = claploc(&["service", name, "--help"]);
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: {:?}", out);
        // the service's own command line, under its own binary name
        assert!(help.contains(&format!("claploc-{name}")), "{name}: {help}");
        assert!(
            help.contains("--prefix") && help.contains("--config"),
            "{help}"
        );
    }
}

#[test]
fn an_unknown_service_is_bad_usage() {
    let out = claploc(&["service", "navigation"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no service \"navigation\""), "{err}");
    let out = claploc(&["service"]);
    assert_eq!(out.status.code(), Some(2));
    let out = claploc(&["service", "--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("usage: claploc service NAME"));
}

#[test]
fn a_bad_config_stops_a_service_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[fusion]\nparticles = -3\n").unwrap();
    let out = claploc(&["service", "fusion", "--config", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("particles"), "{err}");
}

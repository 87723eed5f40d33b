//! The five process binaries: each starts, parses its command line and
//! refuses a bad config with exit 2 naming the key. (These tests also make
//! `cargo test --workspace` build the binaries that the integration tests
//! in `tests/` start.)

use std::process::Command;

const BINARIES: [(&str, &str); 5] = [
    ("claploc-intake", env!("CARGO_BIN_EXE_claploc-intake")),
    ("claploc-inekf", env!("CARGO_BIN_EXE_claploc-inekf")),
    (
        "claploc-clap-local",
        env!("CARGO_BIN_EXE_claploc-clap-local"),
    ),
    (
        "claploc-global-verifier",
        env!("CARGO_BIN_EXE_claploc-global-verifier"),
    ),
    ("claploc-fusion", env!("CARGO_BIN_EXE_claploc-fusion")),
];

#[test]
fn each_binary_shows_its_command_line() {
    for (name, exe) in BINARIES {
        let out = Command::new(exe).arg("--help").output().unwrap();
        assert!(out.status.success(), "{name}: {out:?}");
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(help.contains(name), "{name}: {help}");
        assert!(
            help.contains("--config") && help.contains("--prefix"),
            "{help}"
        );
    }
}

#[test]
fn each_binary_refuses_a_bad_config_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("claploc-binaries-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[verifier]\nrate_hz = -1.0\n").unwrap();
    for (name, exe) in BINARIES {
        let out = Command::new(exe)
            .arg("--config")
            .arg(&bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains("verifier.rate_hz"), "{name}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

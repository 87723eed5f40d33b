//! One code path for offline and live, proven bit for bit: a simulated walk
//! with the real robot's errors (`claploc sim --realistic`, a kidnap in the
//! middle, announced by a reset record: the referee's placement) is
//! localized twice, by `claploc localize --method clap` in one
//! process and by the five real service processes over real shared memory
//! (`runtime.lockstep = true`, fed by `claploc trace replay --lockstep`),
//! and the two fused-pose streams (`--fused`, every number at full
//! precision) must be the same bytes. The camera calibration is on, so
//! its learning and the frames taken at their exposure are compared too.
//!
//! Needs the `claploc` and `claploc-*` binaries next to this test's
//! directory (`target/<profile>/`): `cargo test --workspace` builds them.

use claploc_integration_tests::{Services, TestPrefix, workspace_binary};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const SERVICES: [&str; 4] = ["intake", "inekf", "clap-local", "global-verifier"];

fn claploc(args: &[&str], paths: &[&Path]) {
    let mut cmd = Command::new(workspace_binary("claploc"));
    // without $CARGO (started by cargo it would look for a cargo build)
    cmd.env_remove("CARGO").args(args).args(paths);
    let out = cmd
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("claploc {args:?}: {e}"));
    assert!(
        out.status.success(),
        "claploc {args:?} {paths:?}: {}\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("claploc-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_lockstep_replay_through_the_live_processes_equals_localize_bit_for_bit() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("lockstep");
    let dir = scratch("lockstep");
    let scenario = dir.join("walk.jsonl");
    let trace = dir.join("walk.mcap");
    let config = dir.join("lockstep.toml");
    let live = dir.join("live.csv");
    let offline = dir.join("offline.csv");
    let poses = dir.join("poses.csv");
    claploc(
        &[
            "sim",
            "--trajectory",
            "kidnap",
            "--duration",
            "20",
            "--realistic",
            "--seed",
            "7",
            "--resets",
            "-o",
        ],
        &[&scenario],
    );
    claploc(
        &["trace", "import", "--scenario"],
        &[&scenario, Path::new("-o"), &trace],
    );
    // the camera calibration on: the walk has the camera's errors, and its
    // learning must be the same offline and live too
    std::fs::write(
        &config,
        "[runtime]\nlockstep = true\n\n[calibration]\nenabled = true\n",
    )
    .unwrap();
    // fusion starts where localize starts: the header's initial pose
    let loaded = scenario::Scenario::load(&scenario).unwrap();
    // the kidnap's placement, which the replay must send as localize applies it
    assert_eq!(loaded.resets.len(), 1, "{:?}", loaded.resets);
    let p = loaded
        .header
        .initial_pose
        .expect("the simulator writes an initial pose");
    let initial = format!("{},{},{}", p.x, p.y, p.theta);

    let config_arg = config.to_str().unwrap();
    let mut services = Services::start(&[], prefix.as_str());
    for name in SERVICES {
        services.spawn(
            name,
            prefix.as_str(),
            &["--config", config_arg],
            Stdio::null(),
        );
    }
    services.spawn(
        "fusion",
        prefix.as_str(),
        &["--config", config_arg, &format!("--initial-pose={initial}")],
        Stdio::null(),
    );
    // the replay attaches only to a stack that runs
    services.wait_alive(prefix.as_str());
    claploc(
        &[
            "trace",
            "replay",
            "--lockstep",
            "--no-set-pose",
            "--prefix",
            prefix.as_str(),
            "--trace",
        ],
        &[&trace, Path::new("--fused"), &live],
    );
    let statuses = services.stop();
    for (name, s) in &statuses {
        assert_eq!(s.code(), Some(0), "{name} exited with {s}");
    }
    prefix.finish();

    claploc(
        &[
            "localize",
            "--method",
            "clap",
            "--odometry",
            "inekf",
            "--scenario",
        ],
        &[
            &scenario,
            Path::new("-o"),
            &poses,
            Path::new("--fused"),
            &offline,
            Path::new("--config"),
            &config,
        ],
    );
    let (a, b) = (
        std::fs::read_to_string(&live).unwrap(),
        std::fs::read_to_string(&offline).unwrap(),
    );
    // one row per IMU sample (500 Hz over 20 s), the kidnap's reset in them
    assert!(a.lines().count() > 9_000, "{} rows", a.lines().count());
    let resets: Vec<&str> = b
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(5).unwrap())
        .collect();
    assert!(resets.iter().any(|r| *r != "0"), "the kidnap gave no reset");
    if let Some((i, (x, y))) = a
        .lines()
        .zip(b.lines())
        .enumerate()
        .find(|(_, (x, y))| x != y)
    {
        panic!("line {} differs:\n live:    {x}\n offline: {y}", i + 1);
    }
    assert_eq!(a.lines().count(), b.lines().count());
    let _ = std::fs::remove_dir_all(&dir);
}

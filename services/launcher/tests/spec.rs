//! What the launcher starts: the enabled services in launch order and the
//! config file they read.

use claploc_launcher::{ChildSpec, config_file, enabled_services};
use rt_config::{Config, RuntimeConfig};
use std::path::Path;

#[test]
fn the_enabled_services_in_launch_order() {
    let mut rt = RuntimeConfig::default();
    assert_eq!(enabled_services(&rt), RuntimeConfig::SERVICE_NAMES.to_vec());
    rt.intake.enabled = false;
    rt.global_verifier.enabled = false;
    assert_eq!(enabled_services(&rt), ["inekf", "clap-local", "fusion"]);
    let specs = ChildSpec::services(
        &enabled_services(&rt),
        Path::new("/bin/claploc"),
        Path::new("/etc/c.toml"),
        "p_",
    );
    let names: Vec<_> = specs.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["inekf", "clap-local", "fusion"]);
    assert_eq!(
        specs[2],
        ChildSpec::service(
            "fusion",
            Path::new("/bin/claploc"),
            Path::new("/etc/c.toml"),
            "p_"
        )
    );
}

#[test]
fn a_given_config_file_is_resolved_and_else_the_config_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let given = dir.path().join("given.toml");
    std::fs::write(&given, "").unwrap();
    let mut config = Config::default();
    config.runtime.prefix = "written_".into();
    let run_dir = dir.path().join("run");
    let roundabout = dir
        .path()
        .join("sub")
        .join("..")
        .join(".")
        .join("given.toml");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    assert_eq!(
        config_file(Some(&roundabout), &config, &run_dir).unwrap(),
        std::fs::canonicalize(&given).unwrap()
    );
    assert!(!run_dir.exists(), "nothing written for a given file");

    let written = config_file(None, &config, &run_dir).unwrap();
    assert_eq!(written, run_dir.join("config.toml"));
    assert_eq!(Config::load(&written).unwrap(), config);

    let missing = dir.path().join("missing.toml");
    let e = config_file(Some(&missing), &config, &run_dir).unwrap_err();
    assert!(e.starts_with(&format!("{}: ", missing.display())), "{e}");
}

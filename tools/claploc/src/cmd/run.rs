//! `claploc run`: starts the enabled services of a config, each as its own
//! OS process, and supervises them until SIGINT/SIGTERM.
//!
//! Every service runs from this executable (`claploc service NAME --config
//! FILE --prefix P`, NAME one of `intake`, `inekf`, `clap-local`,
//! `global-verifier`, `fusion`) and applies its own pinning, priority and
//! `mlockall` from the config. A child that exits or dies is reported, the prefix's dead
//! nodes are cleaned up, and it is restarted after the back-off of
//! `[runtime] restart_backoff_*`. On SIGINT/SIGTERM the children are stopped
//! sensor side first (intake, inekf, clap-local, global-verifier, fusion:
//! data stops at its source, and fusion, the one the planners read, is the
//! last to go), each given a timeout before SIGKILL. The prefix is not torn
//! down: other processes of the robot may use it; only dead nodes are
//! cleaned up. With `[gamecontroller] enabled = true` the GameController
//! listener (`claploc gamecontroller --config FILE --prefix P`) runs beside
//! them, supervised the same way, started and stopped first.

use crate::error::CliError;
use claploc_launcher::{
    ChildSpec, Event, POLL_PERIOD, STOP_TIMEOUT, Stopped, Supervisor, enabled_services,
    launch_list, locate_services,
};
use rt_config::{Config, RuntimeConfig};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `claploc run`.
#[derive(clap::Args)]
pub struct Args {
    /// Config file (TOML) passed to every service.
    #[arg(long)]
    config: PathBuf,
    /// iceoryx2 prefix (default: the config's `runtime.prefix`).
    #[arg(long)]
    prefix: Option<String>,
    /// Services to start, comma separated (default: the config's enabled ones).
    #[arg(long, value_delimiter = ',')]
    services: Option<Vec<String>>,
    /// Also start the live Foxglove view (`claploc view`, supervised like
    /// the services) on the config's `view.address`.
    #[arg(long)]
    view: bool,
    /// IP:PORT of the live view instead of `view.address` (implies --view).
    #[arg(long, value_name = "IP:PORT")]
    view_address: Option<String>,
}

/// The live view as a supervised child of `run` or `demo`: `<exe> view
/// --config C --prefix P --wait 20 [--address A]` (it waits for the
/// services it is started with).
pub fn view_spec(exe: &Path, config: &Path, prefix: &str, address: Option<&str>) -> ChildSpec {
    let mut args: Vec<std::ffi::OsString> = vec![
        "view".into(),
        "--config".into(),
        config.as_os_str().to_owned(),
        "--prefix".into(),
        prefix.into(),
        "--wait".into(),
        "20".into(),
    ];
    if let Some(a) = address {
        args.push("--address".into());
        args.push(a.into());
    }
    ChildSpec {
        name: "view".into(),
        program: exe.to_path_buf(),
        args,
    }
}

/// A `--view-address` value, checked as `view.address` is.
pub fn check_view_address(config: &Config, address: &str) -> Result<(), String> {
    let mut c = config.clone();
    c.view.address = address.to_string();
    c.validate().map_err(|e| format!("--view-address: {e}"))
}

/// Runs the command: exit code 2 for a config or arguments that cannot run
/// (the systemd unit does not restart on it), 1 when the supervision failed.
pub fn run(a: Args) -> Result<(), CliError> {
    let config = Config::load(&a.config).map_err(|e| e.to_string())?;
    let prefix = match a.prefix {
        Some(p) => check_prefix(&config, p)?,
        None => config.runtime.prefix.clone(),
    };
    let names = select_services(&config.runtime, a.services.as_deref())?;
    claploc_runtime::shutdown::install().map_err(|e| e.to_string())?;
    let bin_dir = locate_services(&names)?;
    let config_path =
        std::fs::canonicalize(&a.config).map_err(|e| format!("{}: {e}", a.config.display()))?;
    if let Some(addr) = &a.view_address {
        check_view_address(&config, addr)?;
    }
    let mut specs = launch_list(&config, &names, &bin_dir, &config_path, &prefix);
    if a.view || a.view_address.is_some() {
        specs.push(view_spec(
            &bin_dir,
            &config_path,
            &prefix,
            a.view_address.as_deref(),
        ));
    }
    let mut sup = Supervisor::start(specs, &prefix, &config.runtime)
        .map_err(|e| CliError::failed(e.to_string()))?;
    for (name, pid) in sup.children() {
        eprintln!("claploc run: started {name} (pid {})", pid.unwrap_or(0));
    }
    if let Some(us) = sup.cpu_latency_us() {
        eprintln!("claploc run: CPU wake-up latency held at {us} us (runtime.cpu_dma_latency_us)");
    }
    eprintln!(
        "claploc run: {} services{} under prefix {prefix:?}; Ctrl-C or SIGTERM stops them",
        names.len(),
        if config.gamecontroller.enabled {
            " and the GameController listener"
        } else {
            ""
        }
    );
    let mut events = Vec::new();
    let result = loop {
        if let Some(sig) = claploc_runtime::shutdown::requested() {
            eprintln!("claploc run: stopping (signal {sig})");
            break Ok(());
        }
        let polled = sup.poll(Instant::now(), &mut events);
        for e in events.drain(..) {
            report(&e);
        }
        if let Err(e) = polled {
            break Err(e.to_string());
        }
        std::thread::sleep(POLL_PERIOD);
    };
    let stopped = sup.stop(STOP_TIMEOUT);
    print_stopped(&stopped);
    result.map_err(CliError::Failed)?;
    if stopped.iter().any(|s| !s.clean) {
        return Err(CliError::failed("not every service stopped cleanly"));
    }
    Ok(())
}

fn report(e: &Event) {
    eprintln!("claploc run: {e}");
}

/// One line per stopped child.
pub fn print_stopped(stopped: &[Stopped]) {
    for s in stopped {
        let how = if s.killed {
            " (did not stop on SIGTERM: killed)"
        } else {
            ""
        };
        eprintln!("claploc: stopped {}: {}{how}", s.name, s.status);
    }
}

/// A `--prefix` value, checked with the config's own prefix rules.
pub fn check_prefix(config: &Config, prefix: String) -> Result<String, String> {
    let mut c = config.clone();
    c.runtime.prefix = prefix.clone();
    c.validate().map_err(|e| format!("--prefix: {e}"))?;
    Ok(prefix)
}

/// The services to start: `requested` (validated, in launch order) or the
/// enabled ones of the config.
pub fn select_services(
    runtime: &RuntimeConfig,
    requested: Option<&[String]>,
) -> Result<Vec<&'static str>, String> {
    let names: Vec<&'static str> = match requested {
        None => enabled_services(runtime),
        Some(list) => {
            for r in list {
                if !RuntimeConfig::SERVICE_NAMES.contains(&r.as_str()) {
                    return Err(format!(
                        "--services: unknown service {r:?} (expected some of {})",
                        RuntimeConfig::SERVICE_NAMES.join(",")
                    ));
                }
            }
            RuntimeConfig::SERVICE_NAMES
                .into_iter()
                .filter(|n| list.iter().any(|r| r == n))
                .collect()
        }
    };
    if names.is_empty() {
        return Err("no service to start (all disabled in [runtime], or --services empty)".into());
    }
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn services_default_to_the_enabled_ones_in_launch_order() {
        let mut rt = RuntimeConfig::default();
        assert_eq!(
            select_services(&rt, None).unwrap(),
            RuntimeConfig::SERVICE_NAMES.to_vec()
        );
        rt.global_verifier.enabled = false;
        assert_eq!(
            select_services(&rt, None).unwrap(),
            ["intake", "inekf", "clap-local", "fusion"]
        );
        let asked = vec!["fusion".to_string(), "inekf".to_string()];
        assert_eq!(
            select_services(&rt, Some(&asked)).unwrap(),
            ["inekf", "fusion"],
            "launch order, whatever the order asked"
        );
    }

    #[test]
    fn unknown_or_no_services_are_clear_errors() {
        let rt = RuntimeConfig::default();
        let e = select_services(&rt, Some(&["fusoin".to_string()])).unwrap_err();
        assert!(e.contains("unknown service \"fusoin\""), "{e}");
        let mut off = RuntimeConfig::default();
        for s in [
            &mut off.intake,
            &mut off.inekf,
            &mut off.clap_local,
            &mut off.global_verifier,
            &mut off.fusion,
        ] {
            s.enabled = false;
        }
        assert!(
            select_services(&off, None)
                .unwrap_err()
                .contains("no service")
        );
    }

    #[test]
    fn a_bad_prefix_names_the_option() {
        let e = check_prefix(&Config::default(), "a/b".into()).unwrap_err();
        assert!(
            e.starts_with("--prefix: ") && e.contains("runtime.prefix"),
            "{e}"
        );
        assert_eq!(
            check_prefix(&Config::default(), "r3_".into()).unwrap(),
            "r3_"
        );
    }
}

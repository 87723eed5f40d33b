//! `claploc`: the command line of the claploc localizer.

mod cmd;
mod error;
mod methods;
mod pace;
mod progress;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// CLAP localization for humanoid soccer robots: simulate, localize offline,
/// evaluate, and run the real-time services.
///
/// Exit codes: 0 success; 1 a verdict failed (soak) or the run failed; 2 bad
/// usage or bad input (arguments, config or input files, nothing running
/// under the prefix a command attaches to).
#[derive(Parser)]
#[command(name = "claploc", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a localization method over a scenario file and write the poses CSV.
    Localize(cmd::localize::Args),
    /// Estimate the camera's calibration (range scale, bearing offset, frame
    /// latency) from a recording, with its uncertainty.
    Calibrate(cmd::calibrate::Args),
    /// Score a poses CSV against a scenario's ground truth.
    Eval(cmd::eval::Args),
    /// The paper's experiments on simulated data (`robustness`: its tables and
    /// figures; `particles`: the particle count of the fusion stage).
    Experiment(cmd::experiment::Args),
    /// Run the contact-aided InEKF over a scenario's imu and kinematics and write its states CSV.
    Inekf(cmd::inekf::Args),
    /// Measure latencies: every hop of a running stack (`--inject`: with a
    /// simulated robot; `--raw`: the iceoryx2 transport between two processes).
    Probe(cmd::probe::Args),
    /// Listen to the GameController and send the resets the game asks for
    /// (own half, penalty return, kickoff) to running services.
    Gamecontroller(cmd::gamecontroller::Args),
    /// Send one reset to running services (place the robot, candidate
    /// poses, own half, global, fallen) and wait for the fused pose to show it.
    Reset(cmd::reset::Args),
    /// The ROS 2 bridge: the fused pose, TF and diagnostics out;
    /// /initialpose, global relocalization and detections in (DDS, no ROS
    /// installation needed).
    Ros2(cmd::ros2::Args),
    /// Record, replay, inspect and convert traces of the shared-memory traffic.
    Trace(cmd::trace::Args),
    /// Print the layouts of every message and their constants as JSON (for
    /// mirrors in other languages: tools/c/claploc.h, tools/python).
    Layouts(cmd::layouts::Args),
    /// Loop a trace's replay into the services and report what degrades.
    Soak(cmd::soak::Args),
    /// Serve a running stack live to Foxglove (Foxglove WebSocket protocol):
    /// the field, the fused pose and its uncertainty, detections, resets, health.
    View(cmd::view::Args),
    /// Start the real-time services of a config as processes and supervise them.
    Run(cmd::run::Args),
    /// The live demo: the services plus a simulated robot in real time, live
    /// error against truth, a summary table and an SVG of the run.
    Demo(Box<cmd::demo::Args>),
    /// Simulate a robot on a field and write a scenario file (and its picture).
    Sim(Box<cmd::sim::Args>),
}

fn main() -> ExitCode {
    // `claploc service NAME ARGS...`: the launcher runs each service from
    // this executable (one build gives the whole stack); not a user command
    let mut argv = std::env::args_os();
    if let (Some(_), Some(first)) = (argv.next(), argv.next())
        && first == "service"
    {
        let usage = format!(
            "usage: claploc service NAME [--config FILE] [--prefix P] (NAME one of {:?}; \
             the launcher runs each service this way; `claploc service NAME --help` for its options)",
            rt_config::RuntimeConfig::SERVICE_NAMES
        );
        let Some(name) = argv.next() else {
            eprintln!("claploc service: which service? {usage}");
            return ExitCode::from(2);
        };
        if name == "--help" || name == "-h" {
            println!("{usage}");
            return ExitCode::SUCCESS;
        }
        let program = format!("claploc-{}", name.to_string_lossy());
        let command_line = std::iter::once(program.into()).chain(argv);
        return claploc_services::run_named(&name.to_string_lossy(), command_line).unwrap_or_else(
            || {
                eprintln!(
                    "claploc service: no service {name:?} (one of {:?})",
                    rt_config::RuntimeConfig::SERVICE_NAMES
                );
                ExitCode::from(2)
            },
        );
    }
    let cli = Cli::parse();
    if matches!(
        cli.command,
        Command::Localize(_)
            | Command::Calibrate(_)
            | Command::Eval(_)
            | Command::Experiment(_)
            | Command::Inekf(_)
            | Command::Layouts(_)
            | Command::Sim(_)
    ) {
        end_quietly_on_a_closed_pipe();
    }
    let result: Result<(), error::CliError> = match cli.command {
        Command::Localize(a) => cmd::localize::run(a).map_err(Into::into),
        Command::Calibrate(a) => cmd::calibrate::run(a).map_err(Into::into),
        Command::Eval(a) => cmd::eval::run(a).map_err(Into::into),
        Command::Experiment(a) => cmd::experiment::run(a).map_err(Into::into),
        Command::Inekf(a) => cmd::inekf::run(a).map_err(Into::into),
        Command::Probe(a) => cmd::probe::run(a),
        Command::Reset(a) => cmd::reset::run(a),
        Command::Gamecontroller(a) => cmd::gamecontroller::run(a),
        Command::Ros2(a) => cmd::ros2::run(a),
        Command::Trace(a) => cmd::trace::run(a),
        Command::Layouts(a) => cmd::layouts::run(a),
        Command::Soak(a) => cmd::soak::run(a),
        Command::View(a) => cmd::view::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Demo(a) => cmd::demo::run(*a),
        Command::Sim(a) => cmd::sim::run(*a).map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("claploc: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// For the commands that only write files and stdout: a reader that closes
/// the pipe early (`claploc eval ... | head`) ends the process as it ends
/// any Unix filter, instead of a panic in `println!` on the broken pipe.
/// Not for the commands with sockets or children (a closed socket must not
/// kill a live node).
fn end_quietly_on_a_closed_pipe() {
    // SAFETY: resets one signal's disposition to the default before any
    // thread of this process is started; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

//! The other process of the transport tests.
//!
//! `claploc-test-peer publish --prefix P [--name N]`: publishes IMU test
//! samples; commands on stdin, one per line: `send N` (N samples back to
//! back, answers `sent next_seq=S`), `send N every_us U` (paced), `exit`.
//!
//! `claploc-test-peer subscribe --prefix P [--name N]`: receives IMU samples
//! in the runtime's event loop until SIGTERM/SIGINT, then prints
//! `summary received=R drops=D last_seq=S bad=B exit=SIGNO` and exits 0
//! after dropping its ports and node; after every wake-up that drained
//! samples it prints `got received=R last_seq=S`.
//!
//! Both print `ready` once their ports exist.

use claploc_integration_tests::{is_test_sample, test_sample};
use claploc_runtime::{Exit, Runtime, shutdown, topics};
use std::io::Write;
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let Some(mode) = args.first().cloned() else {
        eprintln!("usage: claploc-test-peer publish|subscribe --prefix P [--name N]");
        return ExitCode::from(2);
    };
    let Some(prefix) = arg("--prefix") else {
        eprintln!("claploc-test-peer: --prefix is required");
        return ExitCode::from(2);
    };
    let name = arg("--name").unwrap_or_else(|| format!("peer-{mode}"));
    let result = match mode.as_str() {
        "publish" => publish(&name, &prefix),
        "subscribe" => subscribe(&name, &prefix),
        other => Err(format!("unknown mode {other:?}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("claploc-test-peer: {e}");
            ExitCode::FAILURE
        }
    }
}

fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    // A closed stdout (the test gave up) is no reason to fail here.
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// Reads stdin lines, waking every 50 ms to look at the shutdown flag.
struct Commands {
    buf: Vec<u8>,
}

impl Commands {
    fn next(&mut self) -> Option<String> {
        loop {
            if let Some(i) = self.buf.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = self.buf.drain(..=i).collect();
                return Some(String::from_utf8_lossy(&line).trim().to_string());
            }
            if shutdown::requested().is_some() {
                return None;
            }
            let mut pfd = libc::pollfd {
                fd: 0,
                events: libc::POLLIN,
                revents: 0,
            };
            // SAFETY: one valid pollfd.
            if unsafe { libc::poll(&mut pfd, 1, 50) } <= 0 {
                continue;
            }
            let mut chunk = [0u8; 256];
            // SAFETY: reads into a valid buffer from stdin.
            let n = unsafe { libc::read(0, chunk.as_mut_ptr().cast(), chunk.len()) };
            if n <= 0 {
                return None; // stdin closed
            }
            self.buf.extend_from_slice(&chunk[..n as usize]);
        }
    }
}

fn publish(name: &str, prefix: &str) -> Result<(), String> {
    let rt = Runtime::with_prefix(name, prefix).map_err(|e| e.to_string())?;
    let imu = rt.publisher(&topics::IMU).map_err(|e| e.to_string())?;
    say("ready");
    let mut commands = Commands { buf: Vec::new() };
    while let Some(line) = commands.next() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["send", n, rest @ ..] => {
                let n: u64 = n.parse().map_err(|_| format!("bad count in {line:?}"))?;
                let pace = match rest {
                    ["every_us", us] => Some(Duration::from_micros(
                        us.parse().map_err(|_| format!("bad pace in {line:?}"))?,
                    )),
                    _ => None,
                };
                for _ in 0..n {
                    let sample = test_sample(imu.next_seq());
                    imu.publish(&sample).map_err(|e| e.to_string())?;
                    if let Some(p) = pace {
                        std::thread::sleep(p);
                    }
                }
                say(&format!("sent next_seq={}", imu.next_seq()));
            }
            ["exit"] => break,
            _ => return Err(format!("unknown command {line:?}")),
        }
    }
    drop(imu);
    drop(rt);
    say("bye");
    Ok(())
}

fn subscribe(name: &str, prefix: &str) -> Result<(), String> {
    let rt = Runtime::with_prefix(name, prefix).map_err(|e| e.to_string())?;
    let imu = rt.subscriber(&topics::IMU).map_err(|e| e.to_string())?;
    say("ready");
    let mut last_seq = None;
    let mut bad = 0u64;
    let exit = rt
        .run(&[&imu], None, |_| {
            let drained = imu.drain(|s| {
                last_seq = Some(s.header.seq);
                if !is_test_sample(s) {
                    bad += 1;
                }
            });
            match drained {
                Ok(0) => {}
                Ok(_) => say(&format!(
                    "got received={} last_seq={}",
                    imu.received(),
                    last_seq.unwrap_or(0)
                )),
                Err(e) => eprintln!("{name}: {e}"),
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    let summary = format!(
        "summary received={} drops={} last_seq={} bad={bad} exit={}",
        imu.received(),
        imu.drops(),
        last_seq.map_or(-1, |s| s as i64),
        match exit {
            Exit::Signal(s) => s,
            Exit::Requested | Exit::Stopped => 0,
        }
    );
    drop(imu);
    drop(rt);
    say(&summary);
    Ok(())
}

//! `claploc gamecontroller`: the GameController listener, its own process
//! beside the five services.
//!
//! It binds `[gamecontroller] bind` (UDP, non-blocking, read as soon as a
//! packet arrives: the runtime's WaitSet waits on the socket), drops datagrams from senders outside
//! `gamecontroller.allow`, hands the others to
//! [`gamecontroller::GameTracker`] and publishes the resets it asks for on
//! `claploc/reset`, each logged with its cause. Its `Health` (service
//! `gamecontroller`, 1 Hz) counts the dropped packets by
//! [`gamecontroller::DropReason`]; the first packet of each reason is
//! logged with its sender.
//!
//! Why a process of its own and not part of the intake: the GameController
//! is another input altogether (a broadcast on the team's network, a few
//! packets per second, a configuration per robot: team and player number),
//! and the intake is the real-time gate of the camera frames. Apart, a bad
//! or flooding GameController cannot delay a frame, the listener can be
//! restarted or left out (a test field without a referee) without touching
//! the pipeline, and the intake's allow-list stays that of the vision
//! senders (loopback by default) while the listener's is the field network.

use crate::error::CliError;
use claploc_runtime::{Readable, Runtime, Wake, topics};
use gamecontroller::{DropReason, GameTracker};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::ops::ControlFlow;
/// Largest datagram read (longer ones are cut and dropped as too long).
const MAX_DATAGRAM: usize = 2048;

/// Arguments of `claploc gamecontroller`.
#[derive(clap::Args)]
pub struct Args {
    /// The stack told of the game; its config's `[gamecontroller]` and
    /// field (without a config, --team is needed).
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
    /// This robot's team number (overrides `gamecontroller.team`).
    #[arg(long)]
    team: Option<u8>,
    /// This robot's player number (overrides `gamecontroller.player`).
    #[arg(long)]
    player: Option<u8>,
    /// Local IP:PORT to bind (overrides `gamecontroller.bind`).
    #[arg(long)]
    bind: Option<String>,
}

/// Runs the command until SIGINT/SIGTERM.
pub fn run(a: Args) -> Result<(), CliError> {
    let mut config = a.stack.load()?;
    if let Some(t) = a.team {
        config.gamecontroller.team = t;
    }
    if let Some(p) = a.player {
        config.gamecontroller.player = p;
    }
    if let Some(b) = a.bind {
        config.gamecontroller.bind = b;
    }
    config
        .validate()
        .map_err(|e| format!("claploc gamecontroller: {e}"))?;
    let gc = &config.gamecontroller;
    if gc.team == 0 {
        return Err(CliError::Usage(
            "claploc gamecontroller: no team number: set [gamecontroller] team or pass --team"
                .into(),
        ));
    }
    let field = config.field_dimensions().map_err(|e| e.to_string())?;
    let addr: SocketAddr = gc.bind.parse().map_err(|_| {
        format!(
            "gamecontroller.bind: {:?} is not an IP:PORT address",
            gc.bind
        )
    })?;
    let socket = UdpSocket::bind(addr)
        .map_err(|e| format!("gamecontroller.bind: cannot bind {addr}: {e}"))?;
    socket
        .set_nonblocking(true)
        .map_err(|e| format!("gamecontroller.bind: {e}"))?;
    let allow = gc.allow_list();
    let mut tracker = GameTracker::new(gc, &field);
    let rt = Runtime::new("gamecontroller", &config.runtime)
        .map_err(|e| CliError::failed(e.to_string()))?;
    let resets = rt
        .publisher(&topics::RESET)
        .map_err(|e| CliError::failed(e.to_string()))?;
    let local = socket.local_addr().map_err(|e| e.to_string())?;
    eprintln!(
        "claploc gamecontroller: team {} player {} ({:?}), listening on {local}, resets to prefix {:?}",
        gc.team, gc.player, gc.protocol, config.runtime.prefix
    );
    let mut buf = vec![0u8; MAX_DATAGRAM + 1];
    let mut logged = [false; DropReason::ALL.len()];
    let mut failure = None;
    let readable = Readable::new(&socket).map_err(|e| CliError::failed(e.to_string()))?;
    let exit = rt
        .run_with(&[], &[&readable], None, |wake| {
            if !matches!(wake, Wake::Readable(_)) {
                return ControlFlow::Continue(());
            }
            loop {
                let (len, from) = match socket.recv_from(&mut buf) {
                    Ok(r) => r,
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                    // ICMP errors surfacing on the socket: not fatal
                    Err(_) => break,
                };
                let result = if !allow.iter().any(|c| c.contains(from.ip())) {
                    tracker.count(DropReason::NotAllowed);
                    Err(DropReason::NotAllowed)
                } else {
                    tracker.packet(&buf[..len])
                };
                match result {
                    Ok(Some(r)) => {
                        let mut request = r.request;
                        request.header.origin_ns = claploc_runtime::monotonic_ns();
                        if let Err(e) = resets.publish(&request) {
                            failure = Some(format!("claploc gamecontroller: publish: {e}"));
                            return ControlFlow::Break(());
                        }
                        eprintln!(
                            "claploc gamecontroller: {}: {}",
                            r.why,
                            super::reset::describe(&request)
                        );
                    }
                    Ok(None) => {}
                    Err(reason) => {
                        rt.reject(reason);
                        if !std::mem::replace(&mut logged[reason.code()], true) {
                            eprintln!(
                                "claploc gamecontroller: dropped a packet from {from} ({len} bytes): {} (further drops are counted in its health)",
                                reason.name()
                            );
                        }
                    }
                }
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| CliError::failed(e.to_string()))?;
    if let Some(f) = failure {
        return Err(CliError::failed(f));
    }
    eprintln!(
        "claploc gamecontroller: stopped ({exit:?}); dropped: {}",
        tracker.counters()
    );
    Ok(())
}

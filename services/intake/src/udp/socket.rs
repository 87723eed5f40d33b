//! The socket: receives datagrams and hands them to the checks.

use super::{DatagramDecoder, DecodeError, Decoded, Message, admit};
use crate::Reason;
use rt_config::{Cidr, IntakeConfig};
use shared_types::ResetRequest;
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};

/// What one received datagram became.
// The frame travels by value (no allocation per datagram), like
// `AdapterEvent`.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Datagram {
    /// A decoded frame.
    Frame(Decoded),
    /// A decoded reset for the stack; `from` its sender.
    Reset {
        /// The request (header zero: the publisher stamps it).
        request: ResetRequest,
        /// Sender.
        from: SocketAddr,
    },
    /// A decoded IMU sample (header: `stamp_ns` only).
    Imu(shared_types::ImuSample),
    /// Decoded leg kinematics (header: `stamp_ns` only).
    Kinematics(shared_types::LegKinematics),
    /// A rejected datagram; `from` its sender.
    Rejected {
        /// Why.
        error: DecodeError,
        /// Sender.
        from: SocketAddr,
    },
}

/// The bound, non-blocking socket of the UDP adapter.
pub struct UdpInput {
    socket: UdpSocket,
    allow: Vec<Cidr>,
    max_len: usize,
    decoder: DatagramDecoder,
    buf: Vec<u8>,
}

impl UdpInput {
    /// Binds `config.udp_bind` (`Ok(None)` when it is not set).
    pub fn bind(config: &IntakeConfig) -> Result<Option<UdpInput>, String> {
        let Some(text) = &config.udp_bind else {
            return Ok(None);
        };
        let addr: SocketAddr = text
            .parse()
            .map_err(|_| format!("intake.udp_bind: {text:?} is not an IP:PORT address"))?;
        let socket = UdpSocket::bind(addr)
            .map_err(|e| format!("intake.udp_bind: cannot bind {addr}: {e}"))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| format!("intake.udp_bind: {e}"))?;
        Ok(Some(UdpInput {
            socket,
            allow: config.allow_list(),
            max_len: config.udp_max_datagram,
            decoder: DatagramDecoder::new(config),
            // one byte more than allowed: a longer datagram shows as oversize
            buf: vec![0; config.udp_max_datagram + 1],
        }))
    }

    /// The bound address (the real port when the config asked for 0).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Receives up to `max` waiting datagrams without blocking, handing
    /// each to `f`; returns how many were received.
    pub fn poll(&mut self, max: usize, mut f: impl FnMut(Datagram)) -> Result<usize, String> {
        let mut n = 0;
        while n < max {
            let (len, from) = match self.socket.recv_from(&mut self.buf) {
                Ok(r) => r,
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                // e.g. ICMP errors surfacing on the socket: not fatal
                Err(e) => return Err(format!("udp receive: {e}")),
            };
            n += 1;
            let got = match admit(&self.allow, from.ip(), len, self.max_len) {
                Err(code) => Err(DecodeError::new(
                    code,
                    if code == Reason::UdpOversize {
                        format!("more than {} bytes", self.max_len)
                    } else {
                        "sender not in intake.udp_allow".to_string()
                    },
                )),
                Ok(()) => self.decoder.decode_message(&self.buf[..len]),
            };
            f(match got {
                Ok(Message::Frame(d)) => Datagram::Frame(d),
                Ok(Message::Reset(request)) => Datagram::Reset { request, from },
                Ok(Message::Imu(m)) => Datagram::Imu(m),
                Ok(Message::Kinematics(m)) => Datagram::Kinematics(m),
                Err(error) => Datagram::Rejected { error, from },
            });
        }
        Ok(n)
    }
}

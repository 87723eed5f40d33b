//! The socket: receives datagrams and hands them to the checks, and counts
//! the datagrams the kernel dropped because the receive buffer was full
//! (Linux `SO_RXQ_OVFL`: the kernel's count for the socket comes with
//! every datagram read).

use super::{DatagramDecoder, DecodeError, Decoded, Message, admit};
use crate::Reason;
use rt_config::{Cidr, IntakeConfig};
use shared_types::ResetRequest;
use std::io::{self, ErrorKind};
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, SocketAddrV4, SocketAddrV6, UdpSocket};
use std::os::fd::AsRawFd;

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
    /// The kernel counts its drops (`SO_RXQ_OVFL` is on).
    counts_drops: bool,
    /// The kernel's drop count at the last datagram read (it wraps at 2^32).
    kernel_count: u32,
    /// Datagrams the kernel dropped since the bind.
    kernel_drops: u64,
}

/// Asks the kernel to report with every datagram how many it dropped for
/// the socket so far; `false` where it cannot (not Linux, an old kernel).
fn enable_drop_count(socket: &UdpSocket) -> bool {
    #[cfg(target_os = "linux")]
    {
        let on: libc::c_int = 1;
        // SAFETY: setsockopt on our own socket with a c_int option value.
        let rc = unsafe {
            libc::setsockopt(
                socket.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RXQ_OVFL,
                (&on as *const libc::c_int).cast(),
                core::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        rc == 0
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = socket;
        false
    }
}

/// The sender of a `recvmsg`'s datagram.
fn socket_addr(storage: &libc::sockaddr_storage) -> Option<SocketAddr> {
    match storage.ss_family as libc::c_int {
        libc::AF_INET => {
            // SAFETY: the family says the storage holds a sockaddr_in.
            let a =
                unsafe { &*(storage as *const libc::sockaddr_storage).cast::<libc::sockaddr_in>() };
            Some(SocketAddr::V4(SocketAddrV4::new(
                Ipv4Addr::from(u32::from_be(a.sin_addr.s_addr)),
                u16::from_be(a.sin_port),
            )))
        }
        libc::AF_INET6 => {
            // SAFETY: the family says the storage holds a sockaddr_in6.
            let a = unsafe {
                &*(storage as *const libc::sockaddr_storage).cast::<libc::sockaddr_in6>()
            };
            Some(SocketAddr::V6(SocketAddrV6::new(
                Ipv6Addr::from(a.sin6_addr.s6_addr),
                u16::from_be(a.sin6_port),
                a.sin6_flowinfo,
                a.sin6_scope_id,
            )))
        }
        _ => None,
    }
}

/// One datagram into `buf` without blocking: its length (cut to the
/// buffer), its sender and the kernel's drop count when it came with it.
fn receive(socket: &UdpSocket, buf: &mut [u8]) -> io::Result<(usize, SocketAddr, Option<u32>)> {
    // SAFETY: zeroed plain C structs.
    let mut storage: libc::sockaddr_storage = unsafe { core::mem::zeroed() };
    let mut iov = libc::iovec {
        iov_base: buf.as_mut_ptr().cast(),
        iov_len: buf.len(),
    };
    // room for one u32 control message, aligned for cmsghdr
    let mut control = [0u64; 8];
    // SAFETY: zeroed plain C struct.
    let mut msg: libc::msghdr = unsafe { core::mem::zeroed() };
    msg.msg_name = (&mut storage as *mut libc::sockaddr_storage).cast();
    msg.msg_namelen = core::mem::size_of::<libc::sockaddr_storage>() as libc::socklen_t;
    msg.msg_iov = &mut iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.as_mut_ptr().cast();
    msg.msg_controllen = core::mem::size_of_val(&control) as _;
    // SAFETY: every pointer in msg points into locals that outlive the call.
    let n = unsafe { libc::recvmsg(socket.as_raw_fd(), &mut msg, libc::MSG_DONTWAIT) };
    if n < 0 {
        return Err(io::Error::last_os_error());
    }
    let from = socket_addr(&storage)
        .ok_or_else(|| io::Error::new(ErrorKind::InvalidData, "sender of an unknown family"))?;
    let mut count = None;
    #[cfg(target_os = "linux")]
    {
        // SAFETY: the control buffer was filled by recvmsg; CMSG_* walk it
        // within msg_controllen.
        let mut c = unsafe { libc::CMSG_FIRSTHDR(&msg) };
        while !c.is_null() {
            // SAFETY: c points to a complete cmsghdr (CMSG_FIRSTHDR/NXTHDR).
            let h = unsafe { &*c };
            if h.cmsg_level == libc::SOL_SOCKET && h.cmsg_type == libc::SO_RXQ_OVFL {
                // SAFETY: this message carries a u32 (socket(7)).
                count = Some(unsafe { libc::CMSG_DATA(c).cast::<u32>().read_unaligned() });
            }
            // SAFETY: as above.
            c = unsafe { libc::CMSG_NXTHDR(&msg, c) };
        }
    }
    Ok((n as usize, from, count))
}

/// What [`UdpInput`] could not do.
#[derive(Debug)]
pub enum UdpError {
    /// `intake.udp_bind` is not an IP:PORT address (the text given).
    BadAddress(String),
    /// The socket could not be bound to the address or made non-blocking.
    Bind {
        /// The configured address.
        addr: SocketAddr,
        /// What the system said.
        source: io::Error,
    },
    /// Receiving failed with an error other than "nothing waiting" (such
    /// as an ICMP error surfacing on the socket; not fatal).
    Receive(io::Error),
}

impl std::fmt::Display for UdpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UdpError::BadAddress(text) => {
                write!(f, "intake.udp_bind: {text:?} is not an IP:PORT address")
            }
            UdpError::Bind { addr, source } => {
                write!(f, "intake.udp_bind: cannot bind {addr}: {source}")
            }
            UdpError::Receive(e) => write!(f, "udp receive: {e}"),
        }
    }
}

impl std::error::Error for UdpError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            UdpError::BadAddress(_) => None,
            UdpError::Bind { source, .. } => Some(source),
            UdpError::Receive(e) => Some(e),
        }
    }
}

impl UdpInput {
    /// Binds `config.udp_bind` (`Ok(None)` when it is not set).
    pub fn bind(config: &IntakeConfig) -> Result<Option<UdpInput>, UdpError> {
        let Some(text) = &config.udp_bind else {
            return Ok(None);
        };
        let addr: SocketAddr = text
            .parse()
            .map_err(|_| UdpError::BadAddress(text.clone()))?;
        let bind = |source| UdpError::Bind { addr, source };
        let socket = UdpSocket::bind(addr).map_err(bind)?;
        socket.set_nonblocking(true).map_err(bind)?;
        let counts_drops = enable_drop_count(&socket);
        Ok(Some(UdpInput {
            counts_drops,
            kernel_count: 0,
            kernel_drops: 0,
            socket,
            allow: config.allow_list(),
            max_len: config.udp_max_datagram,
            decoder: DatagramDecoder::new(config),
            // one byte more than allowed: a longer datagram shows as oversize
            buf: vec![0; config.udp_max_datagram + 1],
        }))
    }

    /// The socket, for the event loop to wait on.
    pub fn socket(&self) -> &UdpSocket {
        &self.socket
    }

    /// Datagrams the kernel dropped for this socket since the bind (its
    /// receive buffer was full), as of the last datagram read (a drop is
    /// reported with the next datagram queued after it); `None` where the
    /// kernel does not count them.
    pub fn kernel_drops(&self) -> Option<u64> {
        self.counts_drops.then_some(self.kernel_drops)
    }

    /// The bound address (the real port when the config asked for 0).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.local_addr().ok()
    }

    /// Receives up to `max` waiting datagrams without blocking, handing
    /// each to `f`; returns how many were received.
    pub fn poll(&mut self, max: usize, mut f: impl FnMut(Datagram)) -> Result<usize, UdpError> {
        let mut n = 0;
        while n < max {
            let (len, from) = match receive(&self.socket, &mut self.buf) {
                Ok((len, from, count)) => {
                    if let Some(c) = count {
                        self.kernel_drops += u64::from(c.wrapping_sub(self.kernel_count));
                        self.kernel_count = c;
                    }
                    (len, from)
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                // e.g. ICMP errors surfacing on the socket: not fatal
                Err(e) => return Err(UdpError::Receive(e)),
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

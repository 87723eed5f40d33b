//! The UDP adapter: one datagram per camera frame, JSON or a compact
//! binary form, from an allow-listed sender.
//!
//! [`DatagramDecoder::decode`] and [`admit`] are pure: the socket wrapper
//! [`UdpInput`] only moves bytes. A datagram that fails a check is rejected
//! whole with a [`Reason`] code and a one-line detail; the frames that pass
//! still go through the [`crate::FrameValidator`] (timestamps, range,
//! confidence threshold, the cap), like every other input.
//!
//! # JSON form
//!
//! The fields of a scenario `landmarks` record plus the camera timestamp:
//!
//! ```json
//! {"type":"landmarks","camera_t":12.345,"head_yaw":0.1,"head_pitch":0.35,
//!  "observations":[{"label":"L","x":2.1,"y":0.8,"confidence":0.9},
//!                  {"label":"G","p":[0.4,0.9,4.2],"confidence":0.7}]}
//! ```
//!
//! * `camera_t` (required): the frame's camera timestamp, s (>= 0); it
//!   becomes the frame's `stamp_ns`.
//! * `observations` (required): at most `MAX_LANDMARKS` detections; each
//!   with `label` (`"L"`, `"T"`, `"X"`, `"G"`; another name drops the
//!   detection, counted as `unknown_label`), optional `confidence` in
//!   [0, 1] (default 1), and either `x`, `y` (body ground plane, m) or `p`:
//!   `[x, y, z]`, the detector's 3-D point in the camera's optical frame
//!   (x right, y down, z forward, m; z > 0), projected with `[intake.camera]`
//!   and the frame's head angles.
//! * `type` (optional, `"landmarks"`), `t` (optional, the sender's time, s;
//!   informational), `head_yaw`, `head_pitch` (optional, rad, in [-pi, pi];
//!   default 0). Other keys are ignored.
//!
//! # Binary form (little endian)
//!
//! | offset      | size | field                                   |
//! |-------------|------|-----------------------------------------|
//! | 0           | 4    | magic `b"CLPD"`                         |
//! | 4           | 1    | version, 1                              |
//! | 5           | 1    | reserved, 0                             |
//! | 6           | 2    | count `n` (u16), at most `MAX_LANDMARKS`|
//! | 8           | 8    | `camera_t` (f64, s)                     |
//! | 16 + 21 i   | 1    | label code (u8: 0 L, 1 T, 2 X, 3 G)     |
//! | 17 + 21 i   | 4    | confidence (f32)                        |
//! | 21 + 21 i   | 8    | x (f64, m, body ground plane)           |
//! | 29 + 21 i   | 8    | y (f64, m)                              |
//!
//! The length must be exactly `16 + 21 n` bytes.

use crate::Reason;
use rt_config::{CameraMount, Cidr, IntakeConfig};
use scenario::json_kind;
use serde_json::{Map, Value};
use shared_types::{Label, Landmark, LandmarkFrame, MAX_LANDMARKS};
use std::io::ErrorKind;
use std::net::{IpAddr, SocketAddr, UdpSocket};

/// Magic of the binary form.
pub const MAGIC: [u8; 4] = *b"CLPD";
/// Version of the binary form.
pub const VERSION: u8 = 1;
/// Bytes before the first landmark of the binary form.
pub const BINARY_HEADER_LEN: usize = 16;
/// Bytes per landmark of the binary form.
pub const BINARY_LANDMARK_LEN: usize = 21;
/// Largest accepted `camera_t`, s (u64 nanoseconds hold ~584 years).
pub const MAX_CAMERA_T: f64 = 1.0e10;

/// A rejected datagram: the [`Reason`] it is counted under and what was
/// wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError {
    /// The reason it is counted under.
    pub reason: Reason,
    /// One line: what is wrong and where.
    pub detail: String,
}

impl DecodeError {
    fn new(reason: Reason, detail: impl Into<String>) -> Self {
        Self {
            reason,
            detail: detail.into(),
        }
    }
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.reason, self.detail)
    }
}

/// A decoded datagram: the frame (header `stamp_ns` from `camera_t`, the
/// rest zero) and the detections dropped on the way, by [`Reason`] code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoded {
    /// The frame.
    pub frame: LandmarkFrame,
    /// Detections dropped (only `unknown_label` here), by code.
    pub dropped: [u32; Reason::COUNT],
}

/// Checks a datagram's sender and size before it is decoded:
/// `Err(`[`Reason::UdpNotAllowed`]`)` for a sender outside `allow`,
/// `Err(`[`Reason::UdpOversize`]`)` for more than `max_len` bytes.
pub fn admit(allow: &[Cidr], src: IpAddr, len: usize, max_len: usize) -> Result<(), Reason> {
    if !allow.iter().any(|c| c.contains(src)) {
        return Err(Reason::UdpNotAllowed);
    }
    if len > max_len {
        return Err(Reason::UdpOversize);
    }
    Ok(())
}

/// The camera mount as rotation and translation: optical-frame points to
/// body points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraProjection {
    /// Optical frame to head frame (mount rotation times the fixed axis
    /// change), row-major.
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn mat_vec(a: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn rot_z(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn rot_y(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_x(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

impl CameraProjection {
    /// The projection of a mount from `[intake.camera]`.
    pub fn new(mount: &CameraMount) -> Self {
        // optical (x right, y down, z forward) -> camera link (x forward,
        // y left, z up)
        let optical = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
        let r_mount = mat_mul(
            &mat_mul(&rot_z(mount.yaw), &rot_y(mount.pitch)),
            &rot_x(mount.roll),
        );
        Self {
            r: mat_mul(&r_mount, &optical),
            t: mount.translation,
        }
    }

    /// The body-frame point of `p` (camera optical frame, m) with the head
    /// turned by `head_yaw` and `head_pitch` (rad): `Rz(yaw) Ry(pitch)
    /// (t + R p)`. Its ground-plane position is `[0]`, `[1]`.
    pub fn to_body(&self, p: [f64; 3], head_yaw: f64, head_pitch: f64) -> [f64; 3] {
        let h = mat_vec(&self.r, p);
        let head = [0, 1, 2].map(|i| h[i] + self.t[i]);
        mat_vec(&mat_mul(&rot_z(head_yaw), &rot_y(head_pitch)), head)
    }
}

/// Decodes datagrams of either form into frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatagramDecoder {
    projection: CameraProjection,
}

type Obj = Map<String, Value>;

fn malformed(detail: impl Into<String>) -> DecodeError {
    DecodeError::new(Reason::UdpMalformed, detail)
}

fn bad(detail: impl Into<String>) -> DecodeError {
    DecodeError::new(Reason::BadRecord, detail)
}

fn number(o: &Obj, key: &str, at: &str) -> Result<Option<f64>, DecodeError> {
    match o.get(key) {
        None => Ok(None),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(DecodeError::new(
                Reason::NonFinite,
                format!("{at}`{key}`: not a finite number"),
            )),
        },
        Some(v) => Err(bad(format!(
            "{at}`{key}`: expected a number, got {}",
            json_kind(v)
        ))),
    }
}

fn required(o: &Obj, key: &str, at: &str) -> Result<f64, DecodeError> {
    number(o, key, at)?.ok_or_else(|| bad(format!("{at}missing key `{key}`")))
}

fn angle(o: &Obj, key: &str) -> Result<f64, DecodeError> {
    let a = number(o, key, "")?.unwrap_or(0.0);
    if !(-std::f64::consts::PI..=std::f64::consts::PI).contains(&a) {
        return Err(bad(format!("`{key}` = {a} outside [-pi, pi]")));
    }
    Ok(a)
}

fn camera_t(t: f64) -> Result<u64, DecodeError> {
    if !t.is_finite() {
        return Err(DecodeError::new(Reason::NonFinite, "`camera_t` not finite"));
    }
    if !(0.0..=MAX_CAMERA_T).contains(&t) {
        return Err(bad(format!(
            "`camera_t` = {t} outside [0, {MAX_CAMERA_T:e}] s"
        )));
    }
    Ok((t * 1e9).round() as u64)
}

fn confidence_ok(c: f64, at: &str) -> Result<(), DecodeError> {
    if !(0.0..=1.0).contains(&c) {
        return Err(DecodeError::new(
            Reason::ConfidenceOutOfRange,
            format!("{at}`confidence` = {c} outside [0, 1]"),
        ));
    }
    Ok(())
}

impl DatagramDecoder {
    /// A decoder projecting camera points with `config.camera`.
    pub fn new(config: &IntakeConfig) -> Self {
        Self {
            projection: CameraProjection::new(&config.camera),
        }
    }

    /// Decodes one datagram: the binary form when it starts with [`MAGIC`],
    /// JSON otherwise.
    pub fn decode(&self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        if bytes.starts_with(&MAGIC) {
            decode_binary(bytes)
        } else {
            self.decode_json(bytes)
        }
    }

    /// Decodes the JSON form.
    pub fn decode_json(&self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        let value: Value =
            serde_json::from_slice(bytes).map_err(|e| malformed(format!("not JSON: {e}")))?;
        let Value::Object(o) = value else {
            return Err(malformed(format!(
                "expected a JSON object, got {}",
                json_kind(&value)
            )));
        };
        match o.get("type") {
            None => {}
            Some(Value::String(s)) if s == "landmarks" => {}
            Some(v) => {
                return Err(bad(format!("`type`: expected \"landmarks\", got {v}")));
            }
        }
        number(&o, "t", "")?;
        let stamp_ns = camera_t(required(&o, "camera_t", "")?)?;
        let head_yaw = angle(&o, "head_yaw")?;
        let head_pitch = angle(&o, "head_pitch")?;
        let list = match o.get("observations") {
            None => return Err(bad("missing key `observations`")),
            Some(Value::Array(a)) => a,
            Some(v) => {
                return Err(bad(format!(
                    "`observations`: expected an array, got {}",
                    json_kind(v)
                )));
            }
        };
        if list.len() > MAX_LANDMARKS {
            return Err(DecodeError::new(
                Reason::CountOverCapacity,
                format!("{} observations, at most {MAX_LANDMARKS}", list.len()),
            ));
        }
        let mut out = Decoded {
            frame: LandmarkFrame::default(),
            dropped: [0; Reason::COUNT],
        };
        out.frame.header.stamp_ns = stamp_ns;
        for (i, v) in list.iter().enumerate() {
            let at = format!("observations[{i}]: ");
            let Value::Object(ob) = v else {
                return Err(bad(format!("{at}expected an object, got {}", json_kind(v))));
            };
            let label = match ob.get("label") {
                None => return Err(bad(format!("{at}missing key `label`"))),
                Some(Value::String(s)) => Label::from_name(s),
                Some(v) => {
                    return Err(bad(format!(
                        "{at}`label`: expected a string, got {}",
                        json_kind(v)
                    )));
                }
            };
            let confidence = number(ob, "confidence", &at)?.unwrap_or(1.0);
            confidence_ok(confidence, &at)?;
            let (x, y) = match ob.get("p") {
                Some(p) => {
                    if ob.contains_key("x") || ob.contains_key("y") {
                        return Err(bad(format!("{at}give either `x`, `y` or `p`, not both")));
                    }
                    let p = self.point(p, &at)?;
                    let b = self.projection.to_body(p, head_yaw, head_pitch);
                    (b[0], b[1])
                }
                None => (required(ob, "x", &at)?, required(ob, "y", &at)?),
            };
            let Some(label) = label else {
                out.dropped[Reason::UnknownLabel.code()] += 1;
                continue;
            };
            out.frame.push(Landmark {
                label: label as u8,
                _pad: [0; 3],
                confidence: confidence as f32,
                x,
                y,
            });
        }
        Ok(out)
    }

    fn point(&self, p: &Value, at: &str) -> Result<[f64; 3], DecodeError> {
        let Value::Array(a) = p else {
            return Err(bad(format!(
                "{at}`p`: expected an array of 3 numbers, got {}",
                json_kind(p)
            )));
        };
        if a.len() != 3 {
            return Err(bad(format!("{at}`p`: expected 3 numbers, got {}", a.len())));
        }
        let mut out = [0.0; 3];
        for (k, v) in a.iter().enumerate() {
            out[k] = match v {
                Value::Number(n) => n.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    DecodeError::new(Reason::NonFinite, format!("{at}`p[{k}]` not finite"))
                })?,
                v => {
                    return Err(bad(format!(
                        "{at}`p[{k}]`: expected a number, got {}",
                        json_kind(v)
                    )));
                }
            };
        }
        if out[2] <= 0.0 {
            return Err(bad(format!(
                "{at}`p` = {out:?} is not in front of the camera (z <= 0)"
            )));
        }
        Ok(out)
    }
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

/// Decodes the binary form (see the module docs).
pub fn decode_binary(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    if bytes.len() < BINARY_HEADER_LEN {
        return Err(malformed(format!(
            "binary datagram of {} bytes, shorter than its {BINARY_HEADER_LEN}-byte header",
            bytes.len()
        )));
    }
    if bytes[..4] != MAGIC {
        return Err(malformed("bad magic"));
    }
    if bytes[4] != VERSION {
        return Err(malformed(format!(
            "binary version {}, expected {VERSION}",
            bytes[4]
        )));
    }
    if bytes[5] != 0 {
        return Err(malformed(format!(
            "reserved byte is {}, expected 0",
            bytes[5]
        )));
    }
    let n = u16::from_le_bytes([bytes[6], bytes[7]]) as usize;
    if n > MAX_LANDMARKS {
        return Err(DecodeError::new(
            Reason::CountOverCapacity,
            format!("count {n}, at most {MAX_LANDMARKS}"),
        ));
    }
    let want = BINARY_HEADER_LEN + n * BINARY_LANDMARK_LEN;
    if bytes.len() != want {
        return Err(malformed(format!(
            "{} bytes for count {n}, expected {want}",
            bytes.len()
        )));
    }
    let mut out = Decoded {
        frame: LandmarkFrame::default(),
        dropped: [0; Reason::COUNT],
    };
    out.frame.header.stamp_ns = camera_t(f64_at(bytes, 8))?;
    for i in 0..n {
        let o = BINARY_HEADER_LEN + i * BINARY_LANDMARK_LEN;
        let label = bytes[o];
        let confidence =
            f32::from_le_bytes([bytes[o + 1], bytes[o + 2], bytes[o + 3], bytes[o + 4]]);
        let (x, y) = (f64_at(bytes, o + 5), f64_at(bytes, o + 13));
        if !(confidence.is_finite() && x.is_finite() && y.is_finite()) {
            return Err(DecodeError::new(
                Reason::NonFinite,
                format!("landmark {i}: non-finite confidence or position"),
            ));
        }
        confidence_ok(confidence as f64, &format!("landmark {i}: "))?;
        if Label::from_code(label).is_none() {
            out.dropped[Reason::UnknownLabel.code()] += 1;
            continue;
        }
        out.frame.push(Landmark {
            label,
            _pad: [0; 3],
            confidence,
            x,
            y,
        });
    }
    Ok(out)
}

/// Encodes landmarks in the binary form (for senders in Rust and tests).
pub fn encode_binary(camera_t: f64, landmarks: &[Landmark]) -> Vec<u8> {
    let mut b = Vec::with_capacity(BINARY_HEADER_LEN + landmarks.len() * BINARY_LANDMARK_LEN);
    b.extend_from_slice(&MAGIC);
    b.push(VERSION);
    b.push(0);
    b.extend_from_slice(&(landmarks.len() as u16).to_le_bytes());
    b.extend_from_slice(&camera_t.to_le_bytes());
    for l in landmarks {
        b.push(l.label);
        b.extend_from_slice(&l.confidence.to_le_bytes());
        b.extend_from_slice(&l.x.to_le_bytes());
        b.extend_from_slice(&l.y.to_le_bytes());
    }
    b
}

/// What one received datagram became.
// The frame travels by value (no allocation per datagram), like
// `AdapterEvent`.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Datagram {
    /// A decoded frame.
    Frame(Decoded),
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
                Ok(()) => self.decoder.decode(&self.buf[..len]),
            };
            f(match got {
                Ok(d) => Datagram::Frame(d),
                Err(error) => Datagram::Rejected { error, from },
            });
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn decoder() -> DatagramDecoder {
        DatagramDecoder::new(&IntakeConfig::default())
    }

    fn lm(label: u8, confidence: f32, x: f64, y: f64) -> Landmark {
        Landmark {
            label,
            _pad: [0; 3],
            confidence,
            x,
            y,
        }
    }

    fn code_of(bytes: &[u8]) -> Reason {
        match decoder().decode(bytes) {
            Ok(d) => panic!("{:?} accepted: {d:?}", String::from_utf8_lossy(bytes)),
            Err(e) => e.reason,
        }
    }

    #[test]
    fn a_json_frame_decodes() {
        let d = decoder()
            .decode(br#"{"type":"landmarks","t":1.0,"camera_t":1.25,"observations":[{"label":"T","x":2.5,"y":-1.0,"confidence":0.5},{"label":"G","x":1.0,"y":0.0}],"extra":[1]}"#)
            .unwrap();
        assert_eq!(d.frame.header.stamp_ns, 1_250_000_000);
        assert_eq!(
            d.frame.landmarks(),
            &[lm(1, 0.5, 2.5, -1.0), lm(3, 1.0, 1.0, 0.0)]
        );
        assert_eq!(d.dropped, [0; Reason::COUNT]);
    }

    #[test]
    fn json_rejections_carry_their_reason() {
        let cases: &[(&str, Reason, &str)] = &[
            ("not json", Reason::UdpMalformed, "not JSON"),
            ("[1,2]", Reason::UdpMalformed, "an array"),
            (
                "{\"camera_t\":1.0,\"observations\":[]",
                Reason::UdpMalformed,
                "not JSON",
            ),
            (
                r#"{"camera_t":1e999,"observations":[]}"#,
                Reason::UdpMalformed,
                "not JSON",
            ),
            (
                r#"{"observations":[]}"#,
                Reason::BadRecord,
                "missing key `camera_t`",
            ),
            (
                r#"{"camera_t":1.0}"#,
                Reason::BadRecord,
                "missing key `observations`",
            ),
            (
                r#"{"camera_t":"1.0","observations":[]}"#,
                Reason::BadRecord,
                "expected a number, got a string",
            ),
            (
                r#"{"camera_t":1.0,"observations":{}}"#,
                Reason::BadRecord,
                "expected an array",
            ),
            (
                r#"{"camera_t":-1.0,"observations":[]}"#,
                Reason::BadRecord,
                "outside [0",
            ),
            (
                r#"{"camera_t":2e10,"observations":[]}"#,
                Reason::BadRecord,
                "outside [0",
            ),
            (
                r#"{"type":"imu","camera_t":1.0,"observations":[]}"#,
                Reason::BadRecord,
                "`type`",
            ),
            (
                r#"{"camera_t":1.0,"t":true,"observations":[]}"#,
                Reason::BadRecord,
                "`t`",
            ),
            (
                r#"{"camera_t":1.0,"head_yaw":4.0,"observations":[]}"#,
                Reason::BadRecord,
                "head_yaw",
            ),
            (
                r#"{"camera_t":1.0,"observations":[3]}"#,
                Reason::BadRecord,
                "observations[0]: expected an object",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"x":1,"y":1}]}"#,
                Reason::BadRecord,
                "missing key `label`",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":2,"x":1,"y":1}]}"#,
                Reason::BadRecord,
                "`label`: expected a string",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","y":1}]}"#,
                Reason::BadRecord,
                "missing key `x`",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","x":null,"y":1}]}"#,
                Reason::BadRecord,
                "got null",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","x":1,"y":1,"confidence":1.5}]}"#,
                Reason::ConfidenceOutOfRange,
                "confidence",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","x":1,"y":1,"confidence":-0.1}]}"#,
                Reason::ConfidenceOutOfRange,
                "confidence",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,2]}]}"#,
                Reason::BadRecord,
                "expected 3 numbers",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,2,-3]}]}"#,
                Reason::BadRecord,
                "in front",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","p":[1,"2",3]}]}"#,
                Reason::BadRecord,
                "p[1]",
            ),
            (
                r#"{"camera_t":1.0,"observations":[{"label":"L","p":[0,0,3],"x":1}]}"#,
                Reason::BadRecord,
                "not both",
            ),
        ];
        for (text, code, needle) in cases {
            let e = decoder().decode(text.as_bytes()).unwrap_err();
            assert_eq!(e.reason, *code, "{text}: {e}");
            assert!(e.detail.contains(needle), "{text}: {e:?} lacks {needle:?}");
        }
    }

    #[test]
    fn too_many_observations_reject_the_datagram() {
        let one = r#"{"label":"L","x":1,"y":1}"#;
        let ok = format!(
            r#"{{"camera_t":1,"observations":[{}]}}"#,
            vec![one; MAX_LANDMARKS].join(",")
        );
        assert_eq!(decoder().decode(ok.as_bytes()).unwrap().frame.count, 32);
        let over = format!(
            r#"{{"camera_t":1,"observations":[{}]}}"#,
            vec![one; MAX_LANDMARKS + 1].join(",")
        );
        assert_eq!(code_of(over.as_bytes()), Reason::CountOverCapacity);
    }

    #[test]
    fn unknown_labels_are_dropped_and_counted() {
        let d = decoder()
            .decode(br#"{"camera_t":1,"observations":[{"label":"Q","x":1,"y":1},{"label":"X","x":2,"y":0}]}"#)
            .unwrap();
        assert_eq!(d.dropped[Reason::UnknownLabel.code()], 1);
        assert_eq!(d.frame.landmarks(), &[lm(2, 1.0, 2.0, 0.0)]);
        let b = encode_binary(1.0, &[lm(9, 1.0, 1.0, 1.0), lm(0, 0.5, 1.0, 1.0)]);
        let d = decode_binary(&b).unwrap();
        assert_eq!(d.dropped[Reason::UnknownLabel.code()], 1);
        assert_eq!(d.frame.landmarks(), &[lm(0, 0.5, 1.0, 1.0)]);
    }

    #[test]
    fn the_binary_form_round_trips() {
        let ls = [lm(0, 0.25, 1.5, -2.0), lm(3, 1.0, 4.0, 0.5)];
        let b = encode_binary(3.5, &ls);
        assert_eq!(b.len(), BINARY_HEADER_LEN + 2 * BINARY_LANDMARK_LEN);
        assert_eq!(&b[..8], &[b'C', b'L', b'P', b'D', 1, 0, 2, 0]);
        let d = decoder().decode(&b).unwrap();
        assert_eq!(d.frame.header.stamp_ns, 3_500_000_000);
        assert_eq!(d.frame.landmarks(), &ls);
    }

    #[test]
    fn binary_rejections_carry_their_reason() {
        let good = encode_binary(1.0, &[lm(0, 0.5, 1.0, 1.0)]);
        let edit = |f: &dyn Fn(&mut Vec<u8>)| {
            let mut b = good.clone();
            f(&mut b);
            b
        };
        let cases: Vec<(Vec<u8>, Reason)> = vec![
            (good[..10].to_vec(), Reason::UdpMalformed),
            (edit(&|b| b[4] = 2), Reason::UdpMalformed),
            (edit(&|b| b[5] = 1), Reason::UdpMalformed),
            (edit(&|b| b.push(0)), Reason::UdpMalformed),
            (edit(&|b| b.truncate(b.len() - 1)), Reason::UdpMalformed),
            (edit(&|b| b[6] = 2), Reason::UdpMalformed),
            (edit(&|b| b[6] = 33), Reason::CountOverCapacity),
            (
                edit(&|b| b[8..16].copy_from_slice(&f64::NAN.to_le_bytes())),
                Reason::NonFinite,
            ),
            (
                edit(&|b| b[8..16].copy_from_slice(&(-1.0f64).to_le_bytes())),
                Reason::BadRecord,
            ),
            (
                edit(&|b| b[17..21].copy_from_slice(&f32::INFINITY.to_le_bytes())),
                Reason::NonFinite,
            ),
            (
                edit(&|b| b[17..21].copy_from_slice(&2.0f32.to_le_bytes())),
                Reason::ConfidenceOutOfRange,
            ),
            (
                edit(&|b| b[21..29].copy_from_slice(&f64::NAN.to_le_bytes())),
                Reason::NonFinite,
            ),
            (
                edit(&|b| b[29..37].copy_from_slice(&f64::NEG_INFINITY.to_le_bytes())),
                Reason::NonFinite,
            ),
        ];
        assert!(decode_binary(&good).is_ok());
        for (i, (b, code)) in cases.iter().enumerate() {
            assert_eq!(decode_binary(b).unwrap_err().reason, *code, "case {i}");
        }
        // the magic chooses the binary decoder; a near-miss is JSON (malformed)
        assert_eq!(code_of(b"CLPX\x01\x00\x00\x00"), Reason::UdpMalformed);
    }

    #[test]
    fn senders_and_sizes_are_admitted_by_the_config() {
        let allow = IntakeConfig::default().allow_list();
        let lo: IpAddr = "127.0.0.1".parse().unwrap();
        assert_eq!(admit(&allow, lo, 100, 8192), Ok(()));
        assert_eq!(admit(&allow, "::1".parse().unwrap(), 100, 8192), Ok(()));
        assert_eq!(
            admit(&allow, "10.1.2.3".parse().unwrap(), 100, 8192),
            Err(Reason::UdpNotAllowed)
        );
        assert_eq!(admit(&allow, lo, 8193, 8192), Err(Reason::UdpOversize));
        assert_eq!(admit(&[], lo, 1, 8192), Err(Reason::UdpNotAllowed));
    }

    #[test]
    fn camera_points_project_with_the_mount_and_head() {
        // level camera 1 m up: a point 4 m ahead on the ground is 1 m below
        // the optical axis (y down)
        let mut c = IntakeConfig::default();
        c.camera.translation = [0.1, 0.0, 1.0];
        let p = CameraProjection::new(&c.camera);
        let b = p.to_body([0.0, 1.0, 4.0], 0.0, 0.0);
        assert!(
            (b[0] - 4.1).abs() < 1e-12 && b[1].abs() < 1e-12 && b[2].abs() < 1e-12,
            "{b:?}"
        );
        // a point to the right (x optical) is at negative body y
        let b = p.to_body([2.0, 1.0, 4.0], 0.0, 0.0);
        assert!((b[1] + 2.0).abs() < 1e-12, "{b:?}");
        // the head turned left by 90 degrees: ahead becomes left
        let b = p.to_body([0.0, 1.0, 4.0], FRAC_PI_2, 0.0);
        assert!(b[0].abs() < 1e-12 && (b[1] - 4.1).abs() < 1e-12, "{b:?}");
        // the mount pitched down 45 degrees at 1 m: the optical axis meets
        // the ground 1 m ahead
        c.camera.translation = [0.0, 0.0, 1.0];
        c.camera.pitch = std::f64::consts::FRAC_PI_4;
        let p = CameraProjection::new(&c.camera);
        let b = p.to_body([0.0, 0.0, 2f64.sqrt()], 0.0, 0.0);
        assert!((b[0] - 1.0).abs() < 1e-12 && b[2].abs() < 1e-12, "{b:?}");
        // the same with the mount level and the head pitched down
        c.camera.pitch = 0.0;
        let p = CameraProjection::new(&c.camera);
        let b = p.to_body([0.0, 0.0, 2f64.sqrt()], 0.0, std::f64::consts::FRAC_PI_4);
        assert!(b[0] > 0.0 && b[2] < 1.0, "{b:?}");
    }

    #[test]
    fn json_camera_points_become_ground_positions() {
        let mut c = IntakeConfig::default();
        c.camera.translation = [0.0, 0.0, 1.0];
        let d = DatagramDecoder::new(&c)
            .decode(br#"{"camera_t":2,"head_yaw":0.0,"observations":[{"label":"L","p":[-0.5,1.0,3.0],"confidence":0.8}]}"#)
            .unwrap();
        let l = d.frame.landmarks()[0];
        assert!(
            (l.x - 3.0).abs() < 1e-12 && (l.y - 0.5).abs() < 1e-12,
            "{l:?}"
        );
        assert_eq!(l.confidence, 0.8);
    }

    #[test]
    fn a_real_socket_admits_decodes_and_rejects() {
        let c = IntakeConfig {
            udp_bind: Some("127.0.0.1:0".into()),
            udp_max_datagram: 64,
            ..IntakeConfig::default()
        };
        let mut input = UdpInput::bind(&c).unwrap().unwrap();
        let to = input.local_addr().unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(br#"{"camera_t":1,"observations":[]}"#, to)
            .unwrap();
        tx.send_to(&[b' '; 65], to).unwrap();
        tx.send_to(b"{", to).unwrap();
        let mut got = Vec::new();
        for _ in 0..200 {
            input.poll(16, |d| got.push(d)).unwrap();
            if got.len() == 3 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(got.len(), 3, "{got:?}");
        assert!(matches!(&got[0], Datagram::Frame(d) if d.frame.header.stamp_ns == 1_000_000_000));
        assert!(
            matches!(&got[1], Datagram::Rejected { error, .. } if error.reason == Reason::UdpOversize)
        );
        assert!(
            matches!(&got[2], Datagram::Rejected { error, .. } if error.reason == Reason::UdpMalformed)
        );
        assert_eq!(
            input.poll(16, |_| {}).unwrap(),
            0,
            "nothing left, no blocking"
        );
    }

    #[test]
    fn a_bad_bind_address_is_a_clear_error() {
        let mut c = IntakeConfig::default();
        assert!(UdpInput::bind(&c).unwrap().is_none());
        c.udp_bind = Some("nowhere".into());
        let e = UdpInput::bind(&c).err().unwrap();
        assert!(e.contains("intake.udp_bind"), "{e}");
    }
}

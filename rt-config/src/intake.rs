//! `[intake]`: how the intake process validates and paces landmark frames
//! before the localizer sees them.
//!
//! The range limit is `vision.max_range` and the cap per frame is
//! `clap.max_landmarks` (one source of truth with the local path); this
//! section holds what only the intake decides.

use crate::error::Validator;
use serde::{Deserialize, Serialize};
use std::net::{IpAddr, SocketAddr};

/// Which detections the `clap.max_landmarks` cap keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KeepOrder {
    /// The closest first (the paper: near landmarks are the most precise).
    Closest,
    /// The most confident first (ties: the closer first).
    MostConfident,
}

/// `[intake]`: validation and pacing of landmark frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntakeConfig {
    /// Frames published per second at most; a flood above it is thinned,
    /// the newest frame wins, Hz. Default 100.
    pub max_rate_hz: f64,
    /// Frames that may go out back to back above `max_rate_hz` (a camera's
    /// frames delivered together after a stall of the sender or the
    /// network), refilled at `max_rate_hz`. Default 3.
    pub max_burst: u32,
    /// A frame's stamp may advance at most this much more than the host
    /// clock did since the previous accepted frame; further is "from the
    /// future", s. Default 0.05.
    pub max_future_s: f64,
    /// Detections below this confidence are dropped (counted); 0 keeps all.
    /// Default 0.
    pub confidence_threshold: f64,
    /// Which detections the `clap.max_landmarks` cap keeps: `closest` or
    /// `most-confident`. Default `closest`.
    pub keep: KeepOrder,
    /// After this many frames in a row rejected for their timestamps (going
    /// backwards or from the future), the source counts as restarted and its
    /// next frame is accepted as the new time base. Default 10.
    pub resync_after: u32,
    /// Local address (`IP:PORT`) the UDP adapter binds; absent: no UDP
    /// input. Default absent.
    pub udp_bind: Option<String>,
    /// Senders the UDP adapter accepts datagrams from: IPs or CIDRs
    /// (`192.168.1.0/24`); others are dropped and counted. Default the
    /// loopback addresses.
    pub udp_allow: Vec<String>,
    /// Largest datagram accepted, bytes; longer ones are rejected
    /// (counted). Default 8192.
    pub udp_max_datagram: usize,
    /// `[intake.camera]`: the camera mount, for detections given as 3-D
    /// points in the camera frame.
    pub camera: CameraMount,
}

/// `[intake.camera]`: where the camera sits on the head and how it is
/// turned. A detection's point in the camera's optical frame (x right, y
/// down, z forward) goes to the head frame by the mount (roll about x,
/// pitch about y, yaw about z, applied as `Rz(yaw) Ry(pitch) Rx(roll)`,
/// then the translation), and to the body frame by the frame's head yaw and
/// pitch (zero when the sender gives none); its ground-plane position is the
/// body point's (x, y).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraMount {
    /// Camera position in the head frame (x forward, y left, z up; at zero
    /// head angles the head frame is the body frame on the ground), m.
    /// Default [0, 0, 1.1].
    pub translation: [f64; 3],
    /// Mount roll, rad. Default 0.
    pub roll: f64,
    /// Mount pitch (positive looks down), rad. Default 0.
    pub pitch: f64,
    /// Mount yaw, rad. Default 0.
    pub yaw: f64,
}

impl Default for CameraMount {
    fn default() -> Self {
        Self {
            translation: [0.0, 0.0, 1.1],
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.0,
        }
    }
}

/// An allowed sender range: an address and a prefix length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cidr {
    /// Network address.
    pub addr: IpAddr,
    /// Prefix length, bits (32 or 128 for a single address).
    pub bits: u8,
}

impl Cidr {
    /// Parses `IP` or `IP/BITS`.
    pub fn parse(text: &str) -> Result<Cidr, String> {
        let (ip, bits) = match text.split_once('/') {
            Some((ip, b)) => (ip, Some(b)),
            None => (text, None),
        };
        let addr: IpAddr = ip
            .trim()
            .parse()
            .map_err(|_| format!("{text:?} is not an IP address or CIDR"))?;
        let max = if addr.is_ipv4() { 32 } else { 128 };
        let bits = match bits {
            None => max,
            Some(b) => match b.trim().parse::<u8>() {
                Ok(b) if b <= max => b,
                _ => return Err(format!("{text:?}: prefix length must be 0..={max}")),
            },
        };
        Ok(Cidr { addr, bits })
    }

    /// True when `ip` lies in the range (an IPv4-mapped IPv6 address counts
    /// as its IPv4 address).
    pub fn contains(&self, ip: IpAddr) -> bool {
        let ip = match ip {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
            v4 => v4,
        };
        let same = |a: u128, b: u128, width: u32| {
            let shift = width - self.bits as u32;
            shift >= width || (a >> shift) == (b >> shift)
        };
        match (self.addr, ip) {
            (IpAddr::V4(n), IpAddr::V4(a)) => same(u32::from(n).into(), u32::from(a).into(), 32),
            (IpAddr::V6(n), IpAddr::V6(a)) => same(n.into(), a.into(), 128),
            _ => false,
        }
    }
}

impl IntakeConfig {
    /// The parsed `udp_allow` list (entries that do not parse are left out;
    /// [`crate::Config::validate`] reports them).
    pub fn allow_list(&self) -> Vec<Cidr> {
        self.udp_allow
            .iter()
            .filter_map(|s| Cidr::parse(s).ok())
            .collect()
    }

    /// The parsed `udp_bind` address, if set and valid.
    pub fn udp_bind_addr(&self) -> Option<SocketAddr> {
        self.udp_bind.as_deref().and_then(|s| s.parse().ok())
    }
}

impl Default for IntakeConfig {
    fn default() -> Self {
        Self {
            max_rate_hz: 100.0,
            max_burst: 3,
            max_future_s: 0.05,
            confidence_threshold: 0.0,
            keep: KeepOrder::Closest,
            resync_after: 10,
            udp_bind: None,
            udp_allow: vec!["127.0.0.1/32".into(), "::1/128".into()],
            udp_max_datagram: 8192,
            camera: CameraMount::default(),
        }
    }
}

impl IntakeConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.in_range("intake.max_rate_hz", self.max_rate_hz, 1.0, 1000.0);
        v.count_in_range("intake.max_burst", self.max_burst as usize, 1, 100);
        v.positive("intake.max_future_s", self.max_future_s);
        v.in_range(
            "intake.confidence_threshold",
            self.confidence_threshold,
            0.0,
            1.0,
        );
        v.count_in_range("intake.resync_after", self.resync_after as usize, 1, 10_000);
        if let Some(b) = &self.udp_bind {
            v.check(
                b.parse::<SocketAddr>().is_ok(),
                "intake.udp_bind",
                &format!("{b:?} is not an IP:PORT address"),
            );
        }
        for a in &self.udp_allow {
            if let Err(m) = Cidr::parse(a) {
                v.check(false, "intake.udp_allow", &m);
            }
        }
        v.count_in_range("intake.udp_max_datagram", self.udp_max_datagram, 64, 65_507);
        let c = &self.camera;
        for (i, t) in c.translation.iter().enumerate() {
            v.in_range(&format!("intake.camera.translation[{i}]"), *t, -5.0, 5.0);
        }
        let pi = std::f64::consts::PI;
        v.in_range("intake.camera.roll", c.roll, -pi, pi);
        v.in_range("intake.camera.pitch", c.pitch, -pi, pi);
        v.in_range("intake.camera.yaw", c.yaw, -pi, pi);
    }
}

#[cfg(test)]
mod tests {
    use crate::Config;

    #[test]
    fn bad_values_name_their_key() {
        let cases: &[(&str, &str)] = &[
            ("[intake]\nmax_rate_hz = 0.0\n", "intake.max_rate_hz"),
            ("[intake]\nmax_future_s = -1.0\n", "intake.max_future_s"),
            (
                "[intake]\nconfidence_threshold = 1.5\n",
                "intake.confidence_threshold",
            ),
            ("[intake]\nresync_after = 0\n", "intake.resync_after"),
            ("[intake]\nkeep = \"random\"\n", "intake.keep"),
            ("[intake]\nmax_rate = 10.0\n", "unknown field"),
            ("[intake]\nudp_bind = \"localhost\"\n", "intake.udp_bind"),
            (
                "[intake]\nudp_allow = [\"10.0.0.0/33\"]\n",
                "intake.udp_allow",
            ),
            ("[intake]\nudp_allow = [\"robot\"]\n", "intake.udp_allow"),
            (
                "[intake]\nudp_max_datagram = 10\n",
                "intake.udp_max_datagram",
            ),
            ("[intake.camera]\npitch = 4.0\n", "intake.camera.pitch"),
            (
                "[intake.camera]\ntranslation = [0.0, 0.0, 9.0]\n",
                "intake.camera.translation[2]",
            ),
            ("[intake.camera]\nheight = 1.0\n", "unknown field"),
        ];
        for (text, needle) in cases {
            let e = Config::from_toml_str(text, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e:?} lacks {needle:?}");
        }
    }

    #[test]
    fn cidrs_match_their_ranges() {
        use super::Cidr;
        let c = Cidr::parse("192.168.1.0/24").unwrap();
        assert!(c.contains("192.168.1.77".parse().unwrap()));
        assert!(!c.contains("192.168.2.1".parse().unwrap()));
        assert!(
            c.contains("::ffff:192.168.1.5".parse().unwrap()),
            "mapped v4"
        );
        assert!(!c.contains("::1".parse().unwrap()));
        let one = Cidr::parse("10.0.0.5").unwrap();
        assert!(one.contains("10.0.0.5".parse().unwrap()));
        assert!(!one.contains("10.0.0.6".parse().unwrap()));
        let all = Cidr::parse("0.0.0.0/0").unwrap();
        assert!(all.contains("8.8.8.8".parse().unwrap()));
        let v6 = Cidr::parse("fd00::/8").unwrap();
        assert!(v6.contains("fd12::1".parse().unwrap()));
        assert!(!v6.contains("fe80::1".parse().unwrap()));
        assert!(Cidr::parse("::1/129").is_err());
    }

    #[test]
    fn keep_order_parses() {
        let c = Config::from_toml_str("[intake]\nkeep = \"most-confident\"\n", None).unwrap();
        assert_eq!(c.intake.keep, super::KeepOrder::MostConfident);
    }
}

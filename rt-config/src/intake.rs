//! `[intake]`: how the intake process validates and paces landmark frames
//! before the localizer sees them.
//!
//! The range limit is `vision.max_range` and the cap per frame is
//! `clap.max_landmarks` (one source of truth with the local path); this
//! section holds what only the intake decides.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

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
}

impl Default for IntakeConfig {
    fn default() -> Self {
        Self {
            max_rate_hz: 100.0,
            max_future_s: 0.05,
            confidence_threshold: 0.0,
            keep: KeepOrder::Closest,
            resync_after: 10,
        }
    }
}

impl IntakeConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.in_range("intake.max_rate_hz", self.max_rate_hz, 1.0, 1000.0);
        v.positive("intake.max_future_s", self.max_future_s);
        v.in_range(
            "intake.confidence_threshold",
            self.confidence_threshold,
            0.0,
            1.0,
        );
        v.count_in_range("intake.resync_after", self.resync_after as usize, 1, 10_000);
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
        ];
        for (text, needle) in cases {
            let e = Config::from_toml_str(text, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e:?} lacks {needle:?}");
        }
    }

    #[test]
    fn keep_order_parses() {
        let c = Config::from_toml_str("[intake]\nkeep = \"most-confident\"\n", None).unwrap();
        assert_eq!(c.intake.keep, super::KeepOrder::MostConfident);
    }
}

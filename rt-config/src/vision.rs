//! The vision error model of the paper and the observation limits.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[vision]`: how good landmark observations are, and which are plausible.
///
/// The error model is the paper's ("Experimental Setup"): the position error
/// of a landmark as a share of its distance, by range band: below 2 m 1 %,
/// below 4 m 3 %, below 6 m 5 %, below 8 m 8 %, beyond 10 %. The matcher
/// derives its distance tolerances from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// Range bands `[upper_range_m, error_share]`, ascending by range.
    /// Default `[[2, 0.01], [4, 0.03], [6, 0.05], [8, 0.08]]`.
    pub error_bands: Vec<[f64; 2]>,
    /// Error share beyond the last band. Default 0.10.
    pub error_beyond: f64,
    /// The error shares are bounds (+-) of a uniform error; the standard
    /// deviation used is `share * range / sqrt(3)` when true, `share * range`
    /// when false. Default true.
    pub shares_are_bounds: bool,
    /// Per-axis standard deviation floor added in quadrature, m (detector
    /// pixel error, calibration). Default 0.02.
    pub sigma_floor: f64,
    /// Observations farther than this are rejected, m. Default 20.
    pub max_range: f64,
}

impl Default for VisionConfig {
    fn default() -> Self {
        Self {
            error_bands: vec![[2.0, 0.01], [4.0, 0.03], [6.0, 0.05], [8.0, 0.08]],
            error_beyond: 0.10,
            shares_are_bounds: true,
            sigma_floor: 0.02,
            max_range: 20.0,
        }
    }
}

impl VisionConfig {
    /// Error share (of range) for an observation at `range` m.
    pub fn error_share(&self, range: f64) -> f64 {
        for band in &self.error_bands {
            if range < band[0] {
                return band[1];
            }
        }
        self.error_beyond
    }

    /// Per-axis standard deviation of an observation at `range` m.
    pub fn position_sigma(&self, range: f64) -> f64 {
        let mut s = self.error_share(range) * range;
        if self.shares_are_bounds {
            s /= 3f64.sqrt();
        }
        s.hypot(self.sigma_floor)
    }

    pub(crate) fn validate(&self, v: &mut Validator) {
        let mut last = 0.0;
        for (i, band) in self.error_bands.iter().enumerate() {
            let key = format!("vision.error_bands[{i}]");
            v.positive(&key, band[0]);
            v.in_range(&key, band[1], 0.0, 1.0);
            v.check(band[0] > last, &key, "range bands must be ascending");
            last = band[0];
        }
        v.in_range("vision.error_beyond", self.error_beyond, 0.0, 1.0);
        v.non_negative("vision.sigma_floor", self.sigma_floor);
        v.positive("vision.max_range", self.max_range);
        v.check(
            self.error_beyond > 0.0 || self.sigma_floor > 0.0,
            "vision.sigma_floor",
            "must be positive when error_beyond is 0 (the matcher needs a tolerance)",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_bands() {
        let v = VisionConfig::default();
        assert_eq!(v.error_share(1.0), 0.01);
        assert_eq!(v.error_share(3.0), 0.03);
        assert_eq!(v.error_share(5.0), 0.05);
        assert_eq!(v.error_share(7.0), 0.08);
        assert_eq!(v.error_share(9.0), 0.10);
        assert!(v.position_sigma(9.0) > v.position_sigma(1.0));
    }
}

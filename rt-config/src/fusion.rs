//! `[fusion]`: the particle filter and its resets.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[fusion]`: particle filter parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FusionConfig {
    /// Number of particles. Default 500.
    pub particles: usize,
    /// RNG seed. Default 1.
    pub seed: u64,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            particles: 500,
            seed: 1,
        }
    }
}

impl FusionConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range("fusion.particles", self.particles, 1, 1_000_000);
    }
}

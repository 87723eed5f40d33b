//! `[inekf]`: the contact-aided invariant EKF.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[inekf]`: noise model and guards of the InEKF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InekfConfig {
    /// Longest accepted interval between IMU samples, s; longer gaps are rejected. Default 0.05.
    pub max_dt_s: f64,
    /// Maximum number of feet tracked. Default 2.
    pub max_feet: usize,
}

impl Default for InekfConfig {
    fn default() -> Self {
        Self {
            max_dt_s: 0.05,
            max_feet: 2,
        }
    }
}

impl InekfConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.positive("inekf.max_dt_s", self.max_dt_s);
        v.count_in_range("inekf.max_feet", self.max_feet, 1, shared_types::MAX_FEET);
    }
}

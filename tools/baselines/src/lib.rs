//! The baseline localizers CLAP is compared against in the paper's
//! "Results": augmented Monte Carlo localization ([`Amcl`], Thrun, Burgard,
//! Fox, *Probabilistic Robotics*, table 8.3) and Iterative Landmark Matching
//! ([`Ilm`], an ICP variant, Hou et al. 2025), the latter with an optional
//! RANSAC front end ([`IlmVariant::Ransac`]).
//!
//! Each is a [`claploc_offline::Localizer`] driven by the same odometry and
//! landmark frames as CLAP, configured from `[amcl]` / `[ilm]` of
//! [`rt_config::Config`], deterministic for a given seed, and allocation-free
//! per step after construction.
//!
//! Observations are screened the same way for every method
//! ([`observations`]): non-finite values and ranges beyond
//! `vision.max_range` are rejected and counted, and at most
//! `clap.max_landmarks` are used per frame, closest first (the intake limit
//! of the pipeline, so that every method sees the same landmarks).
#![warn(missing_docs)]

mod amcl;
mod ilm;
mod map_index;
mod observations;
mod odometry;

pub use amcl::Amcl;
pub use ilm::{Ilm, IlmVariant};

use rt_config::ConfigError;
use std::fmt;

/// Why a baseline cannot be constructed.
#[derive(Debug, Clone, PartialEq)]
pub enum BaselineError {
    /// The configuration does not validate.
    Config(ConfigError),
    /// The landmark map has no landmarks.
    EmptyMap,
    /// The initial pose has a non-finite component.
    NonFiniteInitialPose,
}

impl fmt::Display for BaselineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BaselineError::Config(e) => write!(f, "invalid config: {e}"),
            BaselineError::EmptyMap => write!(f, "the landmark map has no landmarks"),
            BaselineError::NonFiniteInitialPose => {
                write!(f, "the initial pose has a non-finite component")
            }
        }
    }
}

impl std::error::Error for BaselineError {}

impl From<ConfigError> for BaselineError {
    fn from(e: ConfigError) -> Self {
        BaselineError::Config(e)
    }
}

/// Counters of input a baseline skipped (reported, never fatal).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InputCounters {
    /// Observations rejected: non-finite, or beyond `vision.max_range`.
    pub rejected_observations: u64,
    /// Observations dropped because the frame held more than `clap.max_landmarks`.
    pub dropped_observations: u64,
    /// Odometry poses rejected for a non-finite component.
    pub rejected_odometry: u64,
    /// Landmark frames received.
    pub frames: u64,
}

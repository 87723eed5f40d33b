//! The CLAP method of the offline run: the same three steps the real-time
//! processes run, composed in one process on scenario time:
//!
//! * the local path ([`ClapLocal`], the clap-local process) on every
//!   landmark frame, with the fused pose as prior;
//! * the global verifier ([`KMeansVerifier`], the global-verifier process)
//!   at `verifier.rate_hz`, and on every frame while recovering from a fall
//!   or while the local path has lost its support (`verifier.lost_after_frames`);
//! * the merge stage ([`FusionStage`], the fusion process): the particle
//!   filter (or Alg. 1's direct replacement with `localize.particle_filter =
//!   false`), bootstrapping, the reset policy, falls.

use crate::{Localizer, PoseOutput};
use clap_local::{ClapLocal, RawObservation};
use claploc_geometry::Pose;
use fusion::{FusionStage, Measurement};
use global_verifier::KMeansVerifier;
use rt_config::{Config, ConfigError};
use scenario::Observation;

/// CLAP: local path, verifier and merge stage.
pub struct ClapLocalizer {
    local: ClapLocal,
    verifier: KMeansVerifier,
    stage: FusionStage,
    verify_period: f64,
    next_verify: f64,
    last_odometry: Pose,
    fallen: bool,
    /// Frames in a row with hypotheses but no local estimate.
    unsupported_frames: u32,
    lost_after_frames: u32,
}

impl ClapLocalizer {
    /// A localizer for the config; `initial` is the scenario's initial pose.
    pub fn new(config: &Config, initial: Option<Pose>) -> Result<Self, ConfigError> {
        Ok(Self {
            local: ClapLocal::new(config)?,
            verifier: KMeansVerifier::new(config)?,
            stage: FusionStage::new(config, initial),
            verify_period: 1.0 / config.verifier.rate_hz,
            next_verify: 0.0,
            last_odometry: Pose::IDENTITY,
            fallen: false,
            unsupported_frames: 0,
            lost_after_frames: config.verifier.lost_after_frames,
        })
    }

    /// Counters of the local path by reason code.
    pub fn local_counters(&self) -> &[u64] {
        self.local.counters()
    }

    fn verify(&mut self) {
        let prior = self.stage.prior();
        if let Some(g) = self.verifier.step(&self.last_odometry, prior) {
            let support = self
                .stage
                .pose()
                .map_or(0, |p| self.verifier.support_near(&p));
            let odometry = self.last_odometry;
            self.stage.global(&g, support, &odometry);
        }
    }
}

impl Localizer for ClapLocalizer {
    fn odometry(&mut self, t: f64, odometry: &Pose) {
        self.last_odometry = *odometry;
        if self.stage.odometry(t, odometry, self.fallen) {
            self.verifier.clear();
        }
        if t >= self.next_verify {
            self.next_verify = t + self.verify_period;
            self.verify();
        }
    }

    fn landmarks(&mut self, t: f64, observations: &[Observation]) {
        self.local
            .set_observations(observations.iter().map(|o| RawObservation {
                label: o.label as u8,
                x: o.x,
                y: o.y,
            }));
        self.local.generate();
        let odometry = self.last_odometry;
        let recovering = self.stage.recovering();
        if recovering {
            // the heading is lost: no pose to gate by, the verifier answers now
            self.verifier.push_frame(
                &odometry,
                self.local.pool_hypotheses(None).map(|h| (h.pose, h.weight)),
            );
            if !self.local.hypotheses().is_empty() {
                self.verify();
            }
        }
        let estimate = self.stage.pose().and_then(|p| self.local.cluster(&p));
        if !recovering {
            // the frame's own estimate confirms the pose its foreign
            // observations are judged by (clap_local::ClapLocal::pool_hypotheses)
            self.verifier.push_frame(
                &odometry,
                self.local
                    .pool_hypotheses(estimate.as_ref().map(|e| &e.pose))
                    .map(|h| (h.pose, h.weight)),
            );
            // as the verifier process does from the local estimates it reads
            self.unsupported_frames = match estimate {
                Some(_) => 0,
                None if self.local.hypotheses().is_empty() => self.unsupported_frames,
                None => self.unsupported_frames.saturating_add(1),
            };
            if self.lost_after_frames > 0 && self.unsupported_frames >= self.lost_after_frames {
                self.verify();
            }
        }
        if let Some(e) = estimate {
            self.stage.local(
                t,
                &Measurement {
                    pose: e.pose,
                    cov: e.cov,
                    support: e.support,
                },
            );
        }
    }

    fn fall(&mut self, _t: f64, fallen: bool) {
        // takes effect with the odometry sample that follows
        self.fallen = fallen;
    }

    fn output(&self) -> PoseOutput {
        let o = self.stage.output();
        PoseOutput {
            pose: o.pose,
            status: o.status,
            local_support: o.local_support,
            global_support: o.global_support,
            resets: o.resets,
        }
    }
}

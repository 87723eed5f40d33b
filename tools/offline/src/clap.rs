//! The CLAP method of the offline run: the local path on every landmark
//! frame, the global verifier at its rate, the merge policy, and the pose
//! carried by odometry in between (paper Alg. 1 as a whole).

use crate::{Localizer, PoseOutput};
use clap_local::{ClapLocal, RawObservation};
use claploc_geometry::{Pose, PoseMetric};
use global_verifier::merge::{self, Decision};
use global_verifier::{KMeansVerifier, Prior};
use rt_config::{Config, ConfigError, MergeConfig, StartPrior};
use scenario::Observation;
use shared_types::pose_status;

/// CLAP without the particle filter: local estimate replaces the pose, the
/// verifier resets it when the merge policy says so.
pub struct ClapLocalizer {
    local: ClapLocal,
    verifier: KMeansVerifier,
    merge: MergeConfig,
    metric: PoseMetric,
    start_prior: StartPrior,
    verify_period: f64,
    odometry_only_after: f64,
    pose: Option<Pose>,
    last_odometry: Pose,
    have_odometry: bool,
    next_verify: f64,
    last_local_t: f64,
    now: f64,
    local_support: u32,
    global_support: u32,
    resets: u32,
}

impl ClapLocalizer {
    /// A localizer for the config; `initial` is the scenario's initial pose.
    pub fn new(config: &Config, initial: Option<Pose>) -> Result<Self, ConfigError> {
        Ok(Self {
            local: ClapLocal::new(config)?,
            verifier: KMeansVerifier::new(config)?,
            merge: config.merge.clone(),
            metric: PoseMetric {
                heading_scale: config.clap.heading_scale,
            },
            start_prior: config.localize.start_prior,
            verify_period: 1.0 / config.verifier.rate_hz,
            odometry_only_after: config.localize.odometry_only_after_s,
            pose: initial,
            last_odometry: Pose::IDENTITY,
            have_odometry: false,
            next_verify: 0.0,
            last_local_t: f64::NEG_INFINITY,
            now: 0.0,
            local_support: 0,
            global_support: 0,
            resets: 0,
        })
    }

    /// Counters of the local path by reason code.
    pub fn local_counters(&self) -> &[u64] {
        self.local.counters()
    }

    fn verify(&mut self) {
        let prior = match (self.pose, self.start_prior) {
            (Some(p), _) => Prior::Pose(p),
            (None, StartPrior::OwnHalf) => Prior::OwnHalf,
            (None, StartPrior::None) => Prior::None,
        };
        let Some(g) = self.verifier.step(&self.last_odometry, prior) else {
            return;
        };
        self.global_support = g.chosen_support();
        match self.pose {
            None => {
                // bootstrapping: the chosen centroid seeds the prior once it is
                // supported; with no start prior the tie cannot be broken
                if self.start_prior != StartPrior::None
                    && g.chosen_support() >= self.merge.min_support
                {
                    self.pose = Some(g.chosen_pose());
                }
            }
            Some(p) => {
                let support = self.verifier.support_near(&p);
                if let Decision::Reset(q) =
                    merge::decide(&self.merge, &self.metric, &p, support, &g)
                {
                    self.pose = Some(q);
                    self.resets += 1;
                }
            }
        }
    }
}

impl Localizer for ClapLocalizer {
    fn odometry(&mut self, t: f64, odometry: &Pose) {
        if self.have_odometry {
            if let Some(p) = self.pose {
                self.pose = Some(p.compose(&self.last_odometry.between(odometry)));
            }
        }
        self.last_odometry = *odometry;
        self.have_odometry = true;
        self.now = t;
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
        self.verifier.push_frame(
            &odometry,
            self.local.hypotheses().iter().map(|h| (h.pose, h.weight)),
        );
        if let Some(p) = self.pose {
            if let Some(e) = self.local.cluster(&p) {
                self.pose = Some(e.pose);
                self.local_support = e.support;
                self.last_local_t = t;
            }
        }
    }

    fn output(&self) -> PoseOutput {
        let (pose, mut status) = match self.pose {
            Some(p) => (p, pose_status::LOCALIZED),
            None => (Pose::IDENTITY, pose_status::NOT_LOCALIZED),
        };
        if self.now - self.last_local_t > self.odometry_only_after {
            status |= pose_status::ODOMETRY_ONLY;
        }
        PoseOutput {
            pose,
            status,
            local_support: self.local_support,
            global_support: self.global_support,
            resets: self.resets,
        }
    }
}

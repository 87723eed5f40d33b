//! The CLAP method of the offline run: the local path on every landmark
//! frame, the global verifier at its rate, the merge policy, and the pose
//! carried by odometry in between (paper Alg. 1 and Fig. 2 as a whole).
//!
//! With `localize.particle_filter` (the default) the pose is the particle
//! filter's: predicted with every odometry sample, weighted by every local
//! estimate, reset by the merge policy (the paper's framework). Without it,
//! each local estimate replaces the pose (Alg. 1 alone).

use crate::{Localizer, PoseOutput};
use clap_local::{ClapLocal, RawObservation};
use claploc_geometry::{Pose, PoseMetric};
use fusion::{Measurement, ParticleFilter};
use global_verifier::merge::{Decision, MergePolicy};
use global_verifier::{KMeansVerifier, Prior};
use rt_config::{Config, ConfigError, MergeConfig, StartPrior};
use scenario::Observation;
use shared_types::pose_status;

/// How the pose is kept between and across local estimates.
enum Track {
    /// Alg. 1 alone: the local estimate replaces the pose.
    Direct(Option<Pose>),
    /// The particle filter.
    Filter(Box<ParticleFilter>),
}

impl Track {
    fn pose(&self) -> Option<Pose> {
        match self {
            Track::Direct(p) => *p,
            Track::Filter(f) => f.initialized().then(|| f.estimate().pose),
        }
    }

    fn carry(&mut self, t: f64, last: &Pose, now: &Pose) {
        match self {
            Track::Direct(Some(p)) => *p = p.compose(&last.between(now)),
            Track::Direct(None) => {}
            Track::Filter(f) => f.predict(t, now),
        }
    }

    fn correct(&mut self, e: &clap_local::LocalEstimate) {
        match self {
            Track::Direct(p) => *p = Some(e.pose),
            Track::Filter(f) => {
                f.update(&Measurement {
                    pose: e.pose,
                    cov: e.cov,
                    support: e.support,
                });
            }
        }
    }

    fn reset(&mut self, pose: &Pose) {
        match self {
            Track::Direct(p) => *p = Some(*pose),
            Track::Filter(f) => f.reset(pose, None),
        }
    }

    fn widen_heading(&mut self) {
        if let Track::Filter(f) = self {
            f.widen_heading();
        }
    }
}

/// CLAP: local path, verifier, merge, and the pose track.
pub struct ClapLocalizer {
    local: ClapLocal,
    verifier: KMeansVerifier,
    merge: MergeConfig,
    policy: MergePolicy,
    start_prior: StartPrior,
    verify_period: f64,
    odometry_only_after: f64,
    track: Track,
    last_odometry: Pose,
    have_odometry: bool,
    next_verify: f64,
    last_local_t: f64,
    now: f64,
    local_support: u32,
    global_support: u32,
    resets: u32,
    /// A fall was seen and the verifier has not yet given the heading back.
    recovering: bool,
}

impl ClapLocalizer {
    /// A localizer for the config; `initial` is the scenario's initial pose.
    pub fn new(config: &Config, initial: Option<Pose>) -> Result<Self, ConfigError> {
        let mut track = if config.localize.particle_filter {
            Track::Filter(Box::new(ParticleFilter::new(&config.fusion)))
        } else {
            Track::Direct(None)
        };
        if let Some(p) = initial {
            track.reset(&p);
        }
        Ok(Self {
            local: ClapLocal::new(config)?,
            verifier: KMeansVerifier::new(config)?,
            merge: config.merge.clone(),
            policy: MergePolicy::new(
                &config.merge,
                PoseMetric {
                    heading_scale: config.clap.heading_scale,
                },
            ),
            start_prior: config.localize.start_prior,
            verify_period: 1.0 / config.verifier.rate_hz,
            odometry_only_after: config.localize.odometry_only_after_s,
            track,
            last_odometry: Pose::IDENTITY,
            have_odometry: false,
            next_verify: 0.0,
            last_local_t: f64::NEG_INFINITY,
            now: 0.0,
            local_support: 0,
            global_support: 0,
            resets: 0,
            recovering: false,
        })
    }

    /// After a fall: asks the verifier for an immediate answer on the
    /// hypotheses seen since, chosen by position only (the heading is not
    /// trusted); a supported answer resets the track.
    fn verify_after_fall(&mut self) {
        let Some(p) = self.track.pose() else {
            self.recovering = false;
            return;
        };
        let Some(g) = self.verifier.step(&self.last_odometry, Prior::Position(p)) else {
            return;
        };
        self.global_support = g.chosen_support();
        if g.chosen_support() >= self.merge.min_support {
            self.track.reset(&g.chosen_pose());
            self.resets += 1;
            self.recovering = false;
        }
    }

    /// Counters of the local path by reason code.
    pub fn local_counters(&self) -> &[u64] {
        self.local.counters()
    }

    fn verify(&mut self) {
        let pose = self.track.pose();
        let prior = match (pose, self.start_prior) {
            (Some(p), _) => Prior::Pose(p),
            (None, StartPrior::OwnHalf) => Prior::OwnHalf,
            (None, StartPrior::None) => Prior::None,
        };
        let Some(g) = self.verifier.step(&self.last_odometry, prior) else {
            return;
        };
        self.global_support = g.chosen_support();
        match pose {
            None => {
                // bootstrapping: the chosen centroid seeds the prior once it is
                // supported; with no start prior the tie cannot be broken
                if self.start_prior != StartPrior::None
                    && g.chosen_support() >= self.merge.min_support
                {
                    self.track.reset(&g.chosen_pose());
                }
            }
            Some(p) => {
                let support = self.verifier.support_near(&p);
                let odometry = self.last_odometry;
                if let Decision::Reset(q) = self.policy.step(&p, support, &g, &odometry) {
                    self.track.reset(&q);
                    self.resets += 1;
                }
            }
        }
    }
}

impl Localizer for ClapLocalizer {
    fn odometry(&mut self, t: f64, odometry: &Pose) {
        if self.have_odometry {
            let last = self.last_odometry;
            self.track.carry(t, &last, odometry);
        } else {
            self.track.carry(t, odometry, odometry);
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
        let frame_has_hypotheses = !self.local.hypotheses().is_empty();
        self.verifier.push_frame(
            &odometry,
            self.local.hypotheses().iter().map(|h| (h.pose, h.weight)),
        );
        if self.recovering && frame_has_hypotheses {
            self.verify_after_fall();
        }
        if let Some(p) = self.track.pose() {
            if let Some(e) = self.local.cluster(&p) {
                self.track.correct(&e);
                self.local_support = e.support;
                self.last_local_t = t;
            }
        }
    }

    fn fall(&mut self, _t: f64) {
        // the heading is lost while down: widen it, forget the hypotheses
        // carried with it, and let the verifier answer as soon as it can
        self.track.widen_heading();
        self.verifier.clear();
        self.policy.clear();
        self.recovering = true;
    }

    fn output(&self) -> PoseOutput {
        let (pose, mut status) = match self.track.pose() {
            Some(p) => (p, pose_status::LOCALIZED),
            None => (Pose::IDENTITY, pose_status::NOT_LOCALIZED),
        };
        if self.now - self.last_local_t > self.odometry_only_after {
            status |= pose_status::ODOMETRY_ONLY;
        }
        if self.recovering {
            status |= pose_status::FALLEN;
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

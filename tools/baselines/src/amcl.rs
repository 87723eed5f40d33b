//! Augmented Monte Carlo localization (Probabilistic Robotics, "PR", table 8.3).
//!
//! One filter update per landmark frame:
//!
//! 1. **Predict** every particle with the odometry increment accumulated
//!    since the previous frame plus motion noise. PR's
//!    `sample_motion_model_odometry` (table 5.6) decomposes the motion into
//!    rotate-translate-rotate, which degenerates for a humanoid that steps
//!    sideways (the first rotation is +-pi/2 for any tiny sideways step, and
//!    its noise `alpha1 * rot1^2` would be huge); we keep PR's four noise
//!    roles in the form ROS amcl uses for omnidirectional bases: the
//!    translation gets isotropic noise of variance `alpha3 trans^2 + alpha4
//!    rot^2` per axis, the heading `alpha1 rot^2 + alpha2 trans^2`, plus a
//!    small roughening (`jitter_*`, PR sec. 4.3.4).
//! 2. **Weight** each particle by the product over the frame's observations of
//!    `z_hit exp(-d^2 / (2 sigma(range)^2)) + z_rand`, `d` the distance from
//!    the observation (mapped with the particle) to the nearest same-label
//!    map landmark (PR table 6.3's likelihood field, with the map's
//!    landmarks as the field). The Gaussian is left unnormalised (peak 1):
//!    PR's `z_rand / z_max` floor becomes a floor relative to a perfect match
//!    at any range. With the normalised density a far landmark (large sigma)
//!    scores orders of magnitude below a near one, so `w_avg` would follow
//!    the view rather than the fit, and every glance at far landmarks would
//!    inject random particles (measured on a simulated walk: 28 % of the time
//!    diverged on clean data, mostly on the mirrored half).
//! 3. **Track** `w_avg` in the short- and long-term averages `w_fast`,
//!    `w_slow` (table 8.3 lines 10-12; both start at the first frame's
//!    `w_avg`, as in ROS amcl). `w_avg` is the mean over particles of
//!    the per-observation geometric mean of the likelihood, so that the
//!    averages do not jump with the number of landmarks in a frame.
//! 4. **Resample** with the low-variance sampler (PR table 4.4); each slot
//!    is instead a random pose with probability `max(0, 1 - w_fast/w_slow)`
//!    (table 8.3 lines 13-18), uniform over the field with its border (or
//!    the own half, `inject_own_half`).
//!
//! The output is the weighted mean of the particles before resampling
//! (circular mean for the heading; injected random particles carry no
//! weight yet, so they do not drag the mean), carried to every later
//! odometry time exactly with the increment since the frame.

use crate::map_index::MapIndex;
use crate::observations::ObservationBuffer;
use crate::odometry::OdometryIncrements;
use crate::{BaselineError, InputCounters};
use claploc_geometry::Pose;
use claploc_offline::{Localizer, PoseOutput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rt_config::{AmclConfig, Config, LandmarkMap, StartPrior, VisionConfig};
use scenario::Observation;
use shared_types::pose_status;

/// A particle: a pose hypothesis in the field frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Particle {
    x: f64,
    y: f64,
    theta: f64,
}

/// An axis-aligned sampling region for random particles, m.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Region {
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
}

/// Weighted statistics of the particle set at the last filter update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct CloudStats {
    x: f64,
    y: f64,
    /// Weighted mean of cos(theta).
    cos: f64,
    /// Weighted mean of sin(theta).
    sin: f64,
    /// Root of the trace of the position covariance, m.
    spread: f64,
}

/// Per-observation likelihood constants of the current frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ObservationTerm {
    /// 1 / (2 sigma^2), 1/m^2.
    inv_two_var: f64,
    /// z_hit (the unnormalised Gaussian's peak).
    hit: f64,
}

/// The augmented MCL baseline (`claploc localize --method amcl`).
pub struct Amcl {
    cfg: AmclConfig,
    vision: VisionConfig,
    map: MapIndex,
    inject_region: Region,
    particles: Vec<Particle>,
    resampled: Vec<Particle>,
    log_weights: Vec<f64>,
    weights: Vec<f64>,
    terms: Vec<ObservationTerm>,
    observations: ObservationBuffer,
    rng: ChaCha8Rng,
    w_slow: f64,
    w_fast: f64,
    odometry: OdometryIncrements,
    /// Odometry increment since the last filter update (body frame).
    pending: Pose,
    stats: CloudStats,
    /// Observations used by the last frame; `None` before the first frame.
    last_used: Option<usize>,
    injected_last: usize,
    injected_total: u64,
    counters: InputCounters,
}

impl Amcl {
    /// A filter on `map`, configured by `config.amcl` (plus `config.vision`
    /// for the error model, `config.localize.start_prior` for the start
    /// without an initial pose and `config.clap.max_landmarks` for the
    /// per-frame observation limit).
    ///
    /// With `initial` the particles start around it (`initial_sigma_*`);
    /// without it they are uniform over the own half (start prior
    /// `own-half`) or the whole field with its border (`none`).
    pub fn new(
        config: &Config,
        map: &LandmarkMap,
        initial: Option<Pose>,
    ) -> Result<Self, BaselineError> {
        config.validate()?;
        if map.is_empty() {
            return Err(BaselineError::EmptyMap);
        }
        if initial.is_some_and(|p| !p.is_finite()) {
            return Err(BaselineError::NonFiniteInitialPose);
        }
        let cfg = config.amcl.clone();
        let d = &map.dimensions;
        let field = Region {
            x_min: -(d.length / 2.0 + d.border),
            x_max: d.length / 2.0 + d.border,
            y_min: -(d.width / 2.0 + d.border),
            y_max: d.width / 2.0 + d.border,
        };
        let own_half = Region {
            x_max: 0.0,
            ..field
        };
        let n = cfg.particles;
        let mut amcl = Self {
            vision: config.vision.clone(),
            map: MapIndex::new(map),
            inject_region: if cfg.inject_own_half { own_half } else { field },
            particles: vec![Particle::default(); n],
            resampled: vec![Particle::default(); n],
            log_weights: vec![0.0; n],
            weights: vec![1.0 / n as f64; n],
            terms: Vec::with_capacity(config.clap.max_landmarks),
            observations: ObservationBuffer::new(config.clap.max_landmarks),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            w_slow: 0.0,
            w_fast: 0.0,
            odometry: OdometryIncrements::default(),
            pending: Pose::IDENTITY,
            stats: CloudStats::default(),
            last_used: None,
            injected_last: 0,
            injected_total: 0,
            counters: InputCounters::default(),
            cfg,
        };
        match initial {
            Some(p) => {
                for i in 0..n {
                    let sample = Particle {
                        x: p.x + amcl.cfg.initial_sigma_xy * amcl.gauss(),
                        y: p.y + amcl.cfg.initial_sigma_xy * amcl.gauss(),
                        theta: p.theta + amcl.cfg.initial_sigma_theta * amcl.gauss(),
                    };
                    amcl.particles[i] = sample;
                }
            }
            None => {
                let region = match config.localize.start_prior {
                    StartPrior::OwnHalf => own_half,
                    StartPrior::None => field,
                };
                for i in 0..n {
                    let sample = amcl.random_particle(region);
                    amcl.particles[i] = sample;
                }
            }
        }
        amcl.update_stats();
        Ok(amcl)
    }

    /// Input counters (rejected observations and odometry, frames).
    pub fn counters(&self) -> InputCounters {
        self.counters
    }

    /// Random particles injected at the last frame's resampling.
    pub fn injected_last_frame(&self) -> usize {
        self.injected_last
    }

    /// Random particles injected so far.
    pub fn injected_total(&self) -> u64 {
        self.injected_total
    }

    /// The short- and long-term likelihood averages (w_fast, w_slow).
    pub fn likelihood_averages(&self) -> (f64, f64) {
        (self.w_fast, self.w_slow)
    }

    /// Root of the trace of the particles' position covariance at the last update, m.
    pub fn spread(&self) -> f64 {
        self.stats.spread
    }

    fn gauss(&mut self) -> f64 {
        self.rng.sample::<f64, _>(StandardNormal)
    }

    fn random_particle(&mut self, r: Region) -> Particle {
        Particle {
            x: self.rng.gen_range(r.x_min..r.x_max),
            y: self.rng.gen_range(r.y_min..r.y_max),
            theta: self
                .rng
                .gen_range(-core::f64::consts::PI..core::f64::consts::PI),
        }
    }

    /// Step 1: the accumulated increment with noise, per particle.
    fn predict(&mut self) {
        let d = self.pending;
        self.pending = Pose::IDENTITY;
        let trans2 = d.x * d.x + d.y * d.y;
        let rot2 = d.theta * d.theta;
        let c = &self.cfg;
        let sd_trans = (c.alpha3 * trans2 + c.alpha4 * rot2)
            .sqrt()
            .hypot(c.jitter_xy);
        let sd_rot = (c.alpha1 * rot2 + c.alpha2 * trans2)
            .sqrt()
            .hypot(c.jitter_theta);
        for i in 0..self.particles.len() {
            let noisy = Pose {
                x: d.x + sd_trans * self.gauss(),
                y: d.y + sd_trans * self.gauss(),
                theta: d.theta + sd_rot * self.gauss(),
            };
            let p = &mut self.particles[i];
            let moved = Pose::new(p.x, p.y, p.theta).compose(&noisy);
            *p = Particle {
                x: moved.x,
                y: moved.y,
                theta: moved.theta,
            };
        }
    }

    /// Step 2: log-likelihood per particle; returns w_avg (step 3's input).
    fn weigh(&mut self) -> f64 {
        self.terms.clear();
        for o in self.observations.items() {
            let sigma = (self.cfg.sigma_scale * o.sigma).max(self.cfg.sigma_min);
            let var = sigma * sigma;
            self.terms.push(ObservationTerm {
                inv_two_var: 0.5 / var,
                hit: self.cfg.z_hit,
            });
        }
        let n_obs = self.terms.len() as f64;
        let mut max_log = f64::NEG_INFINITY;
        for (p, lw) in self.particles.iter().zip(self.log_weights.iter_mut()) {
            let (s, c) = p.theta.sin_cos();
            let mut sum = 0.0;
            for (o, term) in self.observations.items().iter().zip(&self.terms) {
                let q = [
                    p.x + c * o.body[0] - s * o.body[1],
                    p.y + s * o.body[0] + c * o.body[1],
                ];
                let hit = match self.map.nearest(o.label, q) {
                    Some((_, d2)) => term.hit * (-d2 * term.inv_two_var).exp(),
                    None => 0.0,
                };
                // z_rand > 0 (validated): the log is finite
                sum += (hit + self.cfg.z_rand).ln();
            }
            *lw = sum;
            max_log = max_log.max(sum);
        }
        let mut total = 0.0;
        let mut w_avg = 0.0;
        for (lw, w) in self.log_weights.iter().zip(self.weights.iter_mut()) {
            *w = (*lw - max_log).exp();
            total += *w;
            w_avg += (*lw / n_obs).exp();
        }
        for w in &mut self.weights {
            *w /= total;
        }
        w_avg / self.particles.len() as f64
    }

    fn update_stats(&mut self) {
        let mut st = CloudStats::default();
        for (p, w) in self.particles.iter().zip(&self.weights) {
            st.x += w * p.x;
            st.y += w * p.y;
            let (s, c) = p.theta.sin_cos();
            st.cos += w * c;
            st.sin += w * s;
        }
        let mut var = 0.0;
        for (p, w) in self.particles.iter().zip(&self.weights) {
            var += w * ((p.x - st.x).powi(2) + (p.y - st.y).powi(2));
        }
        st.spread = var.max(0.0).sqrt();
        self.stats = st;
    }

    /// Step 4: low-variance resampling with random injection.
    fn resample(&mut self, p_inject: f64) {
        let n = self.particles.len();
        let step = 1.0 / n as f64;
        let mut u = self.rng.gen_range(0.0..step);
        let mut i = 0;
        let mut cumulative = self.weights[0];
        let mut injected = 0;
        for m in 0..n {
            if p_inject > 0.0 && self.rng.gen_bool(p_inject.min(1.0)) {
                self.resampled[m] = self.random_particle(self.inject_region);
                injected += 1;
            } else {
                while u > cumulative && i + 1 < n {
                    i += 1;
                    cumulative += self.weights[i];
                }
                self.resampled[m] = self.particles[i];
            }
            u += step;
        }
        core::mem::swap(&mut self.particles, &mut self.resampled);
        self.weights.fill(step);
        self.injected_last = injected;
        self.injected_total += injected as u64;
    }
}

impl Localizer for Amcl {
    fn odometry(&mut self, _t: f64, odometry: &Pose) {
        if let Some(increment) = self.odometry.next(odometry, &mut self.counters) {
            self.pending = self.pending.compose(&increment);
        }
    }

    fn landmarks(&mut self, _t: f64, observations: &[Observation]) {
        self.observations
            .load(observations, &self.vision, &mut self.counters);
        let used = self.observations.items().len();
        self.last_used = Some(used);
        self.injected_last = 0;
        if used == 0 {
            // nothing to weigh: the pending increment keeps accumulating
            return;
        }
        self.predict();
        let w_avg = self.weigh();
        // PR table 8.3 lines 10-12; the first frame sets both averages (as
        // ROS amcl's pf.c does) instead of starting them at 0, which would
        // keep w_fast / w_slow near 1 / alpha_slow and so block injection
        // for the first ~1 / alpha_slow frames
        if self.w_slow == 0.0 || self.w_fast == 0.0 {
            self.w_slow = w_avg;
            self.w_fast = w_avg;
        } else {
            self.w_slow += self.cfg.alpha_slow * (w_avg - self.w_slow);
            self.w_fast += self.cfg.alpha_fast * (w_avg - self.w_fast);
        }
        self.update_stats();
        let p_inject = if self.w_slow > 0.0 {
            (1.0 - self.w_fast / self.w_slow).max(0.0)
        } else {
            0.0
        };
        self.resample(p_inject);
    }

    fn output(&self) -> PoseOutput {
        let st = &self.stats;
        let d = &self.pending;
        // mean of (p_i o d) = mean position + E[R(theta_i)] d, heading + d.theta
        let pose = Pose::new(
            st.x + st.cos * d.x - st.sin * d.y,
            st.y + st.sin * d.x + st.cos * d.y,
            st.sin.atan2(st.cos) + d.theta,
        );
        let mut status = if st.spread < self.cfg.localized_spread {
            pose_status::LOCALIZED
        } else {
            pose_status::NOT_LOCALIZED
        };
        if self.last_used.is_none_or(|n| n == 0) {
            status |= pose_status::ODOMETRY_ONLY;
        }
        PoseOutput {
            pose,
            status,
            local_support: self.last_used.unwrap_or(0) as u32,
            ..PoseOutput::default()
        }
    }
}

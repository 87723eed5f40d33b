//! The fusion stage (paper: "Particle Filter", Fig. 2): a particle filter
//! over the field pose (x, y, theta).
//!
//! * [`ParticleFilter::predict`]: each odometry sample moves every particle by
//!   the odometry increment (`last^-1 * now`, body frame) plus motion noise
//!   proportional to the distance translated and the angle turned, plus a
//!   small diffusion over time.
//! * [`ParticleFilter::update`]: a local CLAP estimate weights the particles
//!   with a Gaussian likelihood (the full 3x3 covariance of the estimate,
//!   times `meas_inflation`, its diagonal floored, widened by
//!   `sqrt(support_reference / support)` when the support is small; a fit's
//!   heading and position errors are correlated) mixed with an outlier share, so one
//!   wrong estimate cannot wipe out the particle set. Low-variance resampling
//!   when the effective sample size drops below `resample_share`.
//!   Each resampled copy is jittered by Gordon et al.'s bandwidth of the
//!   set, or by `roughening` times the likelihood's std when that is larger
//!   (default 0: that floor, added at every resampling, is motion noise
//!   that grows with the frame rate), so the set does not collapse while
//!   the robot stands and a set still broad after a reset walks to the
//!   estimates.
//!   Sensor resetting (Lenser and Veloso 2000): when consecutive estimates,
//!   offset alike from the set, lie where the set has next to no weight
//!   (a slipping foot or a wandering gyro bias carried a tight set away; the
//!   robust likelihood would take every correct estimate for an outlier), a
//!   share of the lowest-weighted particles is redrawn from the estimate.
//!   Only estimates with at least `support_reference` hypotheses count: a
//!   pile of one pair is too often a false one to redraw the set from.
//! * [`ParticleFilter::reset`]: the particles are redrawn around a pose (the
//!   merge stage's global centroid, a referee placement);
//!   [`ParticleFilter::reset_to_candidates`] spreads them evenly over up to
//!   [`MAX_MODES`] candidate poses (a penalty return to either sideline),
//!   each particle tagged with its candidate (its mode). While several modes
//!   live, the estimate is that of the heaviest mode alone (the mean of two
//!   sidelines would be the middle of the field); once one mode holds
//!   [`MODE_DECIDED_SHARE`] of the weight, the others are dropped
//!   ([`ParticleFilter::modes`] is 1 again).
//! * [`ParticleFilter::widen_heading`]: after a fall, the heading spread is
//!   widened so the next estimates can pull the heading back.
//! * [`ParticleFilter::estimate`]: weighted mean (circular in heading) and
//!   covariance.
//!
//! Particle storage is preallocated; the RNG is seeded from the config; no
//! step allocates.
#![warn(missing_docs)]

use claploc_geometry::frame::{Motion, OdometryPose};
use claploc_geometry::{Pose, angle_diff};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rt_config::FusionConfig;

pub mod merge;
pub mod node;
pub mod odometry_scale;
mod stage;
pub use global_verifier::{GlobalResult, Prior};
pub use node::FusionNode;
pub use stage::{FusionStage, StageOutput};

#[derive(Debug, Clone, Copy, Default)]
struct Particle {
    x: f64,
    y: f64,
    theta: f64,
    w: f64,
    /// The candidate of the last multi-pose reset it was drawn around (0
    /// when there is one mode).
    mode: u8,
}

/// Candidate poses (modes) one reset can spread the particles over.
pub const MAX_MODES: usize = shared_types::MAX_RESET_POSES;

/// The weight share of the heaviest mode at which the others are dropped.
pub const MODE_DECIDED_SHARE: f64 = 0.99;

/// A pose estimate with its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Weighted mean, field frame.
    pub pose: Pose,
    /// Covariance, row-major 3x3 (m, m, rad).
    pub cov: [f64; 9],
}

/// A local estimate as the filter consumes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The estimated pose, field frame.
    pub pose: Pose,
    /// Its covariance, row-major 3x3 (x, y, heading; m and rad).
    pub cov: [f64; 9],
    /// Its support (hypotheses in the cluster).
    pub support: u32,
}

/// The particle filter.
pub struct ParticleFilter {
    cfg: FusionConfig,
    particles: Vec<Particle>,
    scratch: Vec<Particle>,
    rng: ChaCha8Rng,
    last_odometry: Option<(f64, OdometryPose)>,
    initialized: bool,
    resamples: u64,
    /// Odometry increment not yet applied to the particles (body frame of
    /// the last flush), the distance and angle it accumulated, and its time.
    pending: Motion,
    pending_trans: f64,
    pending_rot: f64,
    pending_dt: f64,
    /// Weighted mean and covariance of the particles at the last flush.
    cached: Estimate,
    /// Sensor resetting: estimates in a row that did not fit, the offset
    /// (estimate - mean, field frame) of the last of them, resets so far.
    misfits: u32,
    misfit_offset: [f64; 3],
    /// Odometry time of the run's first misfit.
    misfit_since: f64,
    sensor_resets: u64,
    /// Modes alive (candidates of the last reset not yet dropped), and the
    /// heaviest at the last change.
    modes: usize,
    mode: u8,
    /// Motion noise adaptation ([`Self::motion_scale`]), and the odometry
    /// time and the time-weighted factor summed since start.
    adapt: Adaptation,
    adapt_time: f64,
    adapt_scaled: f64,
}

/// The innovations' whiteness test of the motion noise adaptation: an
/// exponentially weighted mean and mean square of each axis's innovation
/// (estimate - particle mean: x, y, heading), the weights' sum of squares
/// (the mean's variance under white innovations is the mean square times
/// it) and their sum, and the factor on the motion noise's stds.
#[derive(Debug, Clone, Copy)]
struct Adaptation {
    mean: [f64; 3],
    square: [f64; 3],
    w2: f64,
    filled: f64,
    /// Odometry time since the last estimate that entered the test.
    since: f64,
    scale: f64,
    /// The smoothed test statistic (the largest axis's |t|).
    z: f64,
}

impl Adaptation {
    const IDLE: Self = Self {
        mean: [0.0; 3],
        square: [0.0; 3],
        w2: 0.0,
        filled: 0.0,
        since: 0.0,
        scale: 1.0,
        z: WHITE_MAX_T,
    };
}

/// The innovations' squared mean over what white innovations would give
/// (as [`ParticleFilter::motion_scale`] computes it) at which the
/// motion noise starts to be inflated; the stds are multiplied by the
/// test's value over this. White innovations give about 1; with this
/// threshold the factor averaged over a run was 1.02 on a walk with the
/// simulator's default odometry errors, 1.1 with a real humanoid's
/// (`--realistic-odometry`), 1.2 on the paper's box simulation and 1.7-1.9
/// where the gyro bias also wanders 5 times faster (docs/algorithm.md).
pub const ADAPT_THRESHOLD: f64 = 1.5;
/// The mean of the largest of three independent |N(0, 1)|: the
/// adaptation's test statistic for white innovations.
pub const WHITE_MAX_T: f64 = 1.3263;
/// An estimate whose innovation is beyond this many of the (diagonal)
/// innovation stds, squared and summed (chi-square 3, 99.9 %), is left out
/// of the adaptation's test: a wrong pile or a kidnap is not a lag.
pub const ADAPT_GATE: f64 = 16.27;
/// Share of the weighted average that must be filled (about 2.3 time
/// constants of estimates) before the test may inflate the noise.
pub const ADAPT_FILLED: f64 = 0.9;

/// The inverse of a symmetric 3x3 matrix given by its upper triangle
/// `[xx, xy, xh, yy, yh, hh]`, in the same form; `None` unless it is
/// positive definite.
fn information(c: [f64; 6]) -> Option<[f64; 6]> {
    let [a, b, d, e, f, g] = c;
    // cofactors
    let ia = e * g - f * f;
    let ib = d * f - b * g;
    let id = b * f - d * e;
    let det = a * ia + b * ib + d * id;
    // Sylvester: every leading minor positive
    if !(a > 0.0 && a * e - b * b > 0.0 && det > 0.0 && det.is_finite()) {
        return None;
    }
    let ie = a * g - d * d;
    let if_ = b * d - a * f;
    let ig = a * e - b * b;
    Some([ia / det, ib / det, id / det, ie / det, if_ / det, ig / det])
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl ParticleFilter {
    /// A filter with `cfg.particles` particles, not yet initialized.
    pub fn new(cfg: &FusionConfig) -> Self {
        let n = cfg.particles.max(1);
        Self {
            cfg: cfg.clone(),
            particles: vec![Particle::default(); n],
            scratch: vec![Particle::default(); n],
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            last_odometry: None,
            initialized: false,
            resamples: 0,
            pending: Motion::origin(),
            pending_trans: 0.0,
            pending_rot: 0.0,
            pending_dt: 0.0,
            cached: Estimate {
                pose: Pose::IDENTITY,
                cov: [0.0; 9],
            },
            misfits: 0,
            misfit_offset: [0.0; 3],
            misfit_since: 0.0,
            sensor_resets: 0,
            modes: 1,
            mode: 0,
            adapt: Adaptation::IDLE,
            adapt_time: 0.0,
            adapt_scaled: 0.0,
        }
    }

    /// The factor the motion noise's stds are multiplied by now (1 unless
    /// the local estimates' innovations show the particles lagging them;
    /// at most `fusion.motion_adapt_max`).
    pub fn motion_scale(&self) -> f64 {
        self.adapt.scale
    }

    /// The factor on the motion noise averaged over the odometry time since
    /// start (1 before any motion).
    pub fn mean_motion_scale(&self) -> f64 {
        if self.adapt_time > 0.0 {
            self.adapt_scaled / self.adapt_time
        } else {
            1.0
        }
    }

    /// Modes alive: 1, or the candidates of a multi-pose reset not decided yet.
    pub fn modes(&self) -> usize {
        self.modes
    }

    /// Sensor resets so far ([`Self::update`]).
    pub fn sensor_resets(&self) -> u64 {
        self.sensor_resets
    }

    /// True once the particles were set (by [`Self::reset`]).
    pub fn initialized(&self) -> bool {
        self.initialized
    }

    /// Resamplings since start.
    pub fn resamples(&self) -> u64 {
        self.resamples
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True for a filter without particles (never: at least one is kept).
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Restarts the random stream from the configured seed: after it, the
    /// same calls give the same estimates however long the filter ran
    /// before (a placement followed by the same inputs: replayed trace
    /// loops, regression runs).
    pub fn reseed(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.cfg.seed);
    }

    /// Redraws every particle around `pose` with the given stds (m, rad);
    /// `None` uses the configured reset spread.
    pub fn reset(&mut self, pose: &Pose, spread: Option<(f64, f64)>) {
        self.reset_to_candidates(core::slice::from_ref(pose), spread);
    }

    /// Redraws the particles evenly over the candidate poses (the first
    /// [`MAX_MODES`]; particle `k` around candidate `k mod n`), each with
    /// the given stds (m, rad), `None` for the configured reset spread; one
    /// candidate is [`Self::reset`]. An empty list changes nothing.
    pub fn reset_to_candidates(&mut self, poses: &[Pose], spread: Option<(f64, f64)>) {
        let n = poses.len().min(MAX_MODES).min(self.particles.len());
        if n == 0 {
            return;
        }
        let (sp, sh) = spread.unwrap_or((self.cfg.reset_pos_std, self.cfg.reset_heading_std));
        let w = 1.0 / self.particles.len() as f64;
        for (k, p) in self.particles.iter_mut().enumerate() {
            let mode = k % n;
            let pose = &poses[mode];
            p.x = pose.x + sp * normal(&mut self.rng);
            p.y = pose.y + sp * normal(&mut self.rng);
            p.theta = claploc_geometry::wrap_angle(pose.theta + sh * normal(&mut self.rng));
            p.w = w;
            p.mode = mode as u8;
        }
        self.modes = n;
        self.mode = 0;
        self.initialized = true;
        self.misfits = 0;
        self.adapt = Adaptation::IDLE;
        self.clear_pending();
        self.cached = self.particle_estimate();
    }

    fn clear_pending(&mut self) {
        self.pending = Motion::origin();
        self.pending_trans = 0.0;
        self.pending_rot = 0.0;
        self.pending_dt = 0.0;
    }

    /// Forgets the particles (not localized until the next [`Self::reset`]).
    pub fn uninitialize(&mut self) {
        self.initialized = false;
        self.clear_pending();
    }

    /// Takes `odometry` at `t` as the reference of the next increment without
    /// moving the particles (while the robot is down).
    pub fn reanchor(&mut self, t: f64, odometry: &OdometryPose) {
        self.last_odometry = Some((t, *odometry));
    }

    /// Adds heading noise of the configured fall std to every particle.
    pub fn widen_heading(&mut self) {
        self.flush();
        let s = self.cfg.fall_heading_std;
        for p in &mut self.particles {
            p.theta = claploc_geometry::wrap_angle(p.theta + s * normal(&mut self.rng));
        }
        self.cached = self.particle_estimate();
    }

    /// Moves the particles by the odometry increment since the previous
    /// sample (odometry-frame pose `odometry` at time `t`, s). Samples going
    /// back in time only re-anchor.
    ///
    /// The increment is accumulated and applied to the particles, with motion
    /// noise for the whole accumulated distance and angle, only when they are
    /// needed (before a measurement, a reset, a widening): the motion noise is
    /// then independent of the odometry rate, and a 500 Hz odometry costs one
    /// pose composition per sample instead of one per particle.
    pub fn predict(&mut self, t: f64, odometry: &OdometryPose) {
        let Some((t0, last)) = self.last_odometry.replace((t, *odometry)) else {
            return;
        };
        let dt = t - t0;
        if !self.initialized || dt.is_nan() || dt < 0.0 {
            return;
        }
        let d = last.between(odometry);
        self.pending = self.pending * d;
        let d = d.pose();
        self.pending_trans += d.x.hypot(d.y);
        self.pending_rot += d.theta.abs();
        self.pending_dt += dt;
    }

    /// Applies the pending odometry increment to every particle with its noise.
    fn flush(&mut self) {
        if self.pending_dt == 0.0 && self.pending == Motion::origin() {
            return;
        }
        let d = self.pending.pose();
        let (trans, rot, dt) = (self.pending_trans, self.pending_rot, self.pending_dt);
        let c = &self.cfg;
        let k = self.adapt.scale;
        self.adapt.since += dt;
        self.adapt_time += dt;
        self.adapt_scaled += k * dt;
        let st = k
            * (c.noise_trans_per_m * trans
                + c.noise_trans_per_rad * rot
                + c.noise_trans_per_sqrt_s * dt.sqrt());
        let sr = k
            * (c.noise_rot_per_rad * rot
                + c.noise_rot_per_m * trans
                + c.noise_rot_per_sqrt_s * dt.sqrt());
        for p in &mut self.particles {
            let dx = d.x + st * normal(&mut self.rng);
            let dy = d.y + st * normal(&mut self.rng);
            let dh = d.theta + sr * normal(&mut self.rng);
            let (s, co) = p.theta.sin_cos();
            p.x += co * dx - s * dy;
            p.y += s * dx + co * dy;
            p.theta = claploc_geometry::wrap_angle(p.theta + dh);
        }
        self.clear_pending();
        self.cached = self.particle_estimate();
    }

    /// Weights the particles by a local estimate; resamples when needed.
    /// Returns false (and changes nothing) for a non-finite measurement.
    pub fn update(&mut self, m: &Measurement) -> bool {
        if !self.initialized || !m.pose.is_finite() || !m.cov.iter().all(|x| x.is_finite()) {
            return false;
        }
        self.flush();
        let prior_cov = self.cached.cov;
        let c = &self.cfg;
        let widen = (c.support_reference / m.support.max(1) as f64).max(1.0);
        let var = |v: f64, floor: f64| (v.max(0.0) * c.meas_inflation).max(floor * floor) * widen;
        let vx = var(m.cov[0], c.meas_pos_floor);
        let vy = var(m.cov[4], c.meas_pos_floor);
        let vh = var(m.cov[8], c.meas_heading_floor);
        // the full information matrix: the diagonal as floored above, the
        // correlations (a heading error moves the position by the lever arm
        // to the landmarks) scaled with it; diagonal when that is not
        // positive definite
        let info = {
            let k = c.meas_inflation * widen;
            let sym = |a: usize, b: usize| 0.5 * (m.cov[a] + m.cov[b]) * k;
            information([vx, sym(1, 3), sym(2, 6), vy, sym(5, 7), vh]).unwrap_or([
                1.0 / vx,
                0.0,
                0.0,
                1.0 / vy,
                0.0,
                1.0 / vh,
            ])
        };
        let likelihood = |p: &Particle| {
            let dx = p.x - m.pose.x;
            let dy = p.y - m.pose.y;
            let dh = angle_diff(p.theta, m.pose.theta);
            let [a, b, d, e, f, g] = info;
            let q = a * dx * dx
                + e * dy * dy
                + g * dh * dh
                + 2.0 * (b * dx * dy + d * dx * dh + f * dy * dh);
            (-0.5 * q).exp()
        };
        self.adapt_motion_noise(m, [vx, vy, vh]);
        if self.sensor_reset_due(m, [vx, vy, vh], likelihood) {
            self.sensor_reset(m, [vx.sqrt(), vy.sqrt(), vh.sqrt()]);
        }
        // mixture: (1 - e) N + e * (the Gaussian's peak density times a small factor)
        let e = self.cfg.outlier_weight;
        let mut total = 0.0;
        for p in &mut self.particles {
            let l = likelihood(p);
            p.w *= (1.0 - e) * l + e;
            total += p.w;
        }
        if !total.is_finite() || total <= 0.0 {
            // numerically vanished: keep the particles, equal weights
            let w = 1.0 / self.particles.len() as f64;
            self.particles.iter_mut().for_each(|p| p.w = w);
            self.cached = self.particle_estimate();
            return true;
        }
        let mut sum_sq = 0.0;
        for p in &mut self.particles {
            p.w /= total;
            sum_sq += p.w * p.w;
        }
        let ess = 1.0 / sum_sq;
        if ess < self.cfg.resample_share * self.particles.len() as f64 {
            // roughening: a share of the likelihood's std, and at least
            // Gordon et al.'s K E N^(-1/d) (K = 0.2, the set's extent E taken
            // as 6 stds of the set before this update, d = 3), so that a set
            // still broad after a reset walks to the estimates quickly and a
            // converged one is not shaken more than the likelihood allows
            let k = self.cfg.roughening;
            let g = 1.2 * (self.particles.len() as f64).powf(-1.0 / 3.0);
            let j = |v: f64, i: usize| (k * v.sqrt()).max(g * prior_cov[i].max(0.0).sqrt());
            self.resample([j(vx, 0), j(vy, 4), j(vh, 8)]);
        }
        self.settle_modes();
        self.cached = self.particle_estimate();
        true
    }

    /// Weight of each mode (the first [`Self::modes`] entries).
    fn mode_weights(&self) -> [f64; MAX_MODES] {
        let mut w = [0.0; MAX_MODES];
        for p in &self.particles {
            w[(p.mode as usize).min(MAX_MODES - 1)] += p.w;
        }
        w
    }

    /// The heaviest mode (the lowest index among equals).
    fn heaviest_mode(&self) -> u8 {
        let w = self.mode_weights();
        let mut best = 0;
        for (k, wk) in w.iter().enumerate().take(self.modes) {
            if *wk > w[best] {
                best = k;
            }
        }
        best as u8
    }

    /// With several modes: once the heaviest holds [`MODE_DECIDED_SHARE`] of
    /// the weight, the particles of the others are replaced by copies of its
    /// own (a resampling of its particles alone); one mode remains.
    fn settle_modes(&mut self) {
        if self.modes < 2 {
            return;
        }
        let w = self.mode_weights();
        let total: f64 = w.iter().sum();
        let best = self.heaviest_mode();
        if !(total > 0.0 && w[best as usize] >= MODE_DECIDED_SHARE * total) {
            self.mode = best;
            return;
        }
        let kept = w[best as usize];
        for p in &mut self.particles {
            p.w = if p.mode == best { p.w / kept } else { 0.0 };
        }
        self.resample([0.0; 3]);
        for p in &mut self.particles {
            p.mode = 0;
        }
        self.modes = 1;
        self.mode = 0;
    }

    /// The motion noise adaptation (Mehra 1970: an optimal filter's
    /// innovations are white). When the motion noise is smaller than the
    /// odometry's real error, the particles follow the odometry away from
    /// the truth between estimates and every estimate pulls them back the
    /// same way: the innovations keep a sign for as long as the odometry's
    /// error does. The weighted mean of each axis's innovation over
    /// `motion_adapt_s` is compared with what white innovations of the same
    /// mean square would give (their weights' sum of squares times the
    /// mean square); the ratio of the two's magnitudes (a t statistic),
    /// the largest of the three axes, smoothed over twice that time, squared
    /// and normalized to 1 for white innovations, over [`ADAPT_THRESHOLD`]
    /// is the factor on the motion noise's stds, within 1 and
    /// `motion_adapt_max`.
    /// The test is self-normalized, so a measurement covariance larger than
    /// the real error (`meas_inflation`) does not start it. Only estimates
    /// with at least `support_reference` hypotheses, of a single mode,
    /// within [`ADAPT_GATE`] enter it; a reset starts it again at factor 1.
    fn adapt_motion_noise(&mut self, m: &Measurement, var: [f64; 3]) {
        let c = &self.cfg;
        if c.motion_adapt_s <= 0.0 || self.modes > 1 || f64::from(m.support) < c.support_reference {
            return;
        }
        let mean = self.cached.pose;
        let pc = self.cached.cov;
        let nu = [
            m.pose.x - mean.x,
            m.pose.y - mean.y,
            angle_diff(m.pose.theta, mean.theta),
        ];
        let s = [pc[0] + var[0], pc[4] + var[1], pc[8] + var[2]];
        let q: f64 = (0..3).map(|i| nu[i] * nu[i] / s[i]).sum();
        // NaN fails the comparison too
        let within = q <= ADAPT_GATE;
        if !within {
            return;
        }
        let a = &mut self.adapt;
        let b = 1.0 - (-a.since.max(0.0) / c.motion_adapt_s).exp();
        a.since = 0.0;
        for (i, v) in nu.iter().enumerate() {
            a.mean[i] = (1.0 - b) * a.mean[i] + b * v;
            a.square[i] = (1.0 - b) * a.square[i] + b * v * v;
        }
        a.w2 = (1.0 - b) * (1.0 - b) * a.w2 + b * b;
        a.filled = (1.0 - b) * a.filled + b;
        if a.filled < ADAPT_FILLED {
            return;
        }
        // each axis's mean over its std under white innovations (a t
        // statistic), in magnitude, the largest of the three axes (an
        // odometry error may show in one alone: a sideways slip, a gyro
        // drift), smoothed over twice the innovations' time constant:
        // robust to the spikes of the squared mean and to its zeros when an
        // error changes sign
        let z = (0..3)
            .map(|i| {
                let white = a.square[i] * a.w2;
                if white > 0.0 {
                    a.mean[i].abs() / white.sqrt()
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max);
        let max = c.motion_adapt_max;
        let b2 = 1.0 - (1.0 - b).sqrt();
        a.z = (1.0 - b2) * a.z + b2 * z;
        // squared and normalized so that white innovations give 1
        let rho = (a.z / WHITE_MAX_T).powi(2);
        a.scale = (rho / ADAPT_THRESHOLD).clamp(1.0, max);
    }

    /// Whether this estimate completes a run of consistent misfits (see
    /// `fusion.sensor_reset_*`): the particles' weighted likelihood under it
    /// is below `sensor_reset_fit`, and so it was for the estimates before
    /// (at least `sensor_reset_after` of them over `sensor_reset_min_s`),
    /// each offset from the set's mean like the previous one. Only estimates
    /// with at least `support_reference` hypotheses count.
    fn sensor_reset_due(
        &mut self,
        m: &Measurement,
        var: [f64; 3],
        likelihood: impl Fn(&Particle) -> f64,
    ) -> bool {
        let c = &self.cfg;
        // a pile smaller than `support_reference` is too often a false one
        // (two landmarks, one pair) to redraw the set from: it neither
        // starts nor ends a run
        if c.sensor_reset_after == 0 || f64::from(m.support) < c.support_reference {
            return false;
        }
        let total: f64 = self.particles.iter().map(|p| p.w).sum();
        let fit = self
            .particles
            .iter()
            .map(|p| p.w * likelihood(p))
            .sum::<f64>()
            / total.max(f64::MIN_POSITIVE);
        if fit >= c.sensor_reset_fit {
            self.misfits = 0;
            return false;
        }
        let mean = self.cached.pose;
        let offset = [
            m.pose.x - mean.x,
            m.pose.y - mean.y,
            angle_diff(m.pose.theta, mean.theta),
        ];
        let k = c.sensor_reset_consistency;
        let alike = (0..3).all(|i| (offset[i] - self.misfit_offset[i]).powi(2) <= k * k * var[i]);
        let now = self.last_odometry.map_or(0.0, |(t, _)| t);
        self.misfits = if self.misfits > 0 && alike {
            self.misfits + 1
        } else {
            self.misfit_since = now;
            1
        };
        self.misfit_offset = offset;
        if self.misfits >= c.sensor_reset_after && now - self.misfit_since >= c.sensor_reset_min_s {
            self.misfits = 0;
            return true;
        }
        false
    }

    /// Redraws the `sensor_reset_share` lowest-weighted particles from the
    /// estimate's likelihood (stds `std`), with the mean weight.
    fn sensor_reset(&mut self, m: &Measurement, std: [f64; 3]) {
        let n = self.particles.len();
        let k = ((self.cfg.sensor_reset_share * n as f64).round() as usize).min(n);
        if k == 0 {
            return;
        }
        // the k lowest weights to the front (no allocation: in place)
        self.particles
            .select_nth_unstable_by(k - 1, |a, b| a.w.total_cmp(&b.w));
        let w = self.particles.iter().map(|p| p.w).sum::<f64>() / n as f64;
        for i in 0..k {
            let p = Particle {
                x: m.pose.x + std[0] * normal(&mut self.rng),
                y: m.pose.y + std[1] * normal(&mut self.rng),
                theta: claploc_geometry::wrap_angle(m.pose.theta + std[2] * normal(&mut self.rng)),
                w,
                // the estimate was made around the heaviest mode's pose
                mode: self.mode,
            };
            self.particles[i] = p;
        }
        self.sensor_resets += 1;
    }

    /// Low-variance (systematic) resampling, then roughening: each copy is
    /// jittered by `jitter` stds (x, y, heading) so that repeated updates
    /// without motion do not collapse the set onto a few particles (Gordon et
    /// al. 1993).
    fn resample(&mut self, jitter: [f64; 3]) {
        let n = self.particles.len();
        let step = 1.0 / n as f64;
        let mut u = self.rng.r#gen::<f64>() * step;
        let mut c = self.particles[0].w;
        let mut i = 0;
        for k in 0..n {
            while u > c && i + 1 < n {
                i += 1;
                c += self.particles[i].w;
            }
            let p = self.particles[i];
            self.scratch[k] = Particle {
                x: p.x + jitter[0] * normal(&mut self.rng),
                y: p.y + jitter[1] * normal(&mut self.rng),
                theta: claploc_geometry::wrap_angle(p.theta + jitter[2] * normal(&mut self.rng)),
                w: step,
                mode: p.mode,
            };
            u += step;
        }
        core::mem::swap(&mut self.particles, &mut self.scratch);
        self.resamples += 1;
    }

    /// A subsample of the particles now into `out`, for viewers: all of
    /// them when they fit, else every `len / MAX_PARTICLE_SAMPLES`-th, each
    /// carried by the pending odometry increment without noise (as
    /// [`Self::estimate`] is), with its weight. Reads only: the filter, its
    /// random numbers and so its results are the same with or without it.
    /// No allocation. `count` 0 while not initialized.
    pub fn sample_into(&self, out: &mut shared_types::Particles) {
        let n = self.particles.len();
        let count = if self.initialized {
            n.min(shared_types::MAX_PARTICLE_SAMPLES)
        } else {
            0
        };
        for (k, s) in out.samples[..count].iter_mut().enumerate() {
            let p = &self.particles[k * n / count];
            let pose = Pose::new(p.x, p.y, p.theta).compose(&self.pending.pose());
            *s = shared_types::Hypothesis {
                pose: shared_types::Pose2d {
                    x: pose.x,
                    y: pose.y,
                    theta: pose.theta,
                },
                weight: p.w,
            };
        }
        out.total = u32::try_from(n).unwrap_or(u32::MAX);
        out.count = count as u32;
        out.modes = self.modes as u32;
    }

    /// The estimate now: the particles' weighted mean (circular in heading)
    /// and covariance at their last change, carried by the pending odometry.
    pub fn estimate(&self) -> Estimate {
        Estimate {
            pose: self.cached.pose.compose(&self.pending.pose()),
            cov: self.cached.cov,
        }
    }

    /// Weighted mean (circular in heading) and covariance of the particles
    /// (of the heaviest mode's alone while several live).
    fn particle_estimate(&self) -> Estimate {
        let mode = if self.modes > 1 {
            self.heaviest_mode()
        } else {
            0
        };
        let of_mode = |p: &&Particle| self.modes < 2 || p.mode == mode;
        let (mut sw, mut sx, mut sy, mut sc, mut ss) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for p in self.particles.iter().filter(of_mode) {
            sw += p.w;
            sx += p.w * p.x;
            sy += p.w * p.y;
            let (s, c) = p.theta.sin_cos();
            sc += p.w * c;
            ss += p.w * s;
        }
        let sw = if sw > 0.0 { sw } else { 1.0 };
        let mean = Pose::new(sx / sw, sy / sw, ss.atan2(sc));
        let mut cov = [0.0; 9];
        for p in self.particles.iter().filter(of_mode) {
            let d = [p.x - mean.x, p.y - mean.y, angle_diff(p.theta, mean.theta)];
            for r in 0..3 {
                for k in 0..3 {
                    cov[r * 3 + k] += p.w * d[r] * d[k];
                }
            }
        }
        cov.iter_mut().for_each(|v| *v /= sw);
        Estimate { pose: mean, cov }
    }
}

#[cfg(test)]
mod tests;

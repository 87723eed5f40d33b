//! CLAP's global verifier (paper: "Global Clustering"; Alg. 1 line 14) and
//! the merge policy (Alg. 1 lines 15-18).
//!
//! The verifier pools the pair hypotheses of the last `verifier.pool_frames`
//! landmark frames. At each [`KMeansVerifier::step`] every pooled hypothesis
//! is carried to "now" with the odometry increment since its frame
//! (`h_now = h * (odom_frame^-1 * odom_now)`), then an iterative, trimmed
//! K-means with K = 2 (the field's two-fold symmetry) runs in (x, y, heading)
//! with the local path's pose metric:
//!
//! * **Seeding** (deterministic): the densest cell of a (x, y, heading) count
//!   histogram (two grids offset by half a cell, so a pile on a cell border is
//!   not split), refined to the mean of that cell, and its point mirror
//!   (-x, -y, theta + pi). Seeding from density rather than from the prior
//!   keeps the verifier global: it finds the pile wherever the robot really is.
//! * **Rounds** (`verifier.iterations`): assign the remaining points to the
//!   nearest centroid, trim the farthest `verifier.trim_share` of each
//!   cluster, *then* recompute each centroid as the weighted mean (circular in
//!   heading) of what remains. (Trimming after recomputing lets the outliers
//!   of a round pull that round's centroid.)
//! * **Answer**: both centroids, each with its support (pooled hypotheses
//!   within `clap.delta_t`), and the one nearest the prior. On a
//!   point-symmetric field the two supports tie exactly; only the prior
//!   (the current estimate, or the own half when bootstrapping) decides.
//!
//! * **A stale pool** (`verifier.change_frames`;
//!   [`KMeansVerifier::check_stale`], run by the node on every pooled frame
//!   while localized and while the newest frames' landmarks barely fit the
//!   map at the pose, `verifier.change_max_fit`): the newest
//!   `change_frames` frames alone are asked where they pile (the densest
//!   cell of their hypotheses). When that pile lies farther than
//!   `clap.delta_t` from the prior, holds at least
//!   `verifier.change_min_support` of their hypotheses and more than
//!   `verifier.change_ratio` times as many as lie near the prior, the robot
//!   is no longer where the older frames say (a kidnap, a pose gone wrong):
//!   the older frames are dropped, and the pool refills from the newest
//!   ones. For the next `pool_frames` frames ([`KMeansVerifier::refilling`])
//!   the check does not run again, so the pool grows back. Without it the
//!   old frames, carried by odometry, hold the old pile until they leave
//!   the pool. (A monocular camera's ground projection on a swaying torso
//!   makes wrong piles that pass this test while the pose is right; there
//!   the landmarks still fit the map at the pose, so the node does not ask.)
//!
//! The reset policy between the local estimate and the verifier's answer
//! is fusion's (`fusion::merge`). All buffers are preallocated; a step allocates nothing.
#![warn(missing_docs)]

pub mod node;
pub use node::VerifierNode;

use claploc_geometry::{Pose, PoseMean, PoseMetric};
use rt_config::{Config, ConfigError, FieldDimensions, VerifierConfig};

/// What picks one of the two centroids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prior {
    /// The current estimate: the centroid nearest it.
    Pose(Pose),
    /// The own half: RoboCup robots walk on from their own half (x < 0),
    /// facing into the field towards the opponent half. The centroid with the
    /// smaller `x - cos(theta)` (in metres) is chosen: the own half decides,
    /// and near the halfway line the heading towards the opponent goal does.
    OwnHalf,
    /// A position whose heading is not trusted (after a fall): the centroid
    /// nearest it in position.
    Position(Pose),
    /// Nothing: centroid 0 is reported, the choice is arbitrary.
    None,
    /// The robot is at one of these poses (a reset to several candidates,
    /// as a penalty return to either sideline; the first `.1` valid, at
    /// least one): the centroid nearest any of them.
    Candidates([Pose; shared_types::MAX_RESET_POSES], usize),
}

impl Prior {
    /// The candidates' prior of `poses` (at most
    /// [`shared_types::MAX_RESET_POSES`] are kept; none gives [`Prior::None`]).
    pub fn candidates(poses: &[Pose]) -> Prior {
        let n = poses.len().min(shared_types::MAX_RESET_POSES);
        if n == 0 {
            return Prior::None;
        }
        let mut c = [Pose::IDENTITY; shared_types::MAX_RESET_POSES];
        c[..n].copy_from_slice(&poses[..n]);
        Prior::Candidates(c, n)
    }
}

/// Of the two centroids, the one nearest any of `candidates` under
/// `metric`, and its squared distance to that candidate.
pub fn nearest_to_candidates(
    centroids: &[Pose; 2],
    candidates: &[Pose],
    metric: &PoseMetric,
) -> (usize, f64) {
    let near = |c: &Pose| {
        candidates
            .iter()
            .map(|p| metric.distance_sq(c, p))
            .fold(f64::INFINITY, f64::min)
    };
    let (d0, d1) = (near(&centroids[0]), near(&centroids[1]));
    if d1 < d0 { (1, d1) } else { (0, d0) }
}

/// The verifier's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalResult {
    /// The two centroids, field frame, at "now".
    pub centroids: [Pose; 2],
    /// Pooled hypotheses within `delta_t` of each centroid.
    pub support: [u32; 2],
    /// Index of the centroid the prior picks.
    pub chosen: usize,
    /// Hypotheses pooled.
    pub pooled: u32,
}

impl GlobalResult {
    /// The chosen centroid.
    pub fn chosen_pose(&self) -> Pose {
        self.centroids[self.chosen]
    }

    /// The chosen centroid's support.
    pub fn chosen_support(&self) -> u32 {
        self.support[self.chosen]
    }
}

#[derive(Debug, Clone, Copy)]
struct FrameSlot {
    odometry: Pose,
    count: usize,
}

#[derive(Debug, Clone, Copy, Default)]
struct Point {
    pose: Pose,
    weight: f64,
    cos: f64,
    sin: f64,
    /// Frames pushed after this point's frame (0: the newest frame).
    age: usize,
}

/// The global K-means verifier with its preallocated pool.
pub struct KMeansVerifier {
    cfg: VerifierConfig,
    metric: PoseMetric,
    delta_t: f64,
    per_frame: usize,
    ring: Vec<Point>,
    slots: Vec<Option<FrameSlot>>,
    next_slot: usize,
    points: Vec<Point>,
    cluster: Vec<u8>,
    dist: Vec<f64>,
    active: Vec<u32>,
    next_active: Vec<u32>,
    scratch: Vec<f64>,
    /// The newest `change_frames` frames' points, for the stale check.
    recent: Vec<Point>,
    /// Frames pushed since the pool was found stale (`None`: not refilling).
    since_restart: Option<usize>,
    /// Times the pool was found stale.
    stale_pools: u64,
    grid: Grid,
}

impl KMeansVerifier {
    /// Builds the verifier from the config (field extent, pool size, metric).
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        let field = config.field_dimensions()?;
        Ok(Self::with_params(
            &config.verifier,
            PoseMetric {
                heading_scale: config.clap.heading_scale,
            },
            config.clap.delta_t,
            config.clap.max_hypotheses,
            &field,
        ))
    }

    /// Builds the verifier from explicit parameters.
    pub fn with_params(
        cfg: &VerifierConfig,
        metric: PoseMetric,
        delta_t: f64,
        per_frame: usize,
        field: &FieldDimensions,
    ) -> Self {
        let cap = cfg.pool_frames * per_frame;
        Self {
            cfg: cfg.clone(),
            metric,
            delta_t,
            per_frame,
            ring: vec![Point::default(); cap],
            slots: vec![None; cfg.pool_frames],
            next_slot: 0,
            points: Vec::with_capacity(cap),
            cluster: vec![0; cap],
            dist: vec![0.0; cap],
            active: Vec::with_capacity(cap),
            next_active: Vec::with_capacity(cap),
            scratch: Vec::with_capacity(cap),
            recent: Vec::with_capacity(cap),
            since_restart: None,
            stale_pools: 0,
            grid: Grid::new(field, cfg.grid_cell_m, cfg.grid_heading_bins),
        }
    }

    /// Adds one frame's hypotheses (field-frame poses with weights), taken
    /// when the odometry pose was `odometry`. The oldest frame is dropped
    /// when the pool is full; at most `clap.max_hypotheses` are kept.
    pub fn push_frame<I>(&mut self, odometry: &Pose, hypotheses: I)
    where
        I: IntoIterator<Item = (Pose, f64)>,
    {
        let slot = self.next_slot;
        self.next_slot = (self.next_slot + 1) % self.slots.len();
        if let Some(n) = &mut self.since_restart {
            *n += 1;
            if *n >= self.slots.len() {
                self.since_restart = None;
            }
        }
        let base = slot * self.per_frame;
        let mut count = 0;
        for (pose, weight) in hypotheses.into_iter().take(self.per_frame) {
            if !(pose.is_finite() && weight.is_finite() && weight > 0.0) {
                continue;
            }
            let (sin, cos) = pose.theta.sin_cos();
            self.ring[base + count] = Point {
                pose,
                weight,
                cos,
                sin,
                age: 0,
            };
            count += 1;
        }
        self.slots[slot] = Some(FrameSlot {
            odometry: *odometry,
            count,
        });
    }

    /// Forgets every pooled frame (after a re-initialisation).
    pub fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = None);
        self.since_restart = None;
    }

    /// The pool was found stale fewer than `pool_frames` frames ago and is
    /// refilling from the frames since (the stale check is off meanwhile).
    pub fn refilling(&self) -> bool {
        self.since_restart.is_some()
    }

    /// Times [`Self::check_stale`] found the pool stale.
    pub fn stale_pools(&self) -> u64 {
        self.stale_pools
    }

    /// The stale check (module doc), with the pool carried to
    /// `odometry_now`: `true` when the newest `change_frames` frames pile
    /// far from `pose` (the current estimate), clearly better than near it;
    /// the older frames are then dropped. Off (`false`) while refilling.
    pub fn check_stale(&mut self, odometry_now: &Pose, pose: &Pose) -> bool {
        let m = self.cfg.change_frames;
        if m == 0 || m >= self.slots.len() || self.since_restart.is_some() {
            return false;
        }
        self.carry(odometry_now);
        self.drop_stale(pose)
    }

    fn drop_stale(&mut self, prior: &Pose) -> bool {
        let m = self.cfg.change_frames;
        self.recent.clear();
        self.recent
            .extend(self.points.iter().filter(|p| p.age < m).copied());
        let Some(pile) = self.grid.densest(&self.recent) else {
            return false;
        };
        if self.metric.distance(&pile, prior) <= self.delta_t {
            return false;
        }
        let r2 = self.delta_t * self.delta_t;
        let near = |c: &Pose| {
            self.recent
                .iter()
                .filter(|p| self.metric.distance_sq(&p.pose, c) < r2)
                .count()
        };
        let (at_pile, at_prior) = (near(&pile), near(prior));
        if at_pile < self.cfg.change_min_support
            || at_pile as f64 <= self.cfg.change_ratio * at_prior as f64
        {
            return false;
        }
        let n = self.slots.len();
        for (s, slot) in self.slots.iter_mut().enumerate() {
            if (self.next_slot + n - 1 - s) % n >= m {
                *slot = None;
            }
        }
        self.points.retain(|p| p.age < m);
        self.since_restart = Some(0);
        self.stale_pools += 1;
        true
    }

    /// Hypotheses currently pooled (before carrying).
    pub fn pooled(&self) -> usize {
        self.slots.iter().flatten().map(|s| s.count).sum()
    }

    /// Carries the pool to `odometry_now` and clusters it; `None` when fewer
    /// than `verifier.min_hypotheses` are pooled.
    pub fn step(&mut self, odometry_now: &Pose, prior: Prior) -> Option<GlobalResult> {
        self.carry(odometry_now);
        let n = self.points.len();
        if n < self.cfg.min_hypotheses {
            return None;
        }
        let seed = self.grid.densest(&self.points)?;
        let mut c = [seed, seed.mirrored()];
        // the active set shrinks every round (trimmed points leave it), so
        // later rounds touch fewer points
        self.active.clear();
        self.active.extend(0..n as u32);
        for _ in 0..self.cfg.iterations {
            // assign
            for &i in &self.active {
                let i = i as usize;
                let p = &self.points[i].pose;
                let d0 = self.metric.distance_sq(p, &c[0]);
                let d1 = self.metric.distance_sq(p, &c[1]);
                self.cluster[i] = (d1 < d0) as u8;
                self.dist[i] = d0.min(d1);
            }
            // trim first, per cluster
            self.next_active.clear();
            for k in 0..2u8 {
                self.scratch.clear();
                for &i in &self.active {
                    if self.cluster[i as usize] == k {
                        self.scratch.push(self.dist[i as usize]);
                    }
                }
                let m = self.scratch.len();
                let drop = (m as f64 * self.cfg.trim_share).floor() as usize;
                let keep = m - drop;
                let threshold = if drop == 0 || keep == 0 {
                    f64::INFINITY
                } else {
                    *self
                        .scratch
                        .select_nth_unstable_by(keep - 1, f64::total_cmp)
                        .1
                };
                let mut kept = 0;
                for &i in &self.active {
                    // ties at the threshold: keep exactly `keep`
                    if self.cluster[i as usize] == k
                        && self.dist[i as usize] <= threshold
                        && kept < keep.max(1)
                    {
                        self.next_active.push(i);
                        kept += 1;
                    }
                }
            }
            core::mem::swap(&mut self.active, &mut self.next_active);
            // then recompute (heading: circular mean from the cached cos/sin)
            let mut acc = [[0.0f64; 5]; 2];
            for &i in &self.active {
                let p = &self.points[i as usize];
                let a = &mut acc[self.cluster[i as usize] as usize];
                a[0] += p.weight;
                a[1] += p.weight * p.pose.x;
                a[2] += p.weight * p.pose.y;
                a[3] += p.weight * p.cos;
                a[4] += p.weight * p.sin;
            }
            for k in 0..2 {
                let a = &acc[k];
                if a[0] > 0.0 && (a[3] != 0.0 || a[4] != 0.0) {
                    c[k] = Pose::new(a[1] / a[0], a[2] / a[0], a[4].atan2(a[3]));
                }
            }
        }
        let support = [self.support_near(&c[0]), self.support_near(&c[1])];
        let chosen = match prior {
            Prior::Pose(p) => {
                (self.metric.distance_sq(&c[1], &p) < self.metric.distance_sq(&c[0], &p)) as usize
            }
            Prior::OwnHalf => {
                let score = |p: &Pose| p.x - p.theta.cos();
                (score(&c[1]) < score(&c[0])) as usize
            }
            Prior::Position(p) => (c[1].distance(&p) < c[0].distance(&p)) as usize,
            Prior::None => 0,
            Prior::Candidates(poses, n) => {
                nearest_to_candidates(&c, &poses[..n.min(poses.len())], &self.metric).0
            }
        };
        Some(GlobalResult {
            centroids: c,
            support,
            chosen,
            pooled: n as u32,
        })
    }

    /// Pooled hypotheses (carried to the last step's "now") within `delta_t` of `pose`.
    pub fn support_near(&self, pose: &Pose) -> u32 {
        let r2 = self.delta_t * self.delta_t;
        self.points
            .iter()
            .filter(|p| self.metric.distance_sq(&p.pose, pose) < r2)
            .count() as u32
    }

    fn carry(&mut self, now: &Pose) {
        self.points.clear();
        let frames = self.slots.len();
        for (s, slot) in self.slots.iter().enumerate() {
            let Some(slot) = slot else { continue };
            let age = (self.next_slot + frames - 1 - s) % frames;
            let delta = slot.odometry.between(now);
            let base = s * self.per_frame;
            let (sd, cd) = delta.theta.sin_cos();
            for p in &self.ring[base..base + slot.count] {
                // p * delta, with the heading's cos/sin by angle addition
                let (c, s) = (p.cos, p.sin);
                let pose = Pose {
                    x: p.pose.x + c * delta.x - s * delta.y,
                    y: p.pose.y + s * delta.x + c * delta.y,
                    theta: claploc_geometry::wrap_angle(p.pose.theta + delta.theta),
                };
                self.points.push(Point {
                    pose,
                    weight: p.weight,
                    cos: c * cd - s * sd,
                    sin: s * cd + c * sd,
                    age,
                });
            }
        }
    }
}

/// The density histogram that seeds K-means.
struct Grid {
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    nh: usize,
    counts: [Vec<u32>; 2],
}

impl Grid {
    fn new(field: &FieldDimensions, cell: f64, heading_bins: usize) -> Self {
        let margin = field.border + 2.0 * cell;
        let x0 = -field.length / 2.0 - margin;
        let y0 = -field.width / 2.0 - margin;
        let nx = ((field.length + 2.0 * margin) / cell).ceil() as usize + 2;
        let ny = ((field.width + 2.0 * margin) / cell).ceil() as usize + 2;
        let n = nx * ny * heading_bins;
        Self {
            x0,
            y0,
            cell,
            nx,
            ny,
            nh: heading_bins,
            counts: [vec![0; n], vec![0; n]],
        }
    }

    fn index(&self, p: &Pose, shift: f64) -> Option<usize> {
        let fx = (p.x - self.x0) / self.cell + shift;
        let fy = (p.y - self.y0) / self.cell + shift;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        if ix >= self.nx || iy >= self.ny {
            return None;
        }
        let u = (p.theta + core::f64::consts::PI) / core::f64::consts::TAU * self.nh as f64 + shift;
        let ih = (u.floor() as i64).rem_euclid(self.nh as i64) as usize;
        Some((ix * self.ny + iy) * self.nh + ih)
    }

    /// The mean of the densest cell over both offset grids.
    fn densest(&mut self, points: &[Point]) -> Option<Pose> {
        let mut best: Option<(u32, usize, usize)> = None;
        for g in 0..2 {
            let shift = 0.5 * g as f64;
            let mut counts = core::mem::take(&mut self.counts[g]);
            counts.fill(0);
            for p in points {
                if let Some(i) = self.index(&p.pose, shift) {
                    counts[i] += 1;
                }
            }
            for (i, &c) in counts.iter().enumerate() {
                // ties: the lower grid, then the lower index (deterministic)
                if c > 0 && best.is_none_or(|(bc, _, _)| c > bc) {
                    best = Some((c, g, i));
                }
            }
            self.counts[g] = counts;
        }
        let (_, g, cell) = best?;
        let shift = 0.5 * g as f64;
        let mut mean = PoseMean::new();
        for p in points {
            if self.index(&p.pose, shift) == Some(cell) {
                mean.add(&p.pose, p.weight);
            }
        }
        mean.mean()
    }
}

#[cfg(test)]
mod tests;

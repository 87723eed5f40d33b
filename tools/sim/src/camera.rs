//! The camera: what is in view, misses, noise, the cap, and false detections.

use crate::options::{CameraProjection, ROBOT_RADIUS, ROBOT_SPEED, SimOptions, VisionNoise};
use crate::simulator::gauss;
use crate::so3::{self, Mat3, Vec3};
use claploc_geometry::{Pose, wrap_angle};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rt_config::{FieldDimensions, VisionConfig};
use scenario::Observation;
use shared_types::Label;

/// Nearest place a false detection is put, m (the camera cannot see its own feet).
const OUTLIER_MIN_RANGE: f64 = 0.3;

/// Where a world feature comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    /// A landmark of our field's map.
    Map,
    /// A landmark of the neighbouring field.
    Neighbour,
    /// A persistent false feature.
    Bystander,
    /// The feet of another robot (a false X or T that walks).
    Robot,
    /// A random false detection appended after the cap (the outlier ratio).
    Outlier,
}

#[derive(Debug, Clone, Copy)]
struct Feature {
    label: Label,
    pos: [f64; 2],
    source: Source,
}

/// Counts of detections, for checks and reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DetectionStats {
    /// Camera frames produced.
    pub frames: u64,
    /// Frames taken while looking down or lying (empty).
    pub blind_frames: u64,
    /// Detections of our field's landmarks kept by the cap (written).
    pub real: u64,
    /// Random false detections appended after the cap (the outlier ratio's
    /// numerator; `outliers / real` is the ratio).
    pub outliers: u64,
    /// Detections of the neighbour field and bystanders kept by the cap (written).
    pub foreign: u64,
    /// Seen features the cap left out (ours, the neighbour's, bystanders).
    pub capped: u64,
    /// Detections written: `real + foreign + outliers`.
    pub written: u64,
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    obs: Observation,
    range: f64,
    source: Source,
}

/// Closest first; the tie-breaks make the order total (deterministic output).
fn closest_first(a: &Candidate, b: &Candidate) -> std::cmp::Ordering {
    a.range
        .total_cmp(&b.range)
        .then(a.obs.x.total_cmp(&b.obs.x))
        .then(a.obs.y.total_cmp(&b.obs.y))
        .then((a.obs.label as u8).cmp(&(b.obs.label as u8)))
}

/// Another robot on the field, walking back and forth between `a` and `b`
/// at [`ROBOT_SPEED`]; its feet are the feature `feature`.
#[derive(Debug, Clone, Copy)]
struct Robot {
    a: [f64; 2],
    b: [f64; 2],
    /// Where along its beat it is at t = 0, m.
    phase: f64,
    feature: usize,
}

impl Robot {
    fn position(&self, t: f64) -> [f64; 2] {
        let len = (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1]);
        if len < 1e-9 {
            return self.a;
        }
        let s = (self.phase + ROBOT_SPEED * t).rem_euclid(2.0 * len);
        let u = if s < len { s } else { 2.0 * len - s } / len;
        [
            self.a[0] + u * (self.b[0] - self.a[0]),
            self.a[1] + u * (self.b[1] - self.a[1]),
        ]
    }
}

/// The camera model. Visibility is decided on the true position (range and
/// bearing within the field of view around the head's pan angle); noise is
/// added afterwards, so a noisy observation near the edge may lie just outside.
#[derive(Debug, Clone)]
pub(crate) struct Camera {
    features: Vec<Feature>,
    candidates: Vec<Candidate>,
    half_fov: f64,
    max_range: f64,
    miss_prob: f64,
    max_landmarks: usize,
    pan_amplitude: f64,
    pan_period: f64,
    look_down_every: f64,
    look_down_duration: f64,
    noise: VisionNoise,
    vision: VisionConfig,
    outlier_ratio: f64,
    /// Most false detections one frame gets.
    max_outliers: u64,
    stats: DetectionStats,
    robots: Vec<Robot>,
    robot_false_detection: f64,
    /// Body-frame robot positions of the current frame (range, bearing).
    robot_view: Vec<(f64, f64, usize)>,
    range_scale: f64,
    bearing: (f64, f64),
    bearing_offset: f64,
    /// Ground projection through the body's 3-D attitude and height
    /// (sway or the ground-plane model on).
    projected: bool,
    projection: CameraProjection,
    nominal_height: f64,
    /// Correlated noise: share of range (1 sigma), time constant, state per feature.
    corr_sigma: f64,
    corr_tau: f64,
    corr: Vec<[f64; 2]>,
    corr_rng: ChaCha8Rng,
    /// The robots' own draws: their feet's detection, white and correlated noise.
    robot_rng: ChaCha8Rng,
    last_frame: f64,
}

impl Camera {
    /// The camera for the options; `rng` places the bystanders.
    pub fn new(
        opts: &SimOptions,
        d: &FieldDimensions,
        rng: &mut ChaCha8Rng,
        mut corr_rng: ChaCha8Rng,
        mut robot_rng: ChaCha8Rng,
    ) -> Self {
        let map = d.landmark_map();
        let mut features: Vec<Feature> = map
            .landmarks
            .iter()
            .map(|l| Feature {
                label: l.label,
                pos: [l.x, l.y],
                source: Source::Map,
            })
            .collect();
        if opts.neighbour_field {
            let shift = d.width + 2.0 * d.border;
            features.extend(map.landmarks.iter().map(|l| Feature {
                label: l.label,
                pos: [l.x, l.y + shift],
                source: Source::Neighbour,
            }));
        }
        let (hx, hy) = (d.length / 2.0 + d.border, d.width / 2.0 + d.border);
        for _ in 0..opts.bystanders {
            let pos = [rng.gen_range(-hx..=hx), rng.gen_range(-hy..=hy)];
            let label = Label::ALL[rng.gen_range(0..Label::COUNT)];
            features.push(Feature {
                label,
                pos,
                source: Source::Bystander,
            });
        }
        // other robots: a beat between two random points of the field
        let (fx, fy) = (d.length / 2.0, d.width / 2.0);
        let mut robots = Vec::with_capacity(opts.other_robots);
        for _ in 0..opts.other_robots {
            let mut point = || [rng.gen_range(-fx..=fx), rng.gen_range(-fy..=fy)];
            let (a, b) = (point(), point());
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let phase = rng.gen_range(0.0..=2.0 * len.max(1e-9));
            let label = if rng.gen_bool(0.5) {
                Label::X
            } else {
                Label::T
            };
            robots.push(Robot {
                a,
                b,
                phase,
                feature: features.len(),
            });
            features.push(Feature {
                label,
                pos: a,
                source: Source::Robot,
            });
        }
        let corr_sigma = opts.correlated_noise;
        let corr = features
            .iter()
            .map(|f| {
                let rng = if f.source == Source::Robot {
                    &mut robot_rng
                } else {
                    &mut corr_rng
                };
                if corr_sigma > 0.0 {
                    // from the stationary distribution
                    [corr_sigma * gauss(rng), corr_sigma * gauss(rng)]
                } else {
                    [0.0; 2]
                }
            })
            .collect();
        Self {
            robot_view: Vec::with_capacity(robots.len()),
            robots,
            robot_false_detection: opts.robot_false_detection,
            range_scale: opts.range_scale_error,
            bearing: opts.bearing_offset.sin_cos(),
            bearing_offset: opts.bearing_offset,
            projected: opts.sway_roll > 0.0
                || opts.sway_pitch > 0.0
                || opts.camera_projection == CameraProjection::Ground,
            projection: opts.camera_projection,
            nominal_height: opts.body_height,
            corr_sigma,
            corr_tau: opts.correlated_noise_tau,
            corr,
            corr_rng,
            robot_rng,
            last_frame: 0.0,
            candidates: Vec::with_capacity(features.len().max(opts.max_frame_detections())),
            features,
            half_fov: opts.fov / 2.0,
            max_range: opts.max_range,
            miss_prob: opts.miss_prob,
            max_landmarks: opts.max_landmarks,
            pan_amplitude: opts.head_pan_amplitude,
            pan_period: opts.head_pan_period,
            look_down_every: opts.look_down_every,
            look_down_duration: opts.look_down_duration,
            noise: opts.noise,
            vision: opts.vision.clone(),
            outlier_ratio: opts.outlier_ratio,
            max_outliers: (opts.max_frame_detections() - opts.max_landmarks) as u64,
            stats: DetectionStats::default(),
        }
    }

    /// The counts so far.
    pub fn stats(&self) -> DetectionStats {
        self.stats
    }

    /// Camera yaw relative to the body at `t`, rad.
    pub fn pan(&self, t: f64) -> f64 {
        self.pan_amplitude * (std::f64::consts::TAU * t / self.pan_period).sin()
    }

    /// True while the robot looks down (kicking): no landmarks.
    pub fn looking_down(&self, t: f64) -> bool {
        self.look_down_every > 0.0
            && t.rem_euclid(self.look_down_every) >= self.look_down_every - self.look_down_duration
    }

    /// One frame at `t` from the true planar pose; `upright` false means
    /// lying (nothing seen). `noise_rng` draws misses and noise of real
    /// features, `outlier_rng` the false detections (separate streams, so
    /// that changing the outlier ratio keeps the real detections).
    #[allow(clippy::too_many_arguments)]
    pub fn frame(
        &mut self,
        t: f64,
        pose: &Pose,
        body: (&Mat3, &Vec3),
        upright: bool,
        noise_rng: &mut ChaCha8Rng,
        outlier_rng: &mut ChaCha8Rng,
        out: &mut Vec<Observation>,
    ) {
        out.clear();
        self.stats.frames += 1;
        self.step_correlated(t);
        for r in &self.robots {
            self.features[r.feature].pos = r.position(t);
        }
        if !upright || self.looking_down(t) {
            self.stats.blind_frames += 1;
            return;
        }
        let pan = self.pan(t);
        self.robot_view.clear();
        for r in &self.robots {
            let o = pose.inverse_transform_point(self.features[r.feature].pos);
            self.robot_view
                .push((o[0].hypot(o[1]), o[1].atan2(o[0]), r.feature));
        }
        self.candidates.clear();
        for (i, f) in self.features.iter().enumerate() {
            let b = pose.inverse_transform_point(f.pos);
            let range = b[0].hypot(b[1]);
            if range > self.max_range || range <= 0.0 {
                continue;
            }
            let bearing = b[1].atan2(b[0]);
            if wrap_angle(bearing - pan).abs() > self.half_fov {
                continue;
            }
            // the robots' feet draw from their own stream, and a hidden
            // feature still draws its miss and noise: the robots change no
            // draw of what stays in view
            let (nx, ny) = if f.source == Source::Robot {
                if !self.robot_rng.gen_bool(self.robot_false_detection) {
                    continue;
                }
                position_noise(self.noise, &self.vision, range, &mut self.robot_rng)
            } else {
                if self.miss_prob > 0.0 && noise_rng.gen_bool(self.miss_prob) {
                    continue;
                }
                position_noise(self.noise, &self.vision, range, noise_rng)
            };
            if occluded(&self.robot_view, i, range, bearing) {
                continue;
            }
            let Some(m) = self.measure(f.pos, b, body) else {
                continue;
            };
            let c = self.corr[i];
            let (cx, cy) = (c[0] * range, c[1] * range);
            let obs = Observation {
                label: f.label,
                x: m[0] + nx + cx,
                y: m[1] + ny + cy,
                confidence: None,
            };
            self.candidates.push(Candidate {
                range: obs.x.hypot(obs.y),
                obs,
                source: f.source,
            });
        }
        // the detector's cap is on the real features it sees (ours, the
        // neighbour field's, bystanders), closest first (unstable sort: no
        // allocation; the tie-breaks keep it deterministic)
        self.candidates.sort_unstable_by(closest_first);
        let seen = self.candidates.len();
        self.candidates.truncate(self.max_landmarks);
        self.stats.capped += (seen - self.candidates.len()) as u64;
        let real = self
            .candidates
            .iter()
            .filter(|c| c.source == Source::Map)
            .count() as u64;
        self.stats.real += real;
        self.stats.foreign += self.candidates.len() as u64 - real;
        // the paper's robustness test appends R false detections per real
        // one after the detector; stochastic rounding keeps the long-run
        // mean exactly R * real
        let want = self.outlier_ratio * real as f64;
        let mut n = want.floor() as u64;
        if outlier_rng.gen_bool((want - want.floor()).clamp(0.0, 1.0)) {
            n += 1;
        }
        // (only rounding error can exceed the validated frame size)
        let n = n.min(self.max_outliers);
        self.stats.outliers += n;
        let r0 = OUTLIER_MIN_RANGE.min(self.max_range);
        for _ in 0..n {
            let bearing = pan + outlier_rng.gen_range(-self.half_fov..=self.half_fov);
            // uniform over the area of the view sector
            let u: f64 = outlier_rng.gen_range(0.0..=1.0);
            let range = (r0 * r0 + u * (self.max_range * self.max_range - r0 * r0)).sqrt();
            let label = Label::ALL[outlier_rng.gen_range(0..Label::COUNT)];
            let obs = Observation {
                label,
                x: range * bearing.cos(),
                y: range * bearing.sin(),
                confidence: None,
            };
            self.candidates.push(Candidate {
                obs,
                range,
                source: Source::Outlier,
            });
        }
        // the frame is written closest first, false detections mixed in
        self.candidates.sort_unstable_by(closest_first);
        out.extend(self.candidates.iter().map(|c| c.obs));
        self.stats.written += out.len() as u64;
    }

    /// Advances every feature's correlated noise to `t`:
    /// `n <- a n + sigma sqrt(1 - a^2) xi`, `a = exp(-dt / tau)` (stationary,
    /// autocorrelation `exp(-lag / tau)`).
    fn step_correlated(&mut self, t: f64) {
        let dt = t - self.last_frame;
        self.last_frame = t;
        if self.corr_sigma <= 0.0 || dt <= 0.0 {
            return;
        }
        let a = (-dt / self.corr_tau).exp();
        let q = self.corr_sigma * (1.0 - a * a).sqrt();
        for (n, f) in self.corr.iter_mut().zip(&self.features) {
            let rng = if f.source == Source::Robot {
                &mut self.robot_rng
            } else {
                &mut self.corr_rng
            };
            for x in n.iter_mut() {
                *x = a * *x + q * gauss(rng);
            }
        }
    }

    /// Where the detector puts a feature at world `pos` (true body-frame
    /// planar point `b`): through the body's tilt and height when those are
    /// modelled, then the range scale and bearing offset. `None`: the
    /// ground-plane ray does not reach the ground.
    fn measure(&self, pos: [f64; 2], b: [f64; 2], (r, p): (&Mat3, &Vec3)) -> Option<[f64; 2]> {
        let mut m = b;
        if self.projected {
            // the point in the (tilted) body frame, put on the ground with
            // the nominal level attitude
            let q = so3::mul_t_vec(r, &[pos[0] - p[0], pos[1] - p[1], -p[2]]);
            m = match self.projection {
                CameraProjection::Stereo => [q[0], q[1]],
                CameraProjection::Ground => {
                    if q[2] > -1e-3 {
                        return None;
                    }
                    let k = self.nominal_height / -q[2];
                    [k * q[0], k * q[1]]
                }
            };
        }
        if self.bearing_offset != 0.0 {
            let (sn, cs) = self.bearing;
            m = [cs * m[0] - sn * m[1], sn * m[0] + cs * m[1]];
        }
        if self.range_scale != 0.0 {
            let k = 1.0 + self.range_scale;
            m = [k * m[0], k * m[1]];
        }
        Some(m)
    }
}

/// A white detection error for `range` under `noise`: uniform +-amp per axis.
fn position_noise(
    noise: VisionNoise,
    vision: &VisionConfig,
    range: f64,
    rng: &mut ChaCha8Rng,
) -> (f64, f64) {
    let amp = match noise {
        VisionNoise::None => return (0.0, 0.0),
        VisionNoise::Uniform { amp } => amp,
        VisionNoise::PaperReal => vision.error_share(range) * range,
    };
    if amp <= 0.0 {
        return (0.0, 0.0);
    }
    (rng.gen_range(-amp..=amp), rng.gen_range(-amp..=amp))
}

/// True when a robot of `view` (range, bearing, its feature) other than
/// feature `i` itself stands in front of the point at `range`, `bearing`:
/// nearer, and within the angle its [`ROBOT_RADIUS`] covers.
fn occluded(view: &[(f64, f64, usize)], i: usize, range: f64, bearing: f64) -> bool {
    view.iter().any(|&(r, b, feature)| {
        feature != i
            && r < range
            && r > ROBOT_RADIUS
            && wrap_angle(bearing - b).abs() < (ROBOT_RADIUS / r).asin()
    })
}

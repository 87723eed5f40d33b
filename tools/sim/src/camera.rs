//! The camera: what is in view, misses, noise, the cap, and false detections.

use crate::options::{SimOptions, VisionNoise};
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
}

impl Camera {
    /// The camera for the options; `rng` places the bystanders.
    pub fn new(opts: &SimOptions, d: &FieldDimensions, rng: &mut ChaCha8Rng) -> Self {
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
        Self {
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
    pub fn frame(
        &mut self,
        t: f64,
        pose: &Pose,
        upright: bool,
        noise_rng: &mut ChaCha8Rng,
        outlier_rng: &mut ChaCha8Rng,
        out: &mut Vec<Observation>,
    ) {
        out.clear();
        self.stats.frames += 1;
        if !upright || self.looking_down(t) {
            self.stats.blind_frames += 1;
            return;
        }
        let pan = self.pan(t);
        self.candidates.clear();
        for f in &self.features {
            let b = pose.inverse_transform_point(f.pos);
            let range = b[0].hypot(b[1]);
            if range > self.max_range || range <= 0.0 {
                continue;
            }
            if wrap_angle(b[1].atan2(b[0]) - pan).abs() > self.half_fov {
                continue;
            }
            if self.miss_prob > 0.0 && noise_rng.gen_bool(self.miss_prob) {
                continue;
            }
            let (nx, ny) = self.position_noise(range, noise_rng);
            let obs = Observation {
                label: f.label,
                x: b[0] + nx,
                y: b[1] + ny,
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

    fn position_noise(&self, range: f64, rng: &mut ChaCha8Rng) -> (f64, f64) {
        let amp = match self.noise {
            VisionNoise::None => return (0.0, 0.0),
            VisionNoise::Uniform { amp } => amp,
            VisionNoise::PaperReal => self.vision.error_share(range) * range,
        };
        if amp <= 0.0 {
            return (0.0, 0.0);
        }
        (rng.gen_range(-amp..=amp), rng.gen_range(-amp..=amp))
    }
}

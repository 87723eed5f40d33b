//! Hand-made synthetic frames: what a robot at a true pose sees of the map.
#![allow(dead_code)]

use claploc_geometry::Pose;
use claploc_offline::Localizer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rt_config::{Config, LandmarkMap, VisionConfig};
use scenario::Observation;
use shared_types::Label;

/// Camera half field of view, rad, and range, m.
pub const HALF_FOV: f64 = 1.2;
pub const MAX_RANGE: f64 = 7.0;

pub struct Synth {
    pub config: Config,
    pub map: LandmarkMap,
    rng: ChaCha8Rng,
}

impl Synth {
    pub fn new(seed: u64) -> Self {
        let config = Config::default();
        let map = config.field_dimensions().unwrap().landmark_map();
        Self {
            config,
            map,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    fn vision(&self) -> &VisionConfig {
        &self.config.vision
    }

    /// The visible map landmarks from `truth`, in the body frame, with the
    /// vision error model's noise when `noisy`, closest first.
    pub fn frame(&mut self, truth: &Pose, noisy: bool) -> Vec<Observation> {
        let mut v = Vec::new();
        for l in &self.map.landmarks {
            if !truth.sees([l.x, l.y], MAX_RANGE, HALF_FOV) {
                continue;
            }
            let mut o = Observation::seen_from(truth, l);
            if noisy {
                let s = self.vision().position_sigma(o.x.hypot(o.y));
                o.x += s * self.rng.sample::<f64, _>(StandardNormal);
                o.y += s * self.rng.sample::<f64, _>(StandardNormal);
            }
            v.push(o);
        }
        v.sort_by(|a, b| a.x.hypot(a.y).total_cmp(&b.x.hypot(b.y)));
        v
    }

    /// `n` false detections: random labels at random places in view.
    pub fn false_detections(&mut self, n: usize) -> Vec<Observation> {
        (0..n)
            .map(|_| {
                let r = self.rng.gen_range(0.5..MAX_RANGE - 1.0);
                let a = self.rng.gen_range(-HALF_FOV..HALF_FOV);
                Observation {
                    label: Label::ALL[self.rng.gen_range(0..4)],
                    x: r * a.cos(),
                    y: r * a.sin(),
                    confidence: None,
                }
            })
            .collect()
    }

    /// A frame with `ratio` (e.g. 1.2 for 120 %) false detections per real
    /// one appended, the real ones capped at `max_real` closest.
    pub fn frame_with_outliers(
        &mut self,
        truth: &Pose,
        max_real: usize,
        ratio: f64,
    ) -> Vec<Observation> {
        let mut v = self.frame(truth, true);
        v.truncate(max_real);
        let n_false = (v.len() as f64 * ratio).round() as usize;
        let f = self.false_detections(n_false);
        v.extend(f);
        v
    }

    pub fn gauss(&mut self) -> f64 {
        self.rng.sample::<f64, _>(StandardNormal)
    }
}

/// The true pose of a robot walking an arc: `v` m/s forward, `w` rad/s.
pub fn arc(start: &Pose, v: f64, w: f64, t: f64) -> Pose {
    if w.abs() < 1e-12 {
        return start.compose(&Pose::new(v * t, 0.0, 0.0));
    }
    let r = v / w;
    let a = w * t;
    start.compose(&Pose::new(r * a.sin(), r * (1.0 - a.cos()), a))
}

/// Errors of a run: (position, heading) per landmark frame.
pub struct Errors {
    pub position: Vec<f64>,
    pub heading: Vec<f64>,
}

impl Errors {
    pub fn last(&self) -> (f64, f64) {
        (
            *self.position.last().unwrap(),
            *self.heading.last().unwrap(),
        )
    }
    pub fn mean_position(&self) -> f64 {
        self.position.iter().sum::<f64>() / self.position.len() as f64
    }
    pub fn mean_heading(&self) -> f64 {
        self.heading.iter().sum::<f64>() / self.heading.len() as f64
    }
    /// Share of frames off by more than 0.5 m or 0.15 rad (the paper's divergence).
    pub fn diverged_share(&self) -> f64 {
        let n = self
            .position
            .iter()
            .zip(&self.heading)
            .filter(|(p, h)| **p > 0.5 || **h > 0.15)
            .count();
        n as f64 / self.position.len() as f64
    }
}

/// Drives `loc` along `truth(t)` for `seconds`: odometry at 100 Hz with a
/// 3 % scale error and a heading drift of 0.02 rad/s, a landmark frame from
/// `frame(t, truth)` at 30 Hz; the error after every frame.
pub fn drive(
    loc: &mut dyn Localizer,
    seconds: f64,
    truth: impl Fn(f64) -> Pose,
    mut frame: impl FnMut(f64, &Pose) -> Vec<Observation>,
) -> Errors {
    let mut errors = Errors {
        position: Vec::new(),
        heading: Vec::new(),
    };
    let dt = 0.01;
    let mut odometry = Pose::new(10.0, -5.0, 1.0);
    let mut prev_truth = truth(0.0);
    loc.odometry(0.0, &odometry);
    let mut next_frame = 0.0;
    let steps = (seconds / dt).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let now = truth(t);
        let inc = prev_truth.between(&now);
        let drifted = Pose::new(inc.x * 1.03, inc.y * 1.03, inc.theta + 0.02 * dt);
        odometry = odometry.compose(&drifted);
        prev_truth = now;
        loc.odometry(t, &odometry);
        if t + 1e-9 >= next_frame {
            next_frame += 1.0 / 30.0;
            let obs = frame(t, &now);
            loc.landmarks(t, &obs);
            let out = loc.output().pose;
            assert!(out.is_finite(), "non-finite output at t = {t}");
            errors.position.push(out.distance(&now));
            errors.heading.push(out.heading_error(&now));
        }
    }
    errors
}

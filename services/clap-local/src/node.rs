//! The local node: everything the clap-local process does with one message,
//! as a pure step, so that the process (`claploc-clap-local`) and the
//! offline run (`claploc localize`) run the same code.
//!
//! On each `LandmarkFrame` it runs [`ClapLocal`]: observations, pair
//! hypotheses, and the local cluster around the prior, the fused pose at
//! the frame's time (from the fused-pose history, carried with the odometry
//! when the frame is newer). It gives the `LocalEstimate` (valid 0 without
//! a prior or without support) and the frame's `Hypotheses` with the
//! odometry pose at the frame's time, for the verifier; both carry the
//! frame's `stamp_ns` and `origin_ns`. While fusion says `NOT_LOCALIZED`
//! there is no prior: hypotheses only.
//!
//! The camera's calibration ([`Calibrator`], `[calibration]`) is applied
//! here, before the pair hypotheses: each detection is corrected for the
//! learned range scale and bearing offset, the vision sigma scaled by the
//! measured spread, and the frame is taken at its *exposure* (its stamp less
//! the learned latency): its prior, its odometry pose and the stamps of its
//! estimate and hypotheses are those of the exposure. Each frame whose pose
//! is confirmed then teaches the calibrator; a reset, a fall, candidates,
//! "not localized" or a restarted odometry freeze it for `settle_s`.
//!
//! Rejections are counted by [`RejectReason`] ([`LocalNode::counters`]):
//! codes 0-5 by [`ClapLocal`], the frame and stream reasons by the node.

use crate::calibration::{Attitude, Calibrator, Estimate, Match, TiltHistory, tilt_of};
use crate::{ClapLocal, RawObservation, RejectCounters, RejectReason};
use claploc_geometry::frame::{self, Body, Field, Transform};
use claploc_geometry::{Pose, PoseHistory};
use rt_config::{CalibrationFile, Config, ConfigError};
use shared_types::stamp::{StampGate, seconds};
use shared_types::{
    Calibration, FusedPose, Hypotheses, Hypothesis, LandmarkFrame, LocalEstimate, MAX_LANDMARKS,
    Odometry, Pose2d, calibration_status, odometry_status, pose_status,
};

/// Samples kept of the odometry and fused-pose streams (1 s at 500 Hz,
/// as the tilt's): the longest a frame may arrive after its exposure and
/// still find them.
const HISTORY: usize = TiltHistory::CAPACITY;
/// Frames in a row going back in time before their source counts as restarted.
pub const RESYNC_AFTER_FRAMES: u32 = 10;

/// The local process's state and policy; see the module doc.
pub struct LocalNode {
    local: ClapLocal,
    /// The node's own rejections (the frame and stream reasons).
    counters: RejectCounters,
    odometry: PoseHistory<frame::Odometry, Body>,
    fused: PoseHistory<Field, Body>,
    localized: bool,
    /// Fusion says the heading is lost (a fall, until the verifier gives it
    /// back): the frame's estimate confirms no pose to gate foreign
    /// observations by.
    fallen: bool,
    frames: StampGate,
    hypotheses: Box<Hypotheses>,
    estimate: LocalEstimate,
    calibration: Calibrator,
    /// The frame's matched detections, for the calibrator.
    matches: Vec<Match>,
    publish_every: f64,
    /// Stamp (s) of the last calibration message handed out.
    last_calibration: Option<f64>,
    last_frame: f64,
    tilt: TiltHistory,
}

impl LocalNode {
    /// A node for the config.
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        Ok(Self {
            local: ClapLocal::new(config)?,
            counters: RejectCounters::default(),
            odometry: PoseHistory::new(HISTORY),
            fused: PoseHistory::new(HISTORY),
            localized: false,
            fallen: false,
            frames: StampGate::new(RESYNC_AFTER_FRAMES),
            hypotheses: Box::new(Hypotheses::empty()),
            estimate: LocalEstimate::default(),
            calibration: Calibrator::new(&config.calibration, None),
            matches: Vec::with_capacity(MAX_LANDMARKS),
            publish_every: config.calibration.publish_every_s,
            last_calibration: None,
            last_frame: 0.0,
            tilt: TiltHistory::new(),
        })
    }

    /// Starts the calibration from a persisted one instead of the
    /// identity; its standard deviations are floored at a twentieth of
    /// `calibration.prior_std` (and `tilt_prior_std`), so the data can
    /// still move it.
    pub fn load_calibration(&mut self, file: &CalibrationFile, config: &Config) {
        let c = &config.calibration;
        let v = file.values(c.tilt_prior_std);
        let prior = core::array::from_fn(|i| Estimate {
            value: v[i][0],
            std: v[i][1].max(crate::calibration::prior_std(c, i) / 20.0),
        });
        self.calibration = Calibrator::new(&config.calibration, Some(prior));
    }

    /// Where the calibration persists: `calibration.path` while the
    /// calibration is on and a path is set.
    pub fn calibration_path(config: &Config) -> Option<std::path::PathBuf> {
        (config.calibration.enabled && !config.calibration.path.is_empty())
            .then(|| std::path::PathBuf::from(&config.calibration.path))
    }

    /// Starts the calibration from the persisted file
    /// ([`LocalNode::calibration_path`]) as the live process and the
    /// offline run both do at start; the file read, or `None` without a
    /// path or before the first run (no file: the identity). A broken file
    /// is an error naming it and the key: dropping it would be a silent
    /// guess.
    pub fn load_persisted_calibration(
        &mut self,
        config: &Config,
    ) -> Result<Option<CalibrationFile>, ConfigError> {
        let Some(path) = Self::calibration_path(config) else {
            return Ok(None);
        };
        let file = CalibrationFile::load(&path)?;
        if let Some(f) = &file {
            self.load_calibration(f, config);
        }
        Ok(file)
    }

    /// The applied calibration as a file to persist.
    pub fn calibration_file(&self) -> CalibrationFile {
        CalibrationFile::from_values(self.calibration.state().applied.map(|e| [e.value, e.std]))
    }

    /// The calibrator.
    pub fn calibrator(&self) -> &Calibrator {
        &self.calibration
    }

    /// The calibration message of the last frame, when one is due
    /// (`calibration.publish_every_s` after the last one handed out).
    pub fn calibration_due(&mut self) -> Option<Calibration> {
        let t = self.last_frame;
        if self
            .last_calibration
            .is_some_and(|last| t - last < self.publish_every && t >= last)
        {
            return None;
        }
        self.last_calibration = Some(t);
        Some(self.calibration_message())
    }

    /// The calibration as a message, stamped with the last frame's stamp.
    pub fn calibration_message(&self) -> Calibration {
        let s = self.calibration.state();
        let mut status = 0;
        if self.calibration.enabled() {
            status |= calibration_status::ENABLED;
        }
        if s.frozen {
            status |= calibration_status::FROZEN;
        }
        let learned = [
            calibration_status::SCALE_LEARNED,
            calibration_status::BEARING_LEARNED,
            calibration_status::LATENCY_LEARNED,
            calibration_status::TILT_LEARNED,
        ];
        let mut m = Calibration {
            header: shared_types::Header {
                stamp_ns: shared_types::stamp::stamp_ns(self.last_frame),
                ..shared_types::Header::default()
            },
            applied: s.applied.map(|e| e.value),
            applied_std: s.applied.map(|e| e.std),
            sigma_factor: s.sigma_factor,
            frames_used: s.frames_used,
            batches: s.batches,
            ..Calibration::default()
        };
        for (i, e) in s.estimate.iter().enumerate() {
            if let Some(e) = e {
                m.estimate[i] = e.value;
                m.estimate_std[i] = e.std;
                status |= learned[i];
            }
        }
        m.status = status;
        m
    }

    /// The local path (its map, observations and hypotheses of the last frame).
    pub fn local(&self) -> &ClapLocal {
        &self.local
    }

    /// The last frame's estimate (after [`Self::frame`] returned `true`).
    pub fn estimate(&self) -> &LocalEstimate {
        &self.estimate
    }

    /// The last frame's hypotheses (after [`Self::frame`] returned `true`).
    pub fn hypotheses(&self) -> &Hypotheses {
        &self.hypotheses
    }

    /// Rejections by reason since construction: [`ClapLocal`]'s and the
    /// node's (see the module doc).
    pub fn counters(&self) -> RejectCounters {
        self.local.counters().plus(&self.counters)
    }

    /// Counts `n` rejections for `reason`.
    pub fn count(&mut self, reason: RejectReason, n: u64) {
        self.counters.add(reason, n);
    }

    /// One odometry sample.
    pub fn odometry_sample(&mut self, o: &Odometry) {
        if o.status & odometry_status::REINITIALISED != 0 {
            // a new odometry frame: the old samples are not comparable
            self.odometry.clear();
            self.tilt.clear();
            self.calibration.unsettle(seconds(o.header.stamp_ns));
        }
        if self.odometry.push(
            seconds(o.header.stamp_ns),
            Transform::from_pose(o.planar.into()),
        ) {
            self.tilt.push(
                seconds(o.header.stamp_ns),
                tilt_of(o.orientation, o.planar.theta),
            );
        } else {
            self.count(RejectReason::StreamSampleInvalid, 1);
        }
    }

    /// One fused pose.
    pub fn pose_sample(&mut self, p: &FusedPose) {
        self.localized = p.status & pose_status::NOT_LOCALIZED == 0;
        self.fallen = p.status & pose_status::FALLEN != 0;
        let unsure = pose_status::NOT_LOCALIZED
            | pose_status::FALLEN
            | pose_status::CANDIDATES
            | pose_status::RESET;
        if p.status & unsure != 0 {
            self.calibration.unsettle(seconds(p.header.stamp_ns));
        }
        if !self.localized || p.status & pose_status::RESET != 0 {
            // the pose jumped (or is none): no interpolation across it
            self.fused.clear();
        }
        if self.localized
            && !self.fused.push(
                seconds(p.header.stamp_ns),
                Transform::from_pose(p.pose.into()),
            )
        {
            self.count(RejectReason::StreamSampleInvalid, 1);
        }
    }

    /// Runs the local path on `frame`; `false` when it was rejected.
    pub fn frame(&mut self, frame: &LandmarkFrame) -> bool {
        if frame.count as usize > MAX_LANDMARKS {
            self.count(RejectReason::FrameCountOverCapacity, 1);
            return false;
        }
        let stamp = frame.header.stamp_ns;
        if !self.frames.check(stamp).accepted() {
            self.count(RejectReason::FrameOutOfOrder, 1);
            return false;
        }
        let t_stamp = seconds(stamp);
        self.last_frame = t_stamp;
        // the frame at its exposure, its detections corrected
        let applied = self.calibration.applied();
        let latency_ns = shared_types::stamp::stamp_ns(applied[crate::calibration::LATENCY]);
        let stamp = stamp.saturating_sub(latency_ns);
        let t = seconds(stamp);
        let cal = &self.calibration;
        let tilt = self.tilt.at(t);
        self.local.set_sigma_factor(cal.sigma_factor());
        self.local
            .set_observations(frame.landmarks().iter().map(|l| {
                let raw = RawObservation::from(l);
                let [x, y] = cal.correct_tilted([raw.x, raw.y], tilt);
                RawObservation { x, y, ..raw }
            }));
        self.local.generate();
        let odometry = self
            .odometry
            .at_or_carried(t, &self.odometry)
            .map_or(Pose::IDENTITY, |o| o.pose());
        let prior = if self.localized {
            self.fused
                .at_or_carried(t, &self.odometry)
                .map(|p| p.pose())
        } else {
            None
        };
        let estimate = prior.and_then(|p| self.local.cluster(&p));
        self.teach_calibration(t_stamp, estimate.as_ref(), prior.as_ref(), tilt);

        let header = shared_types::Header {
            stamp_ns: stamp,
            origin_ns: frame.header.origin_ns,
            ..shared_types::Header::default()
        };
        self.estimate = LocalEstimate {
            header,
            frame_seq: frame.header.seq,
            prior: Pose2d::from(prior.unwrap_or(Pose::IDENTITY)),
            total: self.local.hypotheses().len() as u32,
            observations: self.local.observations().len().min(u8::MAX as usize) as u8,
            fitting: prior.map_or(0, |p| self.local.fitting(&p).min(u8::MAX as usize)) as u8,
            ..LocalEstimate::default()
        };
        if let Some(e) = estimate {
            self.estimate.pose = Pose2d::from(e.pose);
            self.estimate.cov = e.cov;
            self.estimate.support = e.support;
            self.estimate.total = e.total;
            self.estimate.valid = 1;
        }
        let h = &mut *self.hypotheses;
        h.header = header;
        h.frame_seq = frame.header.seq;
        h.odometry_at_frame = Pose2d::from(odometry);
        h.truncated = self.local.truncated() as u32;
        // the pool's foreign gate: under the frame's own estimate, unless down
        let confirmed = estimate.filter(|_| !self.fallen).map(|e| e.pose);
        let mut n = 0;
        for (dst, src) in h
            .poses
            .iter_mut()
            .zip(self.local.pool_hypotheses(confirmed.as_ref()))
        {
            *dst = Hypothesis {
                pose: Pose2d::from(src.pose),
                weight: src.weight,
            };
            n += 1;
        }
        h.count = n as u32;
        true
    }

    /// The frame's evidence to the calibrator: the refined fix and its
    /// associations when the pose is confirmed (localized, not down).
    fn teach_calibration(
        &mut self,
        t_stamp: f64,
        estimate: Option<&crate::LocalEstimate>,
        prior: Option<&Pose>,
        tilt: [f64; 2],
    ) {
        if !self.calibration.enabled() {
            return;
        }
        self.matches.clear();
        let fix = estimate.filter(|e| self.localized && !self.fallen && e.associated >= 3);
        if fix.is_some() {
            let factor = self.local.sigma_factor();
            self.matches
                .extend(self.local.associations().map(|(o, l)| Match {
                    obs: [o.x, o.y],
                    sigma: o.sigma / factor,
                    map: [l.x, l.y],
                }));
        }
        self.calibration.frame(
            t_stamp,
            fix.map(|e| (&e.pose, &e.cov)),
            &self.matches,
            prior.map(|&prior| Attitude { tilt, prior }),
            &self.odometry,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{Header, Landmark, LandmarkFrame};

    fn odometry(stamp_ns: u64, orientation: [f64; 4]) -> Odometry {
        Odometry {
            header: Header {
                stamp_ns,
                ..Header::default()
            },
            orientation,
            status: odometry_status::VALID,
            ..Odometry::default()
        }
    }

    /// A node whose calibration applies `kappa` and nothing else, fed 0.2 s
    /// of odometry with `orientation` and a localized pose, then one frame
    /// with a detection at `m`: the observation CLAP is handed.
    fn seen(kappa: f64, orientation: [f64; 4], m: [f64; 2]) -> [f64; 2] {
        let config = Config::default();
        let mut node = LocalNode::new(&config).unwrap();
        node.load_calibration(
            &CalibrationFile::from_values([
                [1.0, 0.001],
                [0.0, 0.001],
                [0.0, 0.001],
                [kappa, 0.001],
            ]),
            &config,
        );
        for k in 0..100 {
            node.odometry_sample(&odometry(1_000_000_000 + k * 2_000_000, orientation));
        }
        node.pose_sample(&FusedPose {
            header: Header {
                stamp_ns: 1_198_000_000,
                ..Header::default()
            },
            status: pose_status::LOCALIZED,
            ..FusedPose::default()
        });
        let mut frame = LandmarkFrame::default();
        frame.header.stamp_ns = 1_100_000_000;
        frame.push(Landmark {
            label: 1,
            confidence: 1.0,
            x: m[0],
            y: m[1],
            ..Landmark::default()
        });
        assert!(node.frame(&frame));
        let o = node.local().observations()[0];
        [o.x, o.y]
    }

    #[test]
    fn a_frame_is_corrected_for_the_tilt_of_the_body_at_its_exposure() {
        // the body leans 1 degree forward (nose down), a detection 4 m ahead
        let d = 1f64.to_radians();
        let leaning = [(0.5 * d).cos(), 0.0, (0.5 * d).sin(), 0.0];
        let m = [4.0, 0.0];
        let kappa = 1.0 / 0.75;
        let o = seen(kappa, leaning, m);
        // read farther than it is: brought in by kappa r t
        let want = 4.0 / (1.0 + kappa * 4.0 * d.sin());
        assert!((o[0] - want).abs() < 1e-9 && o[1].abs() < 1e-12, "{o:?}");
        assert!(o[0] < 3.7, "{o:?}");
        // upright, or no tilt learned: as it came
        assert_eq!(seen(kappa, [1.0, 0.0, 0.0, 0.0], m), m);
        assert_eq!(seen(0.0, leaning, m), m);
    }
}

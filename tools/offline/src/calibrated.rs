//! A fixed camera calibration for a method that learns none (the
//! baselines): [`Calibrated`] corrects every frame before the method sees
//! it, with the values of a calibration file (`calibration.path`,
//! docs/calibration.md), as CLAP's local node corrects its frames with the
//! values it applies.
//!
//! * Range scale `k` and bearing offset `beta`: each detection becomes
//!   `R(-beta) m / k` ([`undo_camera_error`], the local node's formula).
//! * Latency `L`: a frame stamped `t` shows the body at its exposure
//!   `t - L`. CLAP matches it against the pose at `t - L`; a method that
//!   takes every frame at its stamp gets the detections moved from the body
//!   at `t - L` into the body at `t` by the odometry between the two (the
//!   odometry kept over the last [`HISTORY_S`] s, interpolated).
//! * Tilt `kappa`: each detection is taken out of the ground projection's
//!   tilt ([`undo_tilt`]) with the body's attitude at the exposure (the
//!   odometry sample nearest it, [`TiltHistory`] as in the local node;
//!   none from odometry records).
//!
//! Nothing allocates per step: the odometry history and the frame's buffer
//! keep their capacity (the buffer grows only for a frame larger than any
//! before).

use crate::runner::{PoseOutput, interpolate};
use crate::{Localizer, OdometrySample};
use clap_local::calibration::{
    QUANTITIES, TiltHistory, bounds, tilt_of, undo_camera_error, undo_tilt,
};
use claploc_geometry::Pose;
use rt_config::{CalibrationConfig, CalibrationFile};
use scenario::Observation;
use std::collections::VecDeque;

/// How far back the odometry is kept beyond the latency, s.
pub const HISTORY_S: f64 = 0.2;
/// The most odometry samples kept (500 Hz over 1 s; older ones drop).
const HISTORY_CAP: usize = 512;
/// The frame buffer's first capacity, detections (a larger frame grows it
/// once; every detection is corrected and passed on).
const FRAME_CAP: usize = 64;

/// A method whose frames are corrected with a fixed calibration.
pub struct Calibrated {
    inner: Box<dyn Localizer>,
    scale: f64,
    bearing: f64,
    latency: f64,
    tilt: f64,
    /// The orientation of the next odometry sample ([`Localizer::attitude`]).
    orientation: [f64; 4],
    history: VecDeque<OdometrySample>,
    tilts: TiltHistory,
    frame: Vec<Observation>,
    /// The file's values that lay beyond [`bounds`] and were brought to them.
    clamped: [bool; QUANTITIES],
}

/// The quantities' names, for the summary.
const NAMES: [&str; QUANTITIES] = ["range scale", "bearing offset", "latency", "tilt"];

impl Calibrated {
    /// `inner` with its frames corrected by `file`'s values (their
    /// standard deviations do not matter: nothing is learned), each held
    /// within `cfg`'s [`bounds`] as the local node holds its own; the
    /// summary names a value that had to be.
    pub fn new(inner: Box<dyn Localizer>, file: &CalibrationFile, cfg: &CalibrationConfig) -> Self {
        let (lo, hi) = bounds(cfg);
        let given = [
            file.range_scale,
            file.bearing_offset_rad,
            file.latency_s,
            file.tilt_per_m,
        ];
        let v: [f64; QUANTITIES] = std::array::from_fn(|i| given[i].clamp(lo[i], hi[i]));
        Self {
            inner,
            scale: v[0],
            bearing: v[1],
            latency: v[2],
            tilt: v[3],
            clamped: std::array::from_fn(|i| v[i] != given[i]),
            orientation: crate::odometry::UPRIGHT,
            tilts: TiltHistory::new(),
            history: VecDeque::with_capacity(HISTORY_CAP),
            frame: Vec::with_capacity(FRAME_CAP),
        }
    }

    fn remember(&mut self, t: f64, pose: &Pose) {
        if self.history.len() == HISTORY_CAP {
            self.history.pop_front();
        }
        self.history.push_back(OdometrySample {
            t,
            pose: *pose,
            fallen: false,
            orientation: self.orientation,
        });
        self.tilts.push(t, tilt_of(self.orientation, pose.theta));
        let keep = t - self.latency - HISTORY_S;
        while self.history.len() > 2 && self.history.front().is_some_and(|s| s.t < keep) {
            self.history.pop_front();
        }
    }

    /// The odometry pose at `t` from the history (the oldest or newest
    /// sample beyond its ends; `None` while it is empty).
    fn odometry_at(&self, t: f64) -> Option<Pose> {
        let i = self.history.partition_point(|s| s.t <= t);
        match (
            i.checked_sub(1).map(|k| &self.history[k]),
            self.history.get(i),
        ) {
            (Some(a), Some(b)) => Some(interpolate(a, b, t)),
            (Some(a), None) => Some(a.pose),
            (None, Some(b)) => Some(b.pose),
            (None, None) => None,
        }
    }
}

impl Localizer for Calibrated {
    fn attitude(&mut self, orientation: [f64; 4]) {
        self.orientation = orientation;
        self.inner.attitude(orientation);
    }

    fn odometry(&mut self, t: f64, odometry: &Pose) {
        self.remember(t, odometry);
        self.inner.odometry(t, odometry);
    }

    fn odometry_at_frame(&mut self, t: f64, odometry: &Pose) {
        self.remember(t, odometry);
        self.inner.odometry_at_frame(t, odometry);
    }

    fn landmarks(&mut self, t: f64, observations: &[Observation]) {
        // the body at the exposure, seen from the body at the stamp
        let moved = match (self.odometry_at(t - self.latency), self.odometry_at(t)) {
            (Some(exposure), Some(now)) => now.between(&exposure),
            _ => Pose::IDENTITY,
        };
        let tilt = self.tilts.at(t - self.latency);
        self.frame.clear();
        for o in observations {
            let m = undo_camera_error([o.x, o.y], self.scale, self.bearing);
            let [x, y] = moved.transform_point(undo_tilt(m, self.tilt, tilt));
            self.frame.push(Observation { x, y, ..*o });
        }
        self.inner.landmarks(t, &self.frame);
    }

    fn fall(&mut self, t: f64, fallen: bool) {
        self.inner.fall(t, fallen);
    }

    fn reset_request(&mut self, t: f64, request: &shared_types::ResetRequest) {
        self.inner.reset_request(t, request);
    }

    fn output(&self) -> PoseOutput {
        self.inner.output()
    }

    fn fused(&self) -> Option<shared_types::FusedPose> {
        self.inner.fused()
    }

    fn summary(&self) -> Option<String> {
        let mut own = format!(
            "frames corrected with the calibration file: range scale {:.4}, bearing offset {:.2} \
             deg, latency {:.0} ms, tilt {:.3} /m (calibration.path)",
            self.scale,
            self.bearing.to_degrees(),
            self.latency * 1e3,
            self.tilt
        );
        let clamped: Vec<&str> = (0..QUANTITIES)
            .filter(|&i| self.clamped[i])
            .map(|i| NAMES[i])
            .collect();
        if !clamped.is_empty() {
            own.push_str(&format!(
                ", the file's {} held at the limit (calibration.limits, calibration.tilt_limit)",
                clamped.join(", ")
            ));
        }
        Some(match self.inner.summary() {
            Some(s) => format!("{s}; {own}"),
            None => own,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DeadReckoning;
    use shared_types::Label;
    use std::cell::RefCell;
    use std::rc::Rc;

    /// Records the frames it is given.
    struct Spy(Rc<RefCell<Vec<Observation>>>);

    impl Localizer for Spy {
        fn odometry(&mut self, _t: f64, _odometry: &Pose) {}
        fn landmarks(&mut self, _t: f64, observations: &[Observation]) {
            self.0.borrow_mut().extend_from_slice(observations);
        }
        fn output(&self) -> PoseOutput {
            DeadReckoning::new(None).output()
        }
    }

    fn cal() -> CalibrationConfig {
        CalibrationConfig::default()
    }

    fn file(scale: f64, bearing: f64, latency: f64) -> CalibrationFile {
        CalibrationFile::from_values([[scale, 0.0], [bearing, 0.0], [latency, 0.0], [0.0, 0.0]])
    }

    #[test]
    fn a_frame_is_corrected_and_moved_to_its_stamp() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut c = Calibrated::new(
            Box::new(Spy(seen.clone())),
            &file(1.03, 0.0175, 0.04),
            &cal(),
        );
        // walking forward at 0.5 m/s while turning left at 0.5 rad/s
        for k in 0..=500 {
            let t = k as f64 * 0.002;
            let th = 0.5 * t;
            // the exact arc: x = sin(th) / 0.5 * 0.5, y = (1 - cos th)
            c.odometry(t, &Pose::new(th.sin(), 1.0 - th.cos(), th));
        }
        let t = 1.0;
        // a landmark 3 m ahead and 1 m to the left of the body at the
        // exposure (t - 40 ms), as the camera saw it: turned by its yaw
        // error and 3 % too far
        let exposure = Pose::new((0.5f64 * 0.96).sin(), 1.0 - (0.5f64 * 0.96).cos(), 0.48);
        let b = [3.0, 1.0];
        let (s, co) = 0.0175f64.sin_cos();
        let m = [1.03 * (co * b[0] - s * b[1]), 1.03 * (s * b[0] + co * b[1])];
        c.landmarks(
            t,
            &[Observation {
                label: Label::X,
                x: m[0],
                y: m[1],
                confidence: Some(0.9),
            }],
        );
        let got = seen.borrow()[0];
        let now = Pose::new(0.5f64.sin(), 1.0 - 0.5f64.cos(), 0.5);
        let want = now.inverse_transform_point(exposure.transform_point(b));
        assert!(
            (got.x - want[0]).abs() < 1e-4 && (got.y - want[1]).abs() < 1e-4,
            "{got:?} {want:?}"
        );
        assert_eq!((got.label, got.confidence), (Label::X, Some(0.9)));
    }

    #[test]
    fn a_frame_is_taken_out_of_the_tilt_of_the_body_at_its_exposure() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut f = file(1.0, 0.0, 0.04);
        f.tilt_per_m = 1.0 / 0.75;
        let mut c = Calibrated::new(Box::new(Spy(seen.clone())), &f, &cal());
        // standing; leaning 1 degree forward until 0.95 s, upright after
        let d = 1f64.to_radians();
        for k in 0..=500 {
            let t = k as f64 * 0.002;
            let q = if t < 0.95 {
                [(0.5 * d).cos(), 0.0, (0.5 * d).sin(), 0.0]
            } else {
                crate::odometry::UPRIGHT
            };
            c.attitude(q);
            c.odometry(t, &Pose::new(1.0, 2.0, 0.0));
        }
        // exposed at 0.96 s: upright, as it came; at 0.94 s: leaning
        for (t, want) in [(1.0, 4.0), (0.98, 4.0 / (1.0 + 4.0 / 0.75 * d.sin()))] {
            seen.borrow_mut().clear();
            let o = Observation {
                label: Label::X,
                x: 4.0,
                y: 0.0,
                confidence: None,
            };
            c.landmarks(t, &[o]);
            let got = seen.borrow()[0];
            assert!(
                (got.x - want).abs() < 1e-9 && got.y.abs() < 1e-12,
                "{t}: {got:?}"
            );
        }
    }

    #[test]
    fn the_identity_changes_nothing_and_every_detection_passes() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        let mut c = Calibrated::new(Box::new(Spy(seen.clone())), &file(1.0, 0.0, 0.0), &cal());
        c.odometry(0.0, &Pose::new(1.0, 2.0, 0.3));
        c.odometry(0.1, &Pose::new(1.1, 2.0, 0.3));
        let o = Observation {
            label: Label::T,
            x: 2.5,
            y: -1.25,
            confidence: None,
        };
        c.landmarks(0.1, &[o]);
        let got = seen.borrow()[0];
        assert!((got.x - o.x).abs() < 1e-12 && (got.y - o.y).abs() < 1e-12);
        // a frame larger than the buffer's first capacity loses nothing
        seen.borrow_mut().clear();
        c.landmarks(0.1, &vec![o; 3 * FRAME_CAP]);
        assert_eq!(seen.borrow().len(), 3 * FRAME_CAP);
    }

    #[test]
    fn a_file_beyond_the_limits_is_held_at_them_and_the_summary_says_so() {
        let seen = Rc::new(RefCell::new(Vec::new()));
        // a range scale of 1.5 and a tilt of 10 /m: beyond 1 + 0.15 and 4
        let mut f = file(1.5, 0.0, 0.0);
        f.tilt_per_m = 10.0;
        let mut c = Calibrated::new(Box::new(Spy(seen.clone())), &f, &cal());
        c.odometry(0.0, &Pose::new(0.0, 0.0, 0.0));
        c.odometry(0.1, &Pose::new(0.0, 0.0, 0.0));
        let o = Observation {
            label: Label::T,
            x: 4.6,
            y: 0.0,
            confidence: None,
        };
        c.landmarks(0.1, &[o]);
        let got = seen.borrow()[0];
        assert!((got.x - 4.0).abs() < 1e-9, "{got:?}");
        let summary = c.summary().unwrap();
        assert!(
            summary.contains("range scale 1.1500")
                && summary.contains("the file's range scale, tilt held at the limit"),
            "{summary}"
        );
        // within the limits nothing is said
        let c = Calibrated::new(Box::new(Spy(seen.clone())), &file(1.03, 0.0, 0.0), &cal());
        assert!(!c.summary().unwrap().contains("limit"));
    }
}

//! [`FrameValidator`]: the checks every landmark frame passes.

use crate::Reason;
use claploc_geometry::screen::{DetectionDrop, screen_detection};
use rt_config::{Config, KeepOrder};
use shared_types::{Landmark, LandmarkFrame, MAX_LANDMARKS};

/// What an accepted frame lost on the way: detections dropped, by reason
/// code (only the detection codes and [`Reason::SourceRestarted`] are used).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Accepted {
    /// Counts by [`Reason`] code.
    pub dropped: [u32; Reason::COUNT],
}

impl Accepted {
    /// `(reason, count)` of every non-zero count.
    pub fn counts(&self) -> impl Iterator<Item = (Reason, u32)> + '_ {
        Reason::ALL
            .into_iter()
            .zip(self.dropped)
            .filter(|(_, n)| *n > 0)
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Candidate {
    landmark: Landmark,
    range: f64,
    index: usize,
}

/// Validates landmark frames of one stream against the previous accepted
/// frame and the configured limits, and writes the frame to publish.
#[derive(Debug, Clone)]
pub struct FrameValidator {
    max_range: f64,
    confidence_threshold: f64,
    max_landmarks: usize,
    keep: KeepOrder,
    max_future_ns: u64,
    resync_after: u32,
    /// Stamp and host time of the previous accepted frame.
    last: Option<(u64, u64)>,
    time_rejects_in_row: u32,
    scratch: [Candidate; MAX_LANDMARKS],
}

impl FrameValidator {
    /// A validator for the config's `[intake]`, `vision.max_range` and
    /// `clap.max_landmarks`.
    pub fn new(config: &Config) -> Self {
        Self {
            max_range: config.vision.max_range,
            confidence_threshold: config.intake.confidence_threshold,
            max_landmarks: config.clap.max_landmarks.min(MAX_LANDMARKS),
            keep: config.intake.keep,
            max_future_ns: shared_types::stamp::Nanos::from_secs(config.intake.max_future_s).ns(),
            resync_after: config.intake.resync_after,
            last: None,
            time_rejects_in_row: 0,
            scratch: [Candidate::default(); MAX_LANDMARKS],
        }
    }

    /// Checks `frame`, received at host time `now_ns` (`CLOCK_MONOTONIC`).
    ///
    /// `Err(code)`: the whole frame is rejected ([`Reason`] 0-5), `out` is
    /// untouched and the time base stays. `Ok`: `out` holds the frame to
    /// publish (header copied, the kept detections closest first, padding
    /// zero) and what was dropped from it.
    ///
    /// Order of checks: the count, then every detection for non-finite
    /// values and a confidence outside [0, 1], then the stamp against the
    /// previous accepted frame, then each detection's label, range and
    /// confidence threshold, then the cap.
    pub fn validate(
        &mut self,
        frame: &LandmarkFrame,
        now_ns: u64,
        out: &mut LandmarkFrame,
    ) -> Result<Accepted, Reason> {
        if frame.count as usize > MAX_LANDMARKS {
            return Err(Reason::CountOverCapacity);
        }
        for l in frame.landmarks() {
            if !(l.x.is_finite() && l.y.is_finite() && l.confidence.is_finite()) {
                return Err(Reason::NonFinite);
            }
            if !(0.0..=1.0).contains(&l.confidence) {
                return Err(Reason::ConfidenceOutOfRange);
            }
        }
        let mut accepted = Accepted::default();
        self.check_time(frame.header.stamp_ns, now_ns, &mut accepted)?;

        let mut n = 0;
        for (index, l) in frame.landmarks().iter().enumerate() {
            let range = match screen_detection(l.label, l.x, l.y, self.max_range) {
                Ok((_, range)) => range,
                Err(drop) => {
                    let reason = match drop {
                        // rejected with the whole frame above
                        DetectionDrop::NonFinite => Reason::NonFinite,
                        DetectionDrop::UnknownLabel => Reason::UnknownLabel,
                        DetectionDrop::BeyondRange => Reason::BeyondRange,
                    };
                    accepted.dropped[reason.code()] += 1;
                    continue;
                }
            };
            if (l.confidence as f64) < self.confidence_threshold {
                accepted.dropped[Reason::LowConfidence.code()] += 1;
                continue;
            }
            self.scratch[n] = Candidate {
                landmark: Landmark {
                    label: l.label,
                    _pad: [0; 3],
                    confidence: l.confidence,
                    x: l.x,
                    y: l.y,
                },
                range,
                index,
            };
            n += 1;
        }
        let kept = &mut self.scratch[..n];
        let closest =
            |a: &Candidate, b: &Candidate| a.range.total_cmp(&b.range).then(a.index.cmp(&b.index));
        match self.keep {
            KeepOrder::Closest => kept.sort_unstable_by(closest),
            KeepOrder::MostConfident => kept.sort_unstable_by(|a, b| {
                b.landmark
                    .confidence
                    .total_cmp(&a.landmark.confidence)
                    .then(closest(a, b))
            }),
        }
        let keep = n.min(self.max_landmarks);
        accepted.dropped[Reason::Capped.code()] += (n - keep) as u32;
        let kept = &mut self.scratch[..keep];
        if self.keep == KeepOrder::MostConfident {
            kept.sort_unstable_by(closest);
        }
        *out = LandmarkFrame {
            header: frame.header,
            ..LandmarkFrame::default()
        };
        for c in kept.iter() {
            out.push(c.landmark);
        }
        Ok(accepted)
    }

    fn check_time(
        &mut self,
        stamp: u64,
        now_ns: u64,
        accepted: &mut Accepted,
    ) -> Result<(), Reason> {
        let verdict = match self.last {
            None => Ok(()),
            Some((last_stamp, last_host)) => {
                let host_advance = now_ns.saturating_sub(last_host);
                if stamp < last_stamp {
                    Err(Reason::TimestampBackwards)
                } else if stamp == last_stamp {
                    // a resend, not a sign of a restarted source
                    return Err(Reason::TimestampDuplicate);
                } else if stamp - last_stamp > host_advance.saturating_add(self.max_future_ns) {
                    Err(Reason::TimestampFuture)
                } else {
                    Ok(())
                }
            }
        };
        match verdict {
            Ok(()) => {
                self.time_rejects_in_row = 0;
            }
            Err(code) => {
                if self.time_rejects_in_row < self.resync_after {
                    self.time_rejects_in_row += 1;
                    return Err(code);
                }
                // the source restarted: this frame is the new time base
                self.time_rejects_in_row = 0;
                accepted.dropped[Reason::SourceRestarted.code()] += 1;
            }
        }
        self.last = Some((stamp, now_ns));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn lm(label: u8, x: f64, y: f64, confidence: f32) -> Landmark {
        Landmark {
            label,
            _pad: [0; 3],
            confidence,
            x,
            y,
        }
    }

    fn frame(stamp_ns: u64, landmarks: &[Landmark]) -> LandmarkFrame {
        let mut f = LandmarkFrame::default();
        f.header.stamp_ns = stamp_ns;
        for l in landmarks {
            f.push(*l);
        }
        f
    }

    fn validator(edit: impl FnOnce(&mut Config)) -> FrameValidator {
        let mut c = Config::default();
        edit(&mut c);
        c.validate().unwrap();
        FrameValidator::new(&c)
    }

    fn two() -> [Landmark; 2] {
        [lm(0, 2.0, 0.0, 1.0), lm(1, 1.0, 1.0, 0.5)]
    }

    #[test]
    fn a_good_frame_passes_closest_first() {
        let mut v = validator(|_| {});
        let mut out = LandmarkFrame::default();
        let mut f = frame(10 * MS, &two());
        f.header.origin_ns = 77;
        f.landmarks[0]._pad = [9; 3];
        let a = v.validate(&f, 1_000 * MS, &mut out).unwrap();
        assert_eq!(a, Accepted::default());
        assert_eq!(out.header, f.header);
        assert_eq!(out.landmarks(), &[two()[1], lm(0, 2.0, 0.0, 1.0)]);
        assert_eq!(out.landmarks()[1]._pad, [0; 3], "padding zeroed");
    }

    #[test]
    fn a_count_above_capacity_is_rejected() {
        let mut v = validator(|_| {});
        let mut out = LandmarkFrame::default();
        let mut f = frame(MS, &two());
        f.count = 1000;
        assert_eq!(v.validate(&f, MS, &mut out), Err(Reason::CountOverCapacity));
        assert_eq!(out, LandmarkFrame::default(), "out untouched");
        f.count = MAX_LANDMARKS as u32;
        assert!(
            v.validate(&f, MS, &mut out).is_ok(),
            "the capacity itself is fine"
        );
    }

    #[test]
    fn non_finite_values_reject_the_frame() {
        let mut out = LandmarkFrame::default();
        for bad in [
            lm(0, f64::NAN, 1.0, 1.0),
            lm(0, 1.0, f64::INFINITY, 1.0),
            lm(0, 1.0, 1.0, f32::NAN),
        ] {
            let mut v = validator(|_| {});
            let f = frame(MS, &[two()[0], bad]);
            assert_eq!(
                v.validate(&f, MS, &mut out),
                Err(Reason::NonFinite),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn confidence_outside_unit_interval_rejects_the_frame() {
        let mut out = LandmarkFrame::default();
        for c in [-0.1f32, 1.5] {
            let mut v = validator(|_| {});
            let f = frame(MS, &[lm(0, 1.0, 1.0, c)]);
            assert_eq!(
                v.validate(&f, MS, &mut out),
                Err(Reason::ConfidenceOutOfRange)
            );
        }
    }

    #[test]
    fn unknown_labels_far_and_unconfident_detections_are_dropped() {
        let mut v = validator(|c| c.intake.confidence_threshold = 0.3);
        let mut out = LandmarkFrame::default();
        let f = frame(
            MS,
            &[
                lm(4, 1.0, 0.0, 1.0),
                lm(200, 1.0, 0.0, 1.0),
                lm(2, 25.0, 0.0, 1.0),
                lm(3, 3.0, 0.0, 0.2),
                lm(3, 3.0, 0.0, 0.3),
            ],
        );
        let a = v.validate(&f, MS, &mut out).unwrap();
        assert_eq!(a.dropped[Reason::UnknownLabel.code()], 2);
        assert_eq!(a.dropped[Reason::BeyondRange.code()], 1);
        assert_eq!(a.dropped[Reason::LowConfidence.code()], 1);
        assert_eq!(out.landmarks(), &[lm(3, 3.0, 0.0, 0.3)]);
        assert_eq!(
            a.counts().collect::<Vec<_>>(),
            vec![
                (Reason::UnknownLabel, 2),
                (Reason::BeyondRange, 1),
                (Reason::LowConfidence, 1)
            ]
        );
    }

    #[test]
    fn the_cap_keeps_the_closest_or_the_most_confident() {
        let many: Vec<Landmark> = (0..10)
            .map(|i| lm(0, 1.0 + i as f64, 0.0, 0.1 * (i as f32 % 10.0)))
            .collect();
        let mut out = LandmarkFrame::default();
        let mut v = validator(|c| c.clap.max_landmarks = 3);
        let a = v.validate(&frame(MS, &many), MS, &mut out).unwrap();
        assert_eq!(a.dropped[Reason::Capped.code()], 7);
        let xs: Vec<f64> = out.landmarks().iter().map(|l| l.x).collect();
        assert_eq!(xs, vec![1.0, 2.0, 3.0]);

        let mut v = validator(|c| {
            c.clap.max_landmarks = 3;
            c.intake.keep = KeepOrder::MostConfident;
        });
        v.validate(&frame(MS, &many), MS, &mut out).unwrap();
        let xs: Vec<f64> = out.landmarks().iter().map(|l| l.x).collect();
        assert_eq!(
            xs,
            vec![8.0, 9.0, 10.0],
            "the three most confident, closest first"
        );
    }

    #[test]
    fn stamps_going_backwards_or_repeating_are_rejected() {
        let mut v = validator(|_| {});
        let mut out = LandmarkFrame::default();
        v.validate(&frame(100 * MS, &two()), 1_000 * MS, &mut out)
            .unwrap();
        assert_eq!(
            v.validate(&frame(99 * MS, &two()), 1_010 * MS, &mut out),
            Err(Reason::TimestampBackwards)
        );
        assert_eq!(
            v.validate(&frame(100 * MS, &two()), 1_010 * MS, &mut out),
            Err(Reason::TimestampDuplicate)
        );
        assert!(
            v.validate(&frame(125 * MS, &two()), 1_025 * MS, &mut out)
                .is_ok()
        );
    }

    #[test]
    fn stamps_from_the_future_are_rejected() {
        let mut v = validator(|c| c.intake.max_future_s = 0.05);
        let mut out = LandmarkFrame::default();
        v.validate(&frame(100 * MS, &two()), 1_000 * MS, &mut out)
            .unwrap();
        // 25 ms of host time, 100 ms of stamp: 75 ms ahead > 50 ms
        assert_eq!(
            v.validate(&frame(200 * MS, &two()), 1_025 * MS, &mut out),
            Err(Reason::TimestampFuture)
        );
        // 40 ms ahead: within the tolerance (a late previous frame)
        assert!(
            v.validate(&frame(165 * MS, &two()), 1_025 * MS, &mut out)
                .is_ok()
        );
        // a pause of the camera is not the future
        assert!(
            v.validate(&frame(5_165 * MS, &two()), 6_025 * MS, &mut out)
                .is_ok()
        );
    }

    #[test]
    fn a_restarted_source_is_resynced_after_enough_rejections() {
        let mut v = validator(|c| c.intake.resync_after = 3);
        let mut out = LandmarkFrame::default();
        v.validate(&frame(10_000 * MS, &two()), 1_000 * MS, &mut out)
            .unwrap();
        // the source restarts its clock at 0
        for k in 0..3 {
            assert_eq!(
                v.validate(&frame(k * 25 * MS, &two()), (1_025 + k * 25) * MS, &mut out),
                Err(Reason::TimestampBackwards)
            );
        }
        let a = v
            .validate(&frame(75 * MS, &two()), 1_100 * MS, &mut out)
            .unwrap();
        assert_eq!(a.dropped[Reason::SourceRestarted.code()], 1);
        assert!(
            v.validate(&frame(100 * MS, &two()), 1_125 * MS, &mut out)
                .is_ok()
        );
        assert_eq!(out.header.stamp_ns, 100 * MS);
    }

    #[test]
    fn an_empty_frame_is_valid() {
        let mut v = validator(|_| {});
        let mut out = frame(0, &two());
        let a = v.validate(&frame(MS, &[]), MS, &mut out).unwrap();
        assert_eq!(a, Accepted::default());
        assert_eq!(out.count, 0);
    }
}

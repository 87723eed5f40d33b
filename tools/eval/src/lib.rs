//! The evaluator: scores poses against ground truth with the paper's measures.
//!
//! Truth is interpolated at each pose time (linearly in position, along the
//! shortest arc in heading) but never across a *truth jump* (a kidnap: two
//! consecutive truth samples implying more than [`JUMP_SPEED`] or
//! [`JUMP_TURN_RATE`]); poses that fall into such a gap, or outside the truth
//! time span, or are marked `not_localized`, are not scored.
#![warn(missing_docs)]

use claploc_geometry::{Pose, angle_diff};
use scenario::{PoseRow, TimedPose};
use serde::Serialize;

/// Position error beyond which a pose counts as diverged, m (the paper's definition).
pub const DIVERGED_POS_M: f64 = 0.5;
/// Heading error beyond which a pose counts as diverged, rad.
pub const DIVERGED_HEADING_RAD: f64 = 0.15;
/// Consecutive poses implying more than this speed are a velocity jump, m/s.
pub const JUMP_SPEED: f64 = 16.0;
/// Consecutive poses implying more than this turn rate are a velocity jump, rad/s.
pub const JUMP_TURN_RATE: f64 = 4.0;
/// After a kidnap, the error must stay under the divergence thresholds this
/// long for the localizer to count as recovered, s.
pub const RECOVERY_HOLD_S: f64 = 1.0;
/// Gaps between consecutive poses longer than this do not count as covered, s.
pub const COVERAGE_GAP_S: f64 = 0.1;
/// Slack on [`COVERAGE_GAP_S`] for the rounding of times, s: poses at
/// exactly 10 Hz (`k * 0.1`, or times read from text) lie 0.1 s apart only
/// up to a few ulps, often just above it.
pub const COVERAGE_TOLERANCE_S: f64 = 1e-6;

/// The scores of one run. Field names are the stable `--json` keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Rows in the poses file.
    pub poses: usize,
    /// Rows scored (localized, with truth).
    pub scored: usize,
    /// Rows per second of the poses' time span.
    pub output_hz: f64,
    /// Share of the truth time span covered by localized poses (no gap over 0.1 s).
    pub coverage: f64,
    /// Mean absolute position error, m.
    pub pos_mae_m: f64,
    /// Standard deviation of the position error, m.
    pub pos_std_m: f64,
    /// Mean absolute heading error, degrees.
    pub heading_mae_deg: f64,
    /// Standard deviation of the absolute heading error, degrees.
    pub heading_std_deg: f64,
    /// 95th percentile of the position error, m.
    pub pos_p95_m: f64,
    /// Largest position error, m.
    pub pos_max_m: f64,
    /// Share of scored poses off by more than 0.5 m or 0.15 rad, percent.
    pub divergence_pct: f64,
    /// Consecutive pose pairs implying > 16 m/s or > 4 rad/s.
    pub jumps_any: usize,
    /// Consecutive pose pairs implying > 16 m/s and > 4 rad/s.
    pub jumps_both: usize,
    /// Truth jumps (kidnaps) found in the truth.
    pub kidnaps: usize,
    /// Longest time from a kidnap until the error stays under the divergence
    /// thresholds for 1 s; `null` without kidnaps or when never recovered.
    pub recovery_s: Option<f64>,
    /// False when some kidnap was never recovered from.
    pub recovered: bool,
}

/// Truth split into continuous segments, for interpolation.
pub struct Truth<'a> {
    samples: &'a [TimedPose],
    /// Index of the first sample of each segment.
    starts: Vec<usize>,
}

impl<'a> Truth<'a> {
    /// Splits truth samples (time-ordered) at jumps.
    pub fn new(samples: &'a [TimedPose]) -> Self {
        let mut starts = vec![0];
        for i in 1..samples.len() {
            if is_jump(&samples[i - 1], &samples[i]) {
                starts.push(i);
            }
        }
        if samples.is_empty() {
            starts.clear();
        }
        Self { samples, starts }
    }

    /// Times at which a kidnap put the robot down (first sample after a jump).
    pub fn kidnap_times(&self) -> impl Iterator<Item = f64> + '_ {
        self.starts.iter().skip(1).map(|&i| self.samples[i].t)
    }

    /// The true pose at `t`, `None` outside the truth or inside a jump gap.
    pub fn at(&self, t: f64) -> Option<Pose> {
        let s = self.samples;
        if s.is_empty() || t < s[0].t || t > s[s.len() - 1].t {
            return None;
        }
        // first sample with time > t
        let hi = s.partition_point(|p| p.t <= t);
        if hi == 0 {
            return None;
        }
        let lo = hi - 1;
        if hi == s.len() || s[lo].t == t {
            return Some(s[lo].pose);
        }
        // interpolation between lo and hi must not cross a segment start
        if self.starts.binary_search(&hi).is_ok() {
            return None;
        }
        let (a, b) = (&s[lo], &s[hi]);
        let u = (t - a.t) / (b.t - a.t);
        Some(Pose::new(
            a.pose.x + u * (b.pose.x - a.pose.x),
            a.pose.y + u * (b.pose.y - a.pose.y),
            a.pose.theta + u * angle_diff(b.pose.theta, a.pose.theta),
        ))
    }
}

fn is_jump(a: &TimedPose, b: &TimedPose) -> bool {
    let dt = b.t - a.t;
    let d = a.pose.distance(&b.pose);
    let h = a.pose.heading_error(&b.pose);
    if dt <= 0.0 {
        return d > 1e-9 || h > 1e-9;
    }
    d / dt > JUMP_SPEED || h / dt > JUMP_TURN_RATE
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * (sorted.len() - 1) as f64).round() as usize;
    sorted[rank.min(sorted.len() - 1)]
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// Scores `poses` against `truth`.
pub fn evaluate(truth: &[TimedPose], poses: &[PoseRow]) -> Metrics {
    let tr = Truth::new(truth);
    let mut pos_err = Vec::with_capacity(poses.len());
    let mut head_err = Vec::with_capacity(poses.len());
    // (time, diverged) of scored rows, for recovery
    let mut scored_rows: Vec<(f64, bool)> = Vec::with_capacity(poses.len());
    let mut diverged = 0usize;
    for row in poses.iter().filter(|r| r.localized) {
        let Some(t) = tr.at(row.t) else { continue };
        let ep = row.pose.distance(&t);
        let eh = row.pose.heading_error(&t);
        let d = ep > DIVERGED_POS_M || eh > DIVERGED_HEADING_RAD;
        diverged += d as usize;
        pos_err.push(ep);
        head_err.push(eh.to_degrees());
        scored_rows.push((row.t, d));
    }
    let (pos_mae, pos_std) = mean_std(&pos_err);
    let (h_mae, h_std) = mean_std(&head_err);
    let mut sorted = pos_err.clone();
    sorted.sort_by(f64::total_cmp);

    let mut jumps_any = 0;
    let mut jumps_both = 0;
    let localized: Vec<&PoseRow> = poses.iter().filter(|r| r.localized).collect();
    for w in localized.windows(2) {
        let dt = w[1].t - w[0].t;
        let d = w[0].pose.distance(&w[1].pose);
        let h = w[0].pose.heading_error(&w[1].pose);
        let (fast, turn) = if dt > 0.0 {
            (d / dt > JUMP_SPEED, h / dt > JUMP_TURN_RATE)
        } else {
            (d > 1e-9, h > 1e-9)
        };
        jumps_any += (fast || turn) as usize;
        jumps_both += (fast && turn) as usize;
    }

    let coverage = if truth.len() >= 2 {
        let (t0, t1) = (truth[0].t, truth[truth.len() - 1].t);
        let mut covered = 0.0;
        for w in localized.windows(2) {
            if w[1].t - w[0].t <= COVERAGE_GAP_S + COVERAGE_TOLERANCE_S {
                let a = w[0].t.max(t0);
                let b = w[1].t.min(t1);
                if b > a {
                    covered += b - a;
                }
            }
        }
        if t1 > t0 {
            (covered / (t1 - t0)).min(1.0)
        } else {
            0.0
        }
    } else {
        0.0
    };

    let output_hz = match (poses.first(), poses.last()) {
        (Some(a), Some(b)) if b.t > a.t => (poses.len() - 1) as f64 / (b.t - a.t),
        _ => 0.0,
    };

    let kidnaps: Vec<f64> = tr.kidnap_times().collect();
    let mut recovery: Option<f64> = None;
    let mut recovered = true;
    for &tk in &kidnaps {
        match recovery_after(&scored_rows, tk) {
            Some(r) => recovery = Some(recovery.map_or(r, |x: f64| x.max(r))),
            None => recovered = false,
        }
    }
    if !recovered {
        recovery = None;
    }

    Metrics {
        poses: poses.len(),
        scored: pos_err.len(),
        output_hz,
        coverage,
        pos_mae_m: pos_mae,
        pos_std_m: pos_std,
        heading_mae_deg: h_mae,
        heading_std_deg: h_std,
        pos_p95_m: percentile(&sorted, 0.95),
        pos_max_m: sorted.last().copied().unwrap_or(f64::NAN),
        divergence_pct: if pos_err.is_empty() {
            f64::NAN
        } else {
            100.0 * diverged as f64 / pos_err.len() as f64
        },
        jumps_any,
        jumps_both,
        kidnaps: kidnaps.len(),
        recovery_s: recovery,
        recovered,
    }
}

/// Seconds from `tk` until the scored rows stay un-diverged for
/// [`RECOVERY_HOLD_S`] (or to the end of the run when shorter remains).
fn recovery_after(rows: &[(f64, bool)], tk: f64) -> Option<f64> {
    let start = rows.partition_point(|r| r.0 < tk);
    let rows = &rows[start..];
    let mut candidate: Option<f64> = None;
    for &(t, d) in rows {
        if d {
            candidate = None;
        } else {
            let c = *candidate.get_or_insert(t);
            if t - c >= RECOVERY_HOLD_S {
                return Some(c - tk);
            }
        }
    }
    // good until the end of the run counts, if the run went on at all
    candidate.map(|c| c - tk)
}

impl Metrics {
    /// A human-readable table.
    pub fn table(&self) -> String {
        let f = |x: f64, p: usize| {
            if x.is_finite() {
                format!("{x:.p$}")
            } else {
                "-".to_string()
            }
        };
        let mut s = String::new();
        let rows = [
            (
                "poses (scored)",
                format!("{} ({})", self.poses, self.scored),
            ),
            ("output rate", format!("{} Hz", f(self.output_hz, 1))),
            ("coverage", format!("{} %", f(100.0 * self.coverage, 1))),
            (
                "position MAE +- std",
                format!("{} +- {} m", f(self.pos_mae_m, 3), f(self.pos_std_m, 3)),
            ),
            (
                "heading MAE +- std",
                format!(
                    "{} +- {} deg",
                    f(self.heading_mae_deg, 2),
                    f(self.heading_std_deg, 2)
                ),
            ),
            (
                "position p95 / max",
                format!("{} / {} m", f(self.pos_p95_m, 3), f(self.pos_max_m, 3)),
            ),
            (
                "divergence (>0.5 m or >0.15 rad)",
                format!("{} %", f(self.divergence_pct, 2)),
            ),
            (
                "velocity jumps (any / both)",
                format!("{} / {}", self.jumps_any, self.jumps_both),
            ),
            (
                "kidnaps, recovery",
                match (self.kidnaps, self.recovery_s) {
                    (0, _) => "0".to_string(),
                    (k, Some(r)) => format!("{k}, {r:.2} s"),
                    (k, None) => format!("{k}, not recovered"),
                },
            ),
        ];
        for (k, v) in rows {
            s.push_str(&format!("{k:<34} {v}\n"));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth_line(n: usize, dt: f64, speed: f64) -> Vec<TimedPose> {
        (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                TimedPose {
                    t,
                    pose: Pose::new(speed * t, 0.0, 0.0),
                }
            })
            .collect()
    }

    fn rows_from(truth: &[TimedPose]) -> Vec<PoseRow> {
        truth
            .iter()
            .map(|p| PoseRow {
                t: p.t,
                pose: p.pose,
                localized: true,
            })
            .collect()
    }

    #[test]
    fn perfect_poses_score_zero() {
        let truth = truth_line(1001, 0.01, 0.3);
        // poses between truth samples: interpolation must be exact on a line
        let poses: Vec<PoseRow> = (0..1000)
            .map(|i| {
                let t = i as f64 * 0.01 + 0.005;
                PoseRow {
                    t,
                    pose: Pose::new(0.3 * t, 0.0, 0.0),
                    localized: true,
                }
            })
            .collect();
        let m = evaluate(&truth, &poses);
        assert!(m.pos_mae_m < 1e-12 && m.pos_max_m < 1e-12);
        assert_eq!(m.heading_mae_deg, 0.0);
        assert_eq!(m.divergence_pct, 0.0);
        assert_eq!((m.jumps_any, m.jumps_both, m.kidnaps), (0, 0, 0));
        assert!((m.output_hz - 100.0).abs() < 1e-6);
        assert!(m.coverage > 0.98, "{}", m.coverage);
        assert_eq!(m.recovery_s, None);
        assert!(m.recovered);
    }

    #[test]
    fn one_teleport_is_one_jump() {
        let truth = truth_line(501, 0.01, 0.3);
        let mut poses = rows_from(&truth);
        for p in poses.iter_mut().skip(250) {
            p.pose.x += 1.0;
        }
        let m = evaluate(&truth, &poses);
        assert_eq!(m.jumps_any, 1);
        assert_eq!(m.jumps_both, 0);
        assert!((m.divergence_pct - 100.0 * 251.0 / 501.0).abs() < 1e-9);
    }

    #[test]
    fn heading_wraps_along_the_shortest_arc() {
        let truth = vec![
            TimedPose {
                t: 0.0,
                pose: Pose::new(0.0, 0.0, 3.1),
            },
            TimedPose {
                t: 1.0,
                pose: Pose::new(0.0, 0.0, -3.1),
            },
        ];
        let tr = Truth::new(&truth);
        let mid = tr.at(0.5).unwrap();
        assert!(
            angle_diff(mid.theta, std::f64::consts::PI).abs() < 1e-9,
            "{}",
            mid.theta
        );
    }

    #[test]
    fn kidnap_is_not_interpolated_and_recovery_is_measured() {
        // walk along x, at t = 5 s the robot is put down 3 m away
        let mut truth = Vec::new();
        for i in 0..=1000 {
            let t = i as f64 * 0.01;
            let y = if t >= 5.0 { 3.0 } else { 0.0 };
            truth.push(TimedPose {
                t,
                pose: Pose::new(0.1 * t, y, 0.0),
            });
        }
        let tr = Truth::new(&truth);
        assert_eq!(tr.kidnap_times().collect::<Vec<_>>(), vec![5.0]);
        assert!(tr.at(4.995).is_none(), "interpolated across the kidnap");
        // localizer lags: believes the old place until 6.5 s, then is right
        let poses: Vec<PoseRow> = truth
            .iter()
            .map(|p| {
                let mut q = p.pose;
                if p.t >= 5.0 && p.t < 6.5 {
                    q.y = 0.0;
                }
                PoseRow {
                    t: p.t,
                    pose: q,
                    localized: true,
                }
            })
            .collect();
        let m = evaluate(&truth, &poses);
        assert_eq!(m.kidnaps, 1);
        let r = m.recovery_s.unwrap();
        assert!((r - 1.5).abs() < 0.011, "{r}");
        assert!(m.recovered);

        // never recovering
        let stuck: Vec<PoseRow> = truth
            .iter()
            .map(|p| PoseRow {
                t: p.t,
                pose: Pose::new(0.1 * p.t, 0.0, 0.0),
                localized: true,
            })
            .collect();
        let m = evaluate(&truth, &stuck);
        assert!(!m.recovered && m.recovery_s.is_none());
    }

    #[test]
    fn poses_at_exactly_ten_hz_cover_the_whole_run() {
        // k * 0.1 (as computed) and k / 10 (as read from "0.3"): spacings a
        // few ulps either side of 0.1
        for times in [
            (0..=600).map(|k| k as f64 * 0.1).collect::<Vec<_>>(),
            (0..=600).map(|k| k as f64 / 10.0).collect(),
        ] {
            let truth: Vec<TimedPose> = times
                .iter()
                .map(|&t| TimedPose {
                    t,
                    pose: Pose::new(0.3 * t, 0.0, 0.0),
                })
                .collect();
            let m = evaluate(&truth, &rows_from(&truth));
            assert!((m.coverage - 1.0).abs() < 1e-9, "coverage {}", m.coverage);
        }
        // a gap of 0.2 s still is one
        let truth = truth_line(101, 0.1, 0.3);
        let mut poses = rows_from(&truth);
        poses.remove(50);
        let m = evaluate(&truth, &poses);
        assert!((m.coverage - 0.98).abs() < 1e-9, "coverage {}", m.coverage);
    }

    #[test]
    fn unlocalized_rows_are_not_scored() {
        let truth = truth_line(101, 0.01, 0.3);
        let mut poses = rows_from(&truth);
        for p in poses.iter_mut().take(50) {
            p.localized = false;
            p.pose.x += 10.0;
        }
        let m = evaluate(&truth, &poses);
        assert_eq!(m.scored, 51);
        assert_eq!(m.divergence_pct, 0.0);
        assert!(m.coverage < 0.55);
    }

    #[test]
    fn json_keys_are_stable() {
        let truth = truth_line(11, 0.1, 0.1);
        let m = evaluate(&truth, &rows_from(&truth));
        let v = serde_json::to_value(&m).unwrap();
        for k in [
            "pos_mae_m",
            "pos_std_m",
            "heading_mae_deg",
            "heading_std_deg",
            "pos_p95_m",
            "pos_max_m",
            "divergence_pct",
            "jumps_any",
            "jumps_both",
            "coverage",
            "output_hz",
            "recovery_s",
        ] {
            assert!(v.get(k).is_some(), "missing {k}");
        }
    }
}

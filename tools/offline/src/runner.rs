//! The event loop of an offline run and the poses CSV writer.

use crate::Localizer;
use crate::OdometrySample;
use claploc_geometry::{Pose, angle_diff};
use scenario::{LandmarkRecord, PoseRow, ResetRecord};
use shared_types::stamp::stamp_ns;
use shared_types::{FusedPose, pose_status};
use std::io;

/// What a localizer outputs at an odometry sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseOutput {
    /// Pose, field frame.
    pub pose: Pose,
    /// [`pose_status`] bits.
    pub status: u32,
    /// Support of the last local estimate (hypotheses in the cluster), 0 when none.
    pub local_support: u32,
    /// Support of the last global centroid chosen, 0 when none.
    pub global_support: u32,
    /// Resets so far.
    pub resets: u32,
}

/// One row of the poses CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Time, s.
    pub t: f64,
    /// The localizer's output.
    pub out: PoseOutput,
    /// At an odometry sample, the fused-pose message of a method that
    /// makes one ([`Localizer::fused`](crate::Localizer::fused)).
    pub fused: Option<FusedPose>,
}

impl Row {
    /// The row as the evaluator scores it (pose, time, localized or not).
    pub fn pose_row(&self) -> PoseRow {
        PoseRow {
            t: self.t,
            pose: self.out.pose,
            localized: self.out.status & pose_status::NOT_LOCALIZED == 0,
        }
    }
}

/// The `status` column's word for a status bit set.
pub fn status_name(status: u32) -> &'static str {
    if status & pose_status::NOT_LOCALIZED != 0 {
        "not_localized"
    } else if status & pose_status::FALLEN != 0 {
        "fallen"
    } else if status & pose_status::ODOMETRY_ONLY != 0 {
        "odometry_only"
    } else {
        "localized"
    }
}

pub(crate) fn interpolate(a: &OdometrySample, b: &OdometrySample, t: f64) -> Pose {
    if b.t <= a.t {
        return b.pose;
    }
    let u = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
    Pose::new(
        a.pose.x + u * (b.pose.x - a.pose.x),
        a.pose.y + u * (b.pose.y - a.pose.y),
        a.pose.theta + u * angle_diff(b.pose.theta, a.pose.theta),
    )
}

/// Runs `localizer` over the odometry stream and landmark frames (and tells
/// it when the odometry source sees a fall begin); calls `on_row` once per
/// odometry sample (after every landmark frame up to and including that
/// time), and on the `output_hz` grid in gaps between samples longer than
/// `1 / output_hz` ([`Runner`]), and `progress` with the share done now and
/// then.
pub fn run(
    localizer: &mut dyn Localizer,
    odometry: &[OdometrySample],
    landmarks: &[LandmarkRecord],
    output_hz: f64,
    mut on_row: impl FnMut(&Row) -> io::Result<()>,
    mut progress: impl FnMut(f64),
) -> io::Result<()> {
    let mut runner = Runner::new(landmarks, odometry.len(), output_hz);
    for od in odometry {
        runner.sample(localizer, od, &mut on_row)?;
        runner.progress(&mut progress);
    }
    progress(1.0);
    Ok(())
}

/// [`run`] collecting every row as the evaluator scores it.
pub fn run_rows(
    localizer: &mut dyn Localizer,
    odometry: &[OdometrySample],
    landmarks: &[LandmarkRecord],
    output_hz: f64,
) -> io::Result<Vec<PoseRow>> {
    let mut rows = Vec::with_capacity(odometry.len());
    run(
        localizer,
        odometry,
        landmarks,
        output_hz,
        |r| {
            rows.push(r.pose_row());
            Ok(())
        },
        |_| {},
    )?;
    Ok(rows)
}

/// Times closer than this count as equal when the runner decides whether a
/// gap between odometry samples needs rows of its own, s (well below any
/// output period, above the rounding of times written with a few decimals).
const TICK_TOLERANCE_S: f64 = 1e-6;

/// The event loop of [`run`], one odometry sample at a time, for sources
/// that produce their samples while the localizer runs.
///
/// Every odometry sample gives a row. Where two samples lie more than
/// `1 / output_hz` apart (odometry records slower than `localize.output_hz`,
/// or a gap in them), the rows in between fall on the grid `k / output_hz`:
/// each is the output after the earlier sample, carried forward by the
/// velocity of the last odometry interval before it (held where there is
/// none yet). Only data up to the earlier sample goes into them: the later
/// sample and the landmark frames between the two come after these rows.
/// Streams at or above `output_hz` without gaps get exactly one row per sample.
pub struct Runner<'a> {
    landmarks: &'a [LandmarkRecord],
    next_frame: usize,
    resets: &'a [ResetRecord],
    next_reset: usize,
    prev: Option<OdometrySample>,
    /// The sample before `prev`, for the velocity that carries the in-between rows.
    before_prev: Option<OdometrySample>,
    was_fallen: bool,
    done: usize,
    total: usize,
    output_hz: f64,
}

impl<'a> Runner<'a> {
    /// A run over `landmarks` (in time order) and `total` odometry samples to
    /// come (for the progress share only), with rows at least at `output_hz`
    /// (Hz; not positive or not finite: one row per sample only).
    pub fn new(landmarks: &'a [LandmarkRecord], total: usize, output_hz: f64) -> Self {
        Self {
            landmarks,
            next_frame: 0,
            resets: &[],
            next_reset: 0,
            prev: None,
            before_prev: None,
            was_fallen: false,
            done: 0,
            total,
            output_hz,
        }
    }

    /// The run also gives the localizer the scenario's reset records (in
    /// time order), each before the frames and the odometry sample of its
    /// own stamp and after those before it (the live fusion takes resets
    /// first on every wake-up).
    pub fn with_resets(mut self, resets: &'a [ResetRecord]) -> Self {
        self.resets = resets;
        self
    }

    /// Gives the localizer every reset stamped at or before `stamp` ns.
    fn resets_up_to(&mut self, localizer: &mut dyn Localizer, stamp: u64) {
        while let Some(r) = self
            .resets
            .get(self.next_reset)
            .filter(|r| stamp_ns(r.t) <= stamp)
        {
            let mut request = r.request;
            request.header.stamp_ns = stamp_ns(r.t);
            localizer.reset_request(r.t, &request);
            self.next_reset += 1;
        }
    }

    /// Feeds the next odometry sample, after every landmark frame before it,
    /// and gives its row to `on_row`, after the rows on the output grid in
    /// the gap before it; frames at the sample's own time come after the
    /// sample.
    pub fn sample(
        &mut self,
        localizer: &mut dyn Localizer,
        od: &OdometrySample,
        on_row: &mut impl FnMut(&Row) -> io::Result<()>,
    ) -> io::Result<()> {
        self.fill_gap(localizer, od.t, on_row)?;
        let landmarks = self.landmarks;
        // frames strictly before this sample: odometry interpolated to the
        // frame time. Before and at are decided on the nanosecond stamps the
        // messages carry (a frame 0.3 ns before a sample is at its time), as
        // a lockstep replay of the same records orders them.
        let sample_ns = stamp_ns(od.t);
        while let Some(f) = landmarks
            .get(self.next_frame)
            .filter(|f| stamp_ns(f.t) < sample_ns)
        {
            self.resets_up_to(localizer, stamp_ns(f.t));
            if let Some(prev) = &self.prev {
                localizer.odometry_at_frame(f.t, &interpolate(prev, od, f.t.max(prev.t)));
            }
            // a frame before the first odometry sample has no prior motion: it
            // is still given to the localizer (bootstrapping)
            localizer.landmarks(f.t, &f.observations);
            self.next_frame += 1;
        }
        self.resets_up_to(localizer, sample_ns);
        if od.fallen != self.was_fallen {
            localizer.fall(od.t, od.fallen);
            self.was_fallen = od.fallen;
        }
        localizer.attitude(od.orientation);
        localizer.odometry(od.t, &od.pose);
        while let Some(f) = landmarks
            .get(self.next_frame)
            .filter(|f| stamp_ns(f.t) == sample_ns)
        {
            localizer.landmarks(f.t, &f.observations);
            self.next_frame += 1;
        }
        self.before_prev = self.prev.replace(*od);
        self.done += 1;
        on_row(&Row {
            t: od.t,
            out: localizer.output(),
            fused: localizer.fused(),
        })
    }

    /// The rows on the `output_hz` grid strictly between the last sample and
    /// `next_t`, when those are more than one output period apart.
    fn fill_gap(
        &self,
        localizer: &dyn Localizer,
        next_t: f64,
        on_row: &mut impl FnMut(&Row) -> io::Result<()>,
    ) -> io::Result<()> {
        let hz = self.output_hz;
        let Some(prev) = self.prev.filter(|_| hz > 0.0 && hz.is_finite()) else {
            return Ok(());
        };
        if next_t - prev.t <= 1.0 / hz + TICK_TOLERANCE_S {
            return Ok(());
        }
        let last = localizer.output();
        // the odometry increment per second of the last interval (body frame)
        let velocity = self
            .before_prev
            .filter(|b| prev.t > b.t)
            .map(|b| (b.pose.between(&prev.pose), prev.t - b.t));
        let mut k = ((prev.t + TICK_TOLERANCE_S) * hz).floor() + 1.0;
        loop {
            let t = k / hz;
            if t >= next_t - TICK_TOLERANCE_S {
                return Ok(());
            }
            k += 1.0;
            if t <= prev.t + TICK_TOLERANCE_S {
                continue;
            }
            let mut out = last;
            if let Some((step, dt)) = velocity {
                let u = (t - prev.t) / dt;
                out.pose = last
                    .pose
                    .compose(&Pose::new(u * step.x, u * step.y, u * step.theta));
            }
            on_row(&Row {
                t,
                out,
                fused: None,
            })?;
        }
    }

    /// Calls `progress` with the share done, every 1/200 of the total
    /// (after the first sample and then every `total / 200`).
    pub fn progress(&self, progress: &mut impl FnMut(f64)) {
        let Some(i) = self.done.checked_sub(1) else {
            return;
        };
        if i % (self.total / 200).max(1) == 0 {
            progress(i as f64 / self.total.max(1) as f64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DeadReckoning, PoseWriter};
    use scenario::Observation;

    #[test]
    fn dead_reckoning_follows_odometry_from_the_initial_pose() {
        // odometry frame starts at (5, 5, pi/2); robot walks 1 m forward
        let odo: Vec<OdometrySample> = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.01;
                OdometrySample {
                    t,
                    pose: Pose::new(5.0, 5.0 + t, std::f64::consts::FRAC_PI_2),
                    fallen: false,
                    orientation: crate::odometry::UPRIGHT,
                }
            })
            .collect();
        let rows = dead_reckoning_rows(&odo, 100.0);
        assert_eq!(rows.len(), 101);
        let last = rows.last().unwrap().out.pose;
        assert!(
            (last.x - -2.0).abs() < 1e-9 && (last.y - -2.0).abs() < 1e-9 && last.theta.abs() < 1e-9
        );
        assert_eq!(status_name(rows[0].out.status), "odometry_only");
    }

    #[test]
    fn rows_are_the_text_of_the_format_string() {
        let mut w = PoseWriter::new(Vec::new()).unwrap();
        let mut expected = String::from("t,x,y,theta,status,local_support,global_support,reset\n");
        let mut resets = 0;
        for i in 0..2000u32 {
            // values of every size and sign, exact ties, -0.0
            let v = |k: u32| {
                let s = f64::from(i.wrapping_mul(2_654_435_761).rotate_left(k)) / 7.0e6 - 300.0;
                match (i + k) % 7 {
                    0 => -0.0,
                    1 => f64::from(i) / 128.0,
                    2 => s * 1e9,
                    _ => s,
                }
            };
            let grew = i % 3 == 0;
            resets += u32::from(grew);
            let row = Row {
                t: f64::from(i) * 0.002,
                out: PoseOutput {
                    pose: Pose {
                        x: v(1),
                        y: v(2),
                        theta: v(3),
                    },
                    status: [0, pose_status::NOT_LOCALIZED, pose_status::ODOMETRY_ONLY]
                        [i as usize % 3],
                    local_support: i * 7,
                    global_support: u32::MAX - i,
                    resets,
                },
                fused: None,
            };
            w.write(&row).unwrap();
            let o = &row.out;
            expected.push_str(&format!(
                "{:.4},{:.6},{:.6},{:.6},{},{},{},{}\n",
                row.t,
                o.pose.x,
                o.pose.y,
                o.pose.theta,
                status_name(o.status),
                o.local_support,
                o.global_support,
                u8::from(grew)
            ));
        }
        assert_eq!(String::from_utf8(w.finish().unwrap()).unwrap(), expected);
    }

    struct Recorder(Vec<(char, f64)>);
    impl Localizer for Recorder {
        fn odometry(&mut self, t: f64, _o: &Pose) {
            self.0.push(('o', t));
        }
        fn landmarks(&mut self, t: f64, _o: &[Observation]) {
            self.0.push(('l', t));
        }
        fn fall(&mut self, t: f64, fallen: bool) {
            self.0.push((if fallen { 'f' } else { 'u' }, t));
        }
        fn output(&self) -> PoseOutput {
            PoseOutput::default()
        }
    }

    #[test]
    fn frames_get_odometry_at_their_own_time() {
        let odo: Vec<OdometrySample> = [0.0, 0.01, 0.02]
            .iter()
            .map(|&t| OdometrySample {
                t,
                pose: Pose::IDENTITY,
                fallen: t == 0.01,
                orientation: crate::odometry::UPRIGHT,
            })
            .collect();
        let frames = vec![
            LandmarkRecord {
                t: 0.005,
                observations: vec![],
            },
            LandmarkRecord {
                t: 0.02,
                observations: vec![],
            },
        ];
        let mut r = Recorder(Vec::new());
        run(&mut r, &odo, &frames, 100.0, |_| Ok(()), |_| {}).unwrap();
        assert_eq!(
            r.0,
            vec![
                ('o', 0.0),
                ('o', 0.005),
                ('l', 0.005),
                ('f', 0.01),
                ('o', 0.01),
                ('u', 0.02),
                ('o', 0.02),
                ('l', 0.02)
            ]
        );
    }

    /// Dead-reckoning rows of a straight walk at 0.3 m/s along +x with
    /// odometry samples every `step` s, at `output_hz`.
    fn walk_rows(step: f64, n: usize, output_hz: f64) -> Vec<Row> {
        let odo: Vec<OdometrySample> = (0..n)
            .map(|i| {
                let t = i as f64 * step;
                OdometrySample {
                    t,
                    pose: Pose::new(0.3 * t, 0.0, 0.0),
                    fallen: false,
                    orientation: crate::odometry::UPRIGHT,
                }
            })
            .collect();
        dead_reckoning_rows(&odo, output_hz)
    }

    /// The rows of dead reckoning from (-3, -2, 0) over `odo`, no frames.
    fn dead_reckoning_rows(odo: &[OdometrySample], output_hz: f64) -> Vec<Row> {
        let mut dr = DeadReckoning::new(Some(Pose::new(-3.0, -2.0, 0.0)));
        let mut rows = Vec::new();
        run(
            &mut dr,
            odo,
            &[],
            output_hz,
            |r| {
                rows.push(*r);
                Ok(())
            },
            |_| {},
        )
        .unwrap();
        rows
    }

    #[test]
    fn ten_hz_odometry_gives_rows_at_the_output_rate() {
        // 10 Hz records over 10 s: rows every 0.01 s, on the grid k / 100
        let rows = walk_rows(0.1, 101, 100.0);
        assert_eq!(rows.len(), 1001);
        for (k, r) in rows.iter().enumerate() {
            assert!((r.t - k as f64 / 100.0).abs() < 1e-9, "row {k} at {}", r.t);
            // the walk has constant velocity: carrying the last pose forward
            // by the last interval's velocity is exact; before the second
            // sample there is no velocity yet and the first pose holds
            let x = -3.0 + 0.3 * if k < 10 { 0.0 } else { r.t };
            let p = r.out.pose;
            assert!(
                (p.x - x).abs() < 1e-9 && (p.y + 2.0).abs() < 1e-12 && p.theta == 0.0,
                "row {k}: {p:?}"
            );
        }
        // 250 Hz output: 25 rows per odometry interval
        let rows = walk_rows(0.1, 11, 250.0);
        assert_eq!(rows.len(), 251);
        assert!(rows.windows(2).all(|w| w[1].t - w[0].t < 0.004 + 1e-9));
    }

    #[test]
    fn streams_at_the_output_rate_or_faster_keep_one_row_per_sample() {
        for (step, n) in [(0.01, 1001), (0.002, 5001), (0.005, 2001)] {
            let rows = walk_rows(step, n, 100.0);
            assert_eq!(rows.len(), n, "step {step}");
            for (i, r) in rows.iter().enumerate() {
                assert_eq!(r.t, i as f64 * step);
            }
        }
        // a missing 100 Hz sample: one row fills the gap
        let odo: Vec<OdometrySample> = [0.0, 0.01, 0.03, 0.04]
            .iter()
            .map(|&t| OdometrySample {
                t,
                pose: Pose::IDENTITY,
                fallen: false,
                orientation: crate::odometry::UPRIGHT,
            })
            .collect();
        let mut times = Vec::new();
        let mut dr = DeadReckoning::new(None);
        run(
            &mut dr,
            &odo,
            &[],
            100.0,
            |r| {
                times.push(r.t);
                Ok(())
            },
            |_| {},
        )
        .unwrap();
        assert_eq!(times, vec![0.0, 0.01, 0.02, 0.03, 0.04]);
    }

    /// Outputs x = the number of landmark frames seen so far.
    struct FrameCounter(f64);
    impl Localizer for FrameCounter {
        fn odometry(&mut self, _t: f64, _o: &Pose) {}
        fn landmarks(&mut self, _t: f64, _o: &[Observation]) {
            self.0 += 1.0;
        }
        fn output(&self) -> PoseOutput {
            PoseOutput {
                pose: Pose::new(self.0, 0.0, 0.0),
                ..PoseOutput::default()
            }
        }
    }

    #[test]
    fn rows_between_samples_use_no_later_data() {
        // 10 Hz odometry standing still; a frame at 0.15 and one at 0.2
        let odo: Vec<OdometrySample> = [0.0, 0.1, 0.2, 0.3]
            .iter()
            .map(|&t| OdometrySample {
                t,
                pose: Pose::IDENTITY,
                fallen: false,
                orientation: crate::odometry::UPRIGHT,
            })
            .collect();
        let frame = |t| LandmarkRecord {
            t,
            observations: vec![],
        };
        let mut rows = Vec::new();
        run(
            &mut FrameCounter(0.0),
            &odo,
            &[frame(0.15), frame(0.2)],
            100.0,
            |r| {
                rows.push((r.t, r.out.pose.x));
                Ok(())
            },
            |_| {},
        )
        .unwrap();
        assert_eq!(rows.len(), 31);
        for &(t, seen) in &rows {
            // rows up to the sample at 0.2 (exclusive) know no frame: the one
            // at 0.15 reaches the localizer with the sample at 0.2
            let expected = if t < 0.2 - 1e-9 { 0.0 } else { 2.0 };
            assert_eq!(seen, expected, "row at {t}");
        }
    }
}

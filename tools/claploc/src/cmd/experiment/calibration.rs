//! `claploc experiment calibration`: CLAP with and without the camera's
//! online calibration (`[calibration]`, docs/calibration.md) on the
//! simulator's camera errors and on an exact camera, each with the quiet
//! InEKF odometry and with a real humanoid's (`--realistic-odometry`), and
//! the same camera errors seen through a monocular camera on a torso that
//! yaws with the gait (`--camera-projection ground --sway-yaw-deg 1.5`), the
//! learned values against the truth after `--after` s and at the end;
//! writes calibration.md and calibration.json.
//!
//! The estimator learns from CLAP's own refined fixes and their
//! associations in the local node, where it also corrects the detections.
//! The baselines (AMCL, ILM-RANSAC) learn nothing; they run once on the
//! detections as they are and once with the values CLAP had learned after
//! `--after` s given to them as a calibration file ([`Calibrated`]), so
//! both are scored on the same span with what was known at its start.

use super::runner;
use super::{command_line, write_file};
use crate::methods::{self, Method};
use crate::progress;
use claploc_eval::Metrics;
use claploc_offline::{Calibrated, ClapLocalizer, OdometryChoice, config_for};
use claploc_sim::{CameraProjection, SimOptions, TrajectoryKind};
use rt_config::Config;
use scenario::{PoseRow, Scenario};

/// The walks: the paper's three and the tour over the whole field.
const WALKS: [TrajectoryKind; 4] = [
    TrajectoryKind::C,
    TrajectoryKind::X,
    TrajectoryKind::Zigzag,
    TrajectoryKind::Tour,
];

/// Arguments of `claploc experiment calibration`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The report's directory, the config (the calibration is turned on
    /// and off whatever it says) and the worker threads.
    #[command(flatten)]
    run: super::Run,
    /// Simulator seeds, comma separated: every walk with each.
    #[arg(long, value_delimiter = ',', default_values_t = [1u64, 2, 3])]
    seeds: Vec<u64>,
    /// Length of each walk, s.
    #[arg(long, default_value_t = 120.0)]
    duration: f64,
    /// Score (and read the learned values) from this long after the start, s.
    #[arg(long, default_value_t = 30.0)]
    after: f64,
}

/// The camera of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Camera {
    /// `claploc sim --realistic-camera`.
    Realistic,
    /// The same walk with an exact camera (the paper's error bands only).
    Exact,
    /// The realistic camera's errors through a monocular camera (the
    /// torso's roll, pitch and bob left in the ground projection) on a torso
    /// that also yaws with the gait: `--realistic-camera --camera-projection
    /// ground --sway-yaw-deg 1.5`.
    Monocular,
}

/// The monocular set's torso yaw sway, degrees.
const MONOCULAR_SWAY_YAW_DEG: f64 = 1.5;

impl Camera {
    fn name(self) -> &'static str {
        match self {
            Camera::Realistic => "realistic",
            Camera::Exact => "exact",
            Camera::Monocular => "monocular",
        }
    }
}

/// The proprioception of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Legs {
    /// No walking errors: the InEKF's odometry is good to its noise.
    Quiet,
    /// `claploc sim --realistic-odometry`: foot slip, leg and gyro scale
    /// errors, a wandering gyro bias (an odometry that crabs a little).
    Real,
}

impl Legs {
    fn name(self) -> &'static str {
        match self {
            Legs::Quiet => "quiet",
            Legs::Real => "real",
        }
    }
}

/// The baselines run with and without the calibration.
const BASELINES: [Method; 2] = [Method::Amcl, Method::IlmRansac];

/// The report's sets, in its order.
const SETS: [(Camera, Legs); 5] = [
    (Camera::Realistic, Legs::Quiet),
    (Camera::Exact, Legs::Quiet),
    (Camera::Realistic, Legs::Real),
    (Camera::Exact, Legs::Real),
    (Camera::Monocular, Legs::Quiet),
];

#[derive(Debug, Clone, Copy)]
struct Job {
    walk: TrajectoryKind,
    seed: u64,
    camera: Camera,
    legs: Legs,
}

/// The applied calibration: range scale, bearing offset (rad), latency (s),
/// ground-projection tilt (1/m).
type Values = [f64; 4];

struct Outcome {
    job: Job,
    /// The camera's truth: range scale, bearing offset, mean latency, the
    /// tilt a monocular detector leaves (the inverse of its height; 0 for
    /// stereo depth).
    truth: Values,
    off: Metrics,
    on: Metrics,
    /// Learned after `--after` s and at the end.
    early: Values,
    end: Values,
    /// Each of [`BASELINES`] without and with the values learned after
    /// `--after` s.
    baselines: Vec<[Metrics; 2]>,
}

impl Job {
    fn options(&self, duration: f64) -> SimOptions {
        let o = SimOptions {
            seed: self.seed,
            trajectory: self.walk,
            duration: Some(duration),
            ..SimOptions::default()
        }
        .realistic_camera();
        let o = match self.legs {
            Legs::Quiet => o,
            Legs::Real => o.realistic_odometry(),
        };
        match self.camera {
            Camera::Realistic => o,
            Camera::Monocular => SimOptions {
                camera_projection: CameraProjection::Ground,
                sway_yaw: MONOCULAR_SWAY_YAW_DEG.to_radians(),
                ..o
            },
            // the same walk, draws and detector; no camera errors
            Camera::Exact => SimOptions {
                frame_latency: 0.0,
                frame_latency_jitter: 0.0,
                range_scale_error: 0.0,
                bearing_offset: 0.0,
                correlated_noise: 0.0,
                sway_roll: 0.0,
                sway_pitch: 0.0,
                other_robots: 0,
                ..o
            },
        }
    }
}

/// CLAP over the scenario's first `until` s (all of it: infinity) with the
/// calibration on or off: its poses and the applied calibration.
fn run_clap(
    config: &Config,
    s: &Scenario,
    odometry: &[claploc_offline::OdometrySample],
    enabled: bool,
    until: f64,
) -> Result<(Vec<PoseRow>, Values), String> {
    let mut config = config_for(config, &s.header);
    config.calibration.enabled = enabled;
    config.calibration.path.clear();
    let mut clap = ClapLocalizer::new(&config, s.header.initial_pose).map_err(|e| e.to_string())?;
    let odometry = &odometry[..odometry.partition_point(|o| o.t <= until)];
    let landmarks = &s.landmarks[..s.landmarks.partition_point(|l| l.t <= until)];
    let rows = claploc_offline::run_rows(&mut clap, odometry, landmarks, config.localize.output_hz)
        .map_err(|e| e.to_string())?;
    let applied = clap.local_node().calibrator().applied();
    Ok((rows, applied))
}

/// A baseline over the whole scenario, its frames corrected with
/// `calibration` when there is one.
fn run_baseline(
    method: Method,
    config: &Config,
    s: &Scenario,
    odometry: &[claploc_offline::OdometrySample],
    calibration: Option<&Values>,
) -> Result<Vec<PoseRow>, String> {
    let mut config = config_for(config, &s.header);
    config.calibration.path.clear();
    let mut loc = methods::build(method, &config, &s.header)?;
    if let Some(v) = calibration {
        let file = rt_config::CalibrationFile::from_values(v.map(|x| [x, 0.0]));
        loc = Box::new(Calibrated::new(loc, &file, &config.calibration));
    }
    claploc_offline::run_rows(
        loc.as_mut(),
        odometry,
        &s.landmarks,
        config.localize.output_hz,
    )
    .map_err(|e| e.to_string())
}

/// The scores from `from` s on.
fn score_after(s: &Scenario, rows: &[PoseRow], from: f64) -> Metrics {
    let truth: Vec<_> = s.truth.iter().filter(|p| p.t >= from).copied().collect();
    let rows: Vec<_> = rows.iter().filter(|r| r.t >= from).copied().collect();
    claploc_eval::evaluate(&truth, &rows)
}

fn run_job(config: &Config, job: &Job, duration: f64, after: f64) -> Result<Outcome, String> {
    let id = format!(
        "{}-{}-{}-{}",
        job.walk.name(),
        job.camera.name(),
        job.legs.name(),
        job.seed
    );
    let opts = job.options(duration);
    let s = claploc_sim::generate(&opts).map_err(|e| format!("{id}: {e}"))?;
    let (_, odometry) = claploc_offline::odometry_stream(&s, OdometryChoice::Auto, &config.inekf)
        .map_err(|e| format!("{id}: {e}"))?;
    let from = s.truth.first().map_or(0.0, |p| p.t) + after;
    let (off, _) = run_clap(config, &s, &odometry, false, f64::INFINITY)?;
    let (on, end) = run_clap(config, &s, &odometry, true, f64::INFINITY)?;
    let (_, early) = run_clap(config, &s, &odometry, true, from)?;
    let mut baselines = Vec::with_capacity(BASELINES.len());
    for m in BASELINES {
        let off = run_baseline(m, config, &s, &odometry, None).map_err(|e| format!("{id}: {e}"))?;
        let on = run_baseline(m, config, &s, &odometry, Some(&early))
            .map_err(|e| format!("{id}: {e}"))?;
        baselines.push([score_after(&s, &off, from), score_after(&s, &on, from)]);
    }
    Ok(Outcome {
        job: *job,
        truth: [
            1.0 + opts.range_scale_error,
            opts.bearing_offset,
            opts.frame_latency + 0.5 * opts.frame_latency_jitter,
            match opts.camera_projection {
                CameraProjection::Ground => opts.body_height.recip(),
                CameraProjection::Stereo => 0.0,
            },
        ],
        off: score_after(&s, &off, from),
        on: score_after(&s, &on, from),
        early,
        end,
        baselines,
    })
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    if !(a.after.is_finite() && a.after >= 0.0 && a.after < a.duration) {
        return Err(format!(
            "--after {}: must be a time >= 0 s within --duration {}",
            a.after, a.duration
        ));
    }
    if a.seeds.is_empty() {
        return Err("--seeds: give at least one seed".into());
    }
    let config = a.run.config()?;
    let threads = a.run.threads()?;
    a.run.create_out()?;
    let mut jobs = Vec::new();
    for (camera, legs) in SETS {
        for walk in WALKS {
            for &seed in &a.seeds {
                jobs.push(Job {
                    walk,
                    seed,
                    camera,
                    legs,
                });
            }
        }
    }
    let pb = progress::bar("experiment calibration");
    pb.set_length(jobs.len() as u64);
    let outcomes = runner::parallel_map(&jobs, threads, |j| {
        let r = run_job(&config, j, a.duration, a.after);
        pb.inc(1);
        r
    })?;
    pb.finish_and_clear();
    let md = report(&a, &outcomes);
    write_file(&a.run.out.join("calibration.md"), &md)?;
    write_file(
        &a.run.out.join("calibration.json"),
        &serde_json::to_string_pretty(&json(&a, &outcomes)).map_err(|e| e.to_string())?,
    )?;
    print!("{md}");
    Ok(())
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

fn accuracy(m: &Metrics) -> String {
    format!(
        "{:.3} m, {:.2} deg, {:.2} %",
        m.pos_mae_m, m.heading_mae_deg, m.divergence_pct
    )
}

fn values(v: &Values) -> String {
    format!(
        "{:.4}, {:.2} deg, {:.0} ms, {:.2} /m",
        v[0],
        deg(v[1]),
        v[2] * 1e3,
        v[3]
    )
}

fn report(a: &Args, outcomes: &[Outcome]) -> String {
    let mut s = String::new();
    s.push_str("# CLAP with and without the camera's online calibration\n\n");
    s.push_str(&format!(
        "Made by `{}`. Every walk is simulated by `claploc-sim` ({} s, raw IMU and \
         leg kinematics, so the odometry is the InEKF's as in `claploc localize`), \
         once with the simulator's camera errors (`--realistic-camera`: range scale \
         1.03, bearing offset 1 degree, frame latency 40 ms plus 0-10 ms jitter \
         (45 ms on average), correlated detection noise, body sway, three other \
         robots) and once with an exact camera (the same walk with the paper's \
         error bands only); each once with quiet legs and gyro and once with a \
         real humanoid's walking errors (`--realistic-odometry`: foot slip, leg and \
         gyro scale errors, a wandering gyro bias); and the camera errors once \
         more through a monocular camera (`--camera-projection ground`: the \
         torso's roll, pitch and bob left in the ground projection) on a torso \
         that also yaws {} degrees either way with each stride \
         (`--sway-yaw-deg`), quiet legs. CLAP runs with \
         `calibration.enabled` off and on (the rest of the config as given); the \
         scores (position MAE, heading MAE, divergence) count from {} s after the \
         start, and the calibration columns give the applied range scale, bearing \
         offset, latency and ground-projection tilt (1/m: the inverse of the camera \
         height a monocular detector that takes the camera for level assumes, \
         here the body height, 0.75 m; 0 for stereo depth) after those {} s and at \
         the end.\n\n",
        command_line(),
        a.duration,
        MONOCULAR_SWAY_YAW_DEG,
        a.after,
        a.after
    ));
    s.push_str(&format!(
        "The calibration is learned from CLAP's own refined fixes and their \
         associations in the local node, where it also corrects the detections. \
         AMCL and ILM-RANSAC learn nothing: they run on the detections as they \
         are, and with the values CLAP had learned after {} s given to them as a \
         calibration file (the last section).\n\n",
        a.after
    ));
    for (camera, legs) in SETS {
        s.push_str(match (camera, legs) {
            (Camera::Realistic, Legs::Quiet) => "## With the camera errors\n\n",
            (Camera::Exact, Legs::Quiet) => "## With an exact camera\n\n",
            (Camera::Realistic, Legs::Real) => {
                "## With the camera errors and a real humanoid's odometry\n\n"
            }
            (Camera::Exact, Legs::Real) => {
                "## With an exact camera and a real humanoid's odometry\n\n"
            }
            (Camera::Monocular, _) => {
                "## With the camera errors through a monocular camera on a yawing torso\n\n"
            }
        });
        s.push_str(&format!(
            "| walk | seed | off | on | learned after {} s | learned at the end |\n|---|---|---|---|---|---|\n",
            a.after
        ));
        let in_set = |o: &&Outcome| o.job.camera == camera && o.job.legs == legs;
        for o in outcomes.iter().filter(in_set) {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                o.job.walk.name(),
                o.job.seed,
                accuracy(&o.off),
                accuracy(&o.on),
                values(&o.early),
                values(&o.end)
            ));
        }
        let set: Vec<&Outcome> = outcomes.iter().filter(in_set).collect();
        if let Some(first) = set.first() {
            let n = set.len() as f64;
            let mean = |f: &dyn Fn(&Outcome) -> f64| set.iter().map(|o| f(o)).sum::<f64>() / n;
            let worst = |f: &dyn Fn(&Outcome) -> f64| set.iter().map(|o| f(o)).fold(0.0, f64::max);
            s.push_str(&format!(
                "\nTruth: {}. Mean off {:.3} m, {:.2} deg; on {:.3} m, {:.2} deg; \
                 worst on {:.3} m, {:.2} deg, {:.2} % diverged. Largest error of the \
                 values after {} s: range scale {:.2} %, bearing {:.2} deg, latency \
                 {:.0} ms; at the end: {:.2} %, {:.2} deg, {:.0} ms.\n\n",
                values(&first.truth),
                mean(&|o| o.off.pos_mae_m),
                mean(&|o| o.off.heading_mae_deg),
                mean(&|o| o.on.pos_mae_m),
                mean(&|o| o.on.heading_mae_deg),
                worst(&|o| o.on.pos_mae_m),
                worst(&|o| o.on.heading_mae_deg),
                worst(&|o| o.on.divergence_pct),
                a.after,
                worst(&|o| 100.0 * (o.early[0] / o.truth[0] - 1.0).abs()),
                worst(&|o| deg((o.early[1] - o.truth[1]).abs())),
                worst(&|o| 1e3 * (o.early[2] - o.truth[2]).abs()),
                worst(&|o| 100.0 * (o.end[0] / o.truth[0] - 1.0).abs()),
                worst(&|o| deg((o.end[1] - o.truth[1]).abs())),
                worst(&|o| 1e3 * (o.end[2] - o.truth[2]).abs()),
            ));
        }
    }
    s.push_str(&format!(
        "## The baselines with CLAP's calibration\n\nMeans over each set's walks, \
         scored from {} s: the detections as they are, and corrected with the values \
         CLAP had learned by then (range scale, bearing offset and tilt taken out, \
         the frame moved from its exposure to its stamp by the odometry; \
         `claploc localize --method M --config C` does the same where C's \
         `calibration.path` names a calibration file). In brackets the worst walk's \
         divergence.\n\n| camera, legs | method | as they are | with the calibration |\n|---|---|---|---|\n",
        a.after
    ));
    for (camera, legs) in SETS {
        let set: Vec<&Outcome> = outcomes
            .iter()
            .filter(|o| o.job.camera == camera && o.job.legs == legs)
            .collect();
        if set.is_empty() {
            continue;
        }
        let n = set.len() as f64;
        for (k, m) in BASELINES.iter().enumerate() {
            let cell = |j: usize| {
                let mean = |f: &dyn Fn(&Metrics) -> f64| {
                    set.iter().map(|o| f(&o.baselines[k][j])).sum::<f64>() / n
                };
                let worst = set
                    .iter()
                    .map(|o| o.baselines[k][j].divergence_pct)
                    .fold(0.0, f64::max);
                format!(
                    "{:.3} m, {:.2} deg ({:.2} %)",
                    mean(&|x| x.pos_mae_m),
                    mean(&|x| x.heading_mae_deg),
                    worst
                )
            };
            s.push_str(&format!(
                "| {} camera, {} legs | {} | {} | {} |\n",
                camera.name(),
                legs.name(),
                m.name(),
                cell(0),
                cell(1)
            ));
        }
    }
    s.push('\n');
    s
}

fn json(a: &Args, outcomes: &[Outcome]) -> serde_json::Value {
    let metrics = |m: &Metrics| {
        serde_json::json!({
            "pos_mae_m": m.pos_mae_m,
            "heading_mae_deg": m.heading_mae_deg,
            "divergence_pct": m.divergence_pct,
        })
    };
    serde_json::json!({
        "command": command_line(),
        "duration_s": a.duration,
        "after_s": a.after,
        "runs": outcomes.iter().map(|o| serde_json::json!({
            "walk": o.job.walk.name(),
            "seed": o.job.seed,
            "camera": o.job.camera.name(),
            "odometry": o.job.legs.name(),
            "truth": o.truth,
            "off": metrics(&o.off),
            "on": metrics(&o.on),
            "learned_after": o.early,
            "learned_end": o.end,
            "baselines": BASELINES.iter().enumerate().map(|(k, m)| (m.name().to_string(), serde_json::json!({
                "off": metrics(&o.baselines[k][0]),
                "with_calibration": metrics(&o.baselines[k][1]),
            }))).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_camera_is_the_same_walk_without_the_camera_errors() {
        let job = |camera| Job {
            walk: TrajectoryKind::C,
            seed: 2,
            camera,
            legs: Legs::Quiet,
        };
        let real = job(Camera::Realistic).options(30.0);
        let exact = job(Camera::Exact).options(30.0);
        assert!(real.range_scale_error > 0.0 && real.bearing_offset > 0.0);
        assert_eq!(exact.range_scale_error, 0.0);
        assert_eq!(exact.bearing_offset, 0.0);
        assert_eq!(exact.frame_latency, 0.0);
        assert_eq!(exact.other_robots, 0);
        assert_eq!(
            SimOptions {
                frame_latency: real.frame_latency,
                frame_latency_jitter: real.frame_latency_jitter,
                range_scale_error: real.range_scale_error,
                bearing_offset: real.bearing_offset,
                correlated_noise: real.correlated_noise,
                sway_roll: real.sway_roll,
                sway_pitch: real.sway_pitch,
                other_robots: real.other_robots,
                ..exact
            },
            real
        );
    }

    #[test]
    fn real_legs_add_the_walking_errors_and_keep_the_camera() {
        let job = |legs| Job {
            walk: TrajectoryKind::X,
            seed: 1,
            camera: Camera::Exact,
            legs,
        };
        let quiet = job(Legs::Quiet).options(30.0);
        let real = job(Legs::Real).options(30.0);
        assert!(!quiet.walking_errors());
        assert!(real.walking_errors());
        assert_eq!(real.bearing_offset, 0.0);
        assert_eq!(real.range_scale_error, 0.0);
        assert_eq!(
            SimOptions {
                trajectory: quiet.trajectory,
                ..quiet.realistic_odometry()
            },
            real
        );
    }

    #[test]
    fn the_monocular_camera_is_the_realistic_one_through_a_ground_projection() {
        let job = |camera| Job {
            walk: TrajectoryKind::Zigzag,
            seed: 3,
            camera,
            legs: Legs::Quiet,
        };
        let real = job(Camera::Realistic).options(30.0);
        let mono = job(Camera::Monocular).options(30.0);
        assert_eq!(real.camera_projection, CameraProjection::Stereo);
        assert_eq!(
            SimOptions {
                camera_projection: CameraProjection::Ground,
                sway_yaw: 1.5f64.to_radians(),
                ..real
            },
            mono
        );
    }

    #[test]
    fn values_print_in_degrees_and_milliseconds() {
        assert_eq!(
            values(&[1.03, 1f64.to_radians(), 0.045, 1.0 / 0.75]),
            "1.0300, 1.00 deg, 45 ms, 1.33 /m"
        );
    }
}

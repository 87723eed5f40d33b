//! `claploc sim`: write a simulated scenario file (and optionally its picture).

mod options;
#[cfg(test)]
mod tests;
mod values;

use crate::progress;
use claploc_sim::{GyroScale, SimError, SimOptions, Simulator, VisionNoise};
use indicatif::ProgressDrawTarget;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use values::{KidnapArg, NoiseArg, OdomNoiseArg, ProjectionArg, TrajectoryArg, parse_gyro_scale};

fn defaults() -> SimOptions {
    SimOptions::default()
}

fn default_fov_deg() -> f64 {
    (defaults().fov.to_degrees() * 1e9).round() / 1e9
}

fn default_noise_amp() -> f64 {
    match defaults().noise {
        VisionNoise::Uniform { amp } => amp,
        VisionNoise::None | VisionNoise::PaperReal => 0.5,
    }
}

fn default_pan_deg() -> f64 {
    (defaults().head_pan_amplitude.to_degrees() * 1e9).round() / 1e9
}

/// Arguments of `claploc sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file to write (JSON Lines, format v1).
    #[arg(long, short = 'o', visible_alias = "out")]
    output: PathBuf,
    /// Also draw the true trajectory and its detections into this SVG file.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Draw the detections of every N-th camera frame in the SVG.
    #[arg(long, default_value_t = 10)]
    svg_frame_every: usize,
    /// Seed of every random choice (same seed, same options: identical file).
    #[arg(long, default_value_t = defaults().seed)]
    seed: u64,
    /// Field preset.
    #[arg(long, default_value_t = defaults().field, value_parser = ["adult-size", "kid-size", "spl"])]
    field: String,
    /// Route.
    #[arg(long, value_enum, default_value = "box")]
    trajectory: TrajectoryArg,
    /// Laps of the route (ignored with --duration: the route repeats to the end).
    #[arg(long, default_value_t = defaults().laps)]
    laps: u32,
    /// Walking speed, m/s.
    #[arg(long, default_value_t = defaults().speed)]
    speed: f64,
    /// Scenario length, s (default: the laps plus 1 s).
    #[arg(long)]
    duration: Option<f64>,
    /// Radius of the rounded path corners, m: the path passes r (sqrt 2 - 1)
    /// inside a 90 degree corner (0.207 m: the box misses the penalty-area
    /// corners by that); corners turning more than 135 degrees are a stop and a
    /// turn in place.
    #[arg(long, default_value_t = defaults().corner_radius)]
    corner_radius: f64,
    /// Peak yaw rate of turns in place, rad/s.
    #[arg(long, default_value_t = defaults().turn_rate)]
    turn_rate: f64,
    /// Kidnap: when the robot is picked up, s: the truth jumps at this time
    /// (the walk stops in time to stand at least 1 s before; at least 1 s).
    /// Default: half the duration with --duration, else 1 s after the box laps.
    #[arg(long)]
    kidnap_at: Option<f64>,
    /// Kidnap: where the robot is put down.
    #[arg(long, value_enum, default_value = "other-half")]
    kidnap_to: KidnapArg,
    /// Write the reset records the situation implies: the kidnap's put-down
    /// pose as a referee placement (SET_POSE), the game's GameController
    /// resets (own half in INITIAL, the kickoff pose in SET, both sidelines
    /// when the penalty ends, own half after half time).
    #[arg(long)]
    resets: bool,
    /// Make the robot fall at this time, s: it stops, falls forward, lies
    /// seeing nothing, gets up and turns back onto its route.
    #[arg(long)]
    fall_at: Option<f64>,
    /// Heading change while lying, rad (a slip: in the truth, not in IMU or odometry).
    #[arg(long, default_value_t = defaults().fall_heading_change, allow_negative_numbers = true)]
    fall_heading_change: f64,
    /// Time spent lying after a fall, s.
    #[arg(long, default_value_t = defaults().lie_duration)]
    lie_duration: f64,
    /// Camera frame rate, Hz.
    #[arg(long, default_value_t = defaults().vision_hz)]
    vision_hz: f64,
    /// Horizontal field of view, degrees.
    #[arg(long, default_value_t = default_fov_deg())]
    fov_deg: f64,
    /// Farthest detection, m.
    #[arg(long, default_value_t = defaults().max_range)]
    max_range: f64,
    /// Probability that a visible landmark is missed in a frame.
    #[arg(long, default_value_t = defaults().miss_prob)]
    miss_prob: f64,
    /// Real detections kept per frame, closest first (the detector's cap): our
    /// field's landmarks, the neighbouring field's and bystanders compete for
    /// it; --outlier-ratio's false detections are appended after it.
    #[arg(long, default_value_t = defaults().max_landmarks)]
    max_landmarks: usize,
    /// Head pan amplitude, degrees (0: the head looks straight ahead).
    #[arg(long, default_value_t = default_pan_deg())]
    head_pan_deg: f64,
    /// Head pan period, s.
    #[arg(long, default_value_t = defaults().head_pan_period)]
    head_pan_period: f64,
    /// A look-down period (kicking, no landmarks) starts every this many s (0: never).
    #[arg(long, default_value_t = defaults().look_down_every)]
    look_down_every: f64,
    /// Length of each look-down period, s.
    #[arg(long, default_value_t = defaults().look_down_duration)]
    look_down_duration: f64,
    /// Landmark position noise model [default: uniform; with --realistic or
    /// --realistic-camera: paper-real].
    #[arg(long, value_enum)]
    noise: Option<NoiseArg>,
    /// Half width of the uniform noise, m.
    #[arg(long, default_value_t = default_noise_amp())]
    noise_amp: f64,
    /// False detections appended per real detection of our field kept by the
    /// cap (0 to 5; the paper's 20-120 % test: 5 real at 1.0, 5 false added),
    /// at random places in the view, random labels; stochastically rounded
    /// per frame (the mean is exact). Frames then hold up to max-landmarks +
    /// ceil(ratio x max-landmarks) detections (at most 32); a localizer sees
    /// them all only with clap.max_landmarks at least that (16 at 1.2).
    #[arg(long, default_value_t = defaults().outlier_ratio)]
    outlier_ratio: f64,
    /// Add a neighbouring field's landmarks beside ours (+y, one field width plus two borders).
    #[arg(long)]
    neighbour_field: bool,
    /// Persistent false features at random fixed places in the playing area.
    #[arg(long, default_value_t = defaults().bystanders)]
    bystanders: usize,
    /// Leave out the raw IMU and kinematics records (500 Hz).
    #[arg(long)]
    no_raw_imu: bool,
    /// Gyro white noise, rad/s (1 sigma per sample).
    #[arg(long, default_value_t = defaults().gyro_noise)]
    gyro_noise: f64,
    /// Accelerometer white noise, m/s^2 (1 sigma per sample).
    #[arg(long, default_value_t = defaults().accel_noise)]
    accel_noise: f64,
    /// Gyro bias bound per axis, rad/s (constant, uniform in +-bound).
    #[arg(long, default_value_t = defaults().gyro_bias)]
    gyro_bias: f64,
    /// Accelerometer bias bound per axis, m/s^2.
    #[arg(long, default_value_t = defaults().accel_bias)]
    accel_bias: f64,
    /// Foot position noise, m (1 sigma per axis).
    #[arg(long, default_value_t = defaults().kinematics_noise)]
    kinematics_noise: f64,
    /// Odometry error model.
    #[arg(long, value_enum, default_value = "drift")]
    odom_noise: OdomNoiseArg,
    /// Odometry scale error, typical magnitude: each run draws its own from the
    /// seed, magnitude within +-50 % of this, random sign (0.03: 1.5-4.5 % over
    /// or under; the header says which); 0: none [default: 0.03; with
    /// --realistic or --realistic-odometry: 0, the physical effects replace it].
    #[arg(long, allow_negative_numbers = true)]
    odom_scale_error: Option<f64>,
    /// Odometry yaw drift, rad/s [default: 0.002; with --realistic or
    /// --realistic-odometry: 0, the gyro effects replace it].
    #[arg(long, allow_negative_numbers = true)]
    odom_yaw_drift: Option<f64>,
    /// Uniform +-noise added to each odometry increment's x and y, m.
    #[arg(long, default_value_t = defaults().odom_step_noise_xy)]
    odom_step_noise_xy: f64,
    /// Uniform +-noise added to each odometry increment's heading, rad.
    #[arg(long, default_value_t = defaults().odom_step_noise_theta)]
    odom_step_noise_theta: f64,
    /// Odometry record rate, Hz (a divisor of 500).
    #[arg(long, default_value_t = defaults().odometry_hz)]
    odometry_hz: u32,
    /// Truth record rate, Hz (a divisor of 500).
    #[arg(long, default_value_t = defaults().truth_hz)]
    truth_hz: u32,
    /// Height of the body (IMU) origin above the ground, m.
    #[arg(long, default_value_t = defaults().body_height)]
    body_height: f64,
    /// Vertical bob of the body while walking, m.
    #[arg(long, default_value_t = defaults().bob_amplitude)]
    bob_amplitude: f64,
    /// Duration of one step, s (20 % of it double support).
    #[arg(long, default_value_t = defaults().step_period)]
    step_period: f64,
    /// Config file (TOML) whose `[vision]` error bands `--noise paper-real`
    /// uses; the built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Exact data: no sensor noise, bias, drift or misses (overrides the
    /// noise options above); false detections asked for with
    /// `--outlier-ratio`, `--neighbour-field` or `--bystanders` stay.
    #[arg(long)]
    noiseless: bool,
    /// Leave the initial pose out of the header (the localizer must bootstrap).
    #[arg(long)]
    no_initial_pose: bool,

    // ---- the effects of a real robot (docs/simulator-effects.md) ----
    /// Every effect below at its published or estimated magnitude
    /// (docs/simulator-effects.md); options given explicitly override it.
    #[arg(
        long,
        help_heading = "Real-robot effects",
        conflicts_with = "noiseless"
    )]
    realistic: bool,
    /// Only the proprioception effects of --realistic (slip, leg scale, gyro).
    #[arg(
        long,
        help_heading = "Real-robot effects",
        conflicts_with = "noiseless"
    )]
    realistic_odometry: bool,
    /// Only the camera effects of --realistic (latency, range scale, yaw
    /// offset, correlated noise, sway, other robots, paper-real noise).
    #[arg(
        long,
        help_heading = "Real-robot effects",
        conflicts_with = "noiseless"
    )]
    realistic_camera: bool,
    /// Random stance-foot slip on turf, m, 1 sigma per horizontal axis per
    /// stance: d(t) = d_land + rho (1 - cos(pi u)) / 2, u the share of the
    /// stance, rho ~ N(0, s^2) per axis. The foot slides in the world; the
    /// truth and the IMU are unchanged, the kinematics report the sliding foot
    /// in contact [default: 0; --realistic: 0.01, about 1 cm per step,
    /// engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    slip_random: Option<f64>,
    /// Systematic backward slide of each stance foot as a share f of the
    /// body's travel while it is on the ground: v_foot = -f v_body, so leg
    /// odometry reads (1 + f) times the distance [default: 0; --realistic:
    /// 0.03, engineering estimate].
    #[arg(
        long,
        help_heading = "Real-robot effects",
        allow_negative_numbers = true
    )]
    slip_backward: Option<f64>,
    /// Leg kinematics scale error e: reported foot positions are (1 + e) times
    /// the true ones (link lengths, joint offsets) [default: 0; --realistic:
    /// 0.02, engineering estimate].
    #[arg(
        long,
        help_heading = "Real-robot effects",
        allow_negative_numbers = true
    )]
    kinematics_scale_error: Option<f64>,
    /// Gyro scale factor error: gyro_i = (1 + s_i) w_i + ...; one value S (each
    /// axis draws its own from the seed: magnitude within +-50 % of S, random
    /// sign) or SX,SY,SZ exactly [default: 0; --realistic: 0.01, the order of
    /// a MEMS gyro's sensitivity tolerance (e.g. BMI088); engineering estimate].
    #[arg(long, help_heading = "Real-robot effects", value_parser = parse_gyro_scale, allow_negative_numbers = true)]
    gyro_scale_error: Option<GyroScale>,
    /// Gyro bias random walk, deg/s/sqrt(h): b <- b + q sqrt(dt) xi per axis
    /// and tick [default: 0; --realistic: 0.3, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    gyro_bias_walk: Option<f64>,
    /// Multiplier of the bias walk's q after impacts (foot strikes, falls) and
    /// while the IMU warms up [default: 1; --realistic: 5, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    gyro_bias_walk_boost: Option<f64>,
    /// How long the boost lasts after each impact, s (a fall: from tipping
    /// over to this long after the ground hit) [default: 0.1, engineering
    /// estimate: an impact's transient].
    #[arg(long, help_heading = "Real-robot effects")]
    gyro_bias_walk_boost_time: Option<f64>,
    /// The IMU warms up for this long from the start, s, with the boosted bias
    /// walk [default: 0; --realistic: 60, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    imu_warmup: Option<f64>,
    /// Fixed camera frame latency, s: a frame's detections are those of its
    /// exposure, its stamp this much later [default: 0; --realistic: 0.04,
    /// engineering estimate for stereo depth plus a YOLO detector].
    #[arg(long, help_heading = "Real-robot effects")]
    frame_latency: Option<f64>,
    /// Frame latency jitter, s: uniform extra delay in [0, J] per frame,
    /// shorter than the frame period [default: 0; --realistic: 0.01,
    /// engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    frame_latency_jitter: Option<f64>,
    /// Range scale error k: detections (1 + k) times as far [default: 0;
    /// --realistic: 0.03, about the depth accuracy StereoLabs states for the
    /// ZED 2i (not re-checked: engineering estimate)].
    #[arg(
        long,
        help_heading = "Real-robot effects",
        allow_negative_numbers = true
    )]
    range_scale_error: Option<f64>,
    /// Camera yaw calibration error, degrees: detections rotated by this
    /// about the camera, positive to the left [default: 0; --realistic: 1,
    /// engineering estimate].
    #[arg(
        long,
        help_heading = "Real-robot effects",
        allow_negative_numbers = true
    )]
    bearing_offset_deg: Option<f64>,
    /// Correlated detection noise, 1 sigma per axis as a share of the range: a
    /// Gauss-Markov process per feature, n <- a n + s sqrt(1 - a^2) xi with
    /// a = exp(-dt / tau) [default: 0; --realistic: 0.02, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    correlated_noise: Option<f64>,
    /// Time constant tau of the correlated noise, s [default: 0.3, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    correlated_noise_tau: Option<f64>,
    /// Torso roll sway while walking, degrees (toward the stance foot, one
    /// cycle per two steps; in the truth's attitude, the IMU and the camera)
    /// [default: 0; --realistic: 2, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    sway_roll_deg: Option<f64>,
    /// Torso pitch sway while walking, degrees (one cycle per step)
    /// [default: 0; --realistic: 1, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    sway_pitch_deg: Option<f64>,
    /// Torso yaw sway while walking, degrees (one cycle per two steps, its
    /// rate in step with the roll; the truth's heading swings with it)
    /// [default: 0, also with --realistic; engineering estimate: 1-2].
    #[arg(long, help_heading = "Real-robot effects")]
    sway_yaw_deg: Option<f64>,
    /// Omnidirectional walking: the torso faces A degrees times sin(2 pi t /
    /// --walk-yaw-period) off the direction of walking (sidesteps and
    /// diagonal walking, as a player facing the ball), faded in and out over
    /// the first and last 1.5 m of each walk [default: 0, also with
    /// --realistic; at most 90].
    #[arg(long, help_heading = "Real-robot effects")]
    walk_yaw_deg: Option<f64>,
    /// Period of --walk-yaw-deg, s [default: 20].
    #[arg(long, help_heading = "Real-robot effects")]
    walk_yaw_period: Option<f64>,
    /// How detections are put on the ground (what sway and bob do to them)
    /// [default: stereo, as the paper's ZED 2i depth].
    #[arg(long, help_heading = "Real-robot effects", value_enum)]
    camera_projection: Option<ProjectionArg>,
    /// Other robots walking on the field (0.25 m radius, 0.2 m/s beats between
    /// random points): they hide what is behind them, their feet give false X
    /// or T detections [default: 0; --realistic: 3, engineering choice: the
    /// other players of a small-sided game].
    #[arg(long, help_heading = "Real-robot effects")]
    other_robots: Option<usize>,
    /// Probability that a visible robot's feet give a false detection in a
    /// frame [default: 0.3, engineering estimate].
    #[arg(long, help_heading = "Real-robot effects")]
    robot_false_detection: Option<f64>,
}

/// The command-line flag of a [`SimOptions`] field, for error messages.
fn flag(option: &str) -> String {
    match option {
        "fov" => "--fov-deg".into(),
        "bearing_offset" => "--bearing-offset-deg (in rad)".into(),
        "sway_roll" => "--sway-roll-deg (in rad)".into(),
        "sway_pitch" => "--sway-pitch-deg (in rad)".into(),
        "sway_yaw" => "--sway-yaw-deg (in rad)".into(),
        "walk_yaw" => "--walk-yaw-deg (in rad)".into(),
        "gyro_bias_walk" => "--gyro-bias-walk (in rad/s/sqrt(s))".into(),
        "head_pan_amplitude" => "--head-pan-deg".into(),
        "kidnap_target" => "--kidnap-to".into(),
        other => format!("--{}", other.replace('_', "-")),
    }
}

fn option_error(e: SimError) -> String {
    format!("invalid {}: {}", flag(&e.option), e.message)
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let mut opts = a.options();
    if let Some(path) = &a.config {
        opts.vision = rt_config::Config::load(path)
            .map_err(|e| e.to_string())?
            .vision;
    }
    let sim = Simulator::new(opts).map_err(option_error)?;
    let duration = sim.duration();
    let out = &a.output;
    let file =
        std::fs::File::create(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    write_with_progress(sim, BufWriter::with_capacity(1 << 20, file))
        .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    println!("wrote {} ({duration} s)", out.display());
    if let Some(svg_path) = &a.svg {
        // read back through the strict reader: the picture shows what the file says
        let s = scenario::Scenario::load(out).map_err(|e| e.to_string())?;
        let title = format!(
            "{}: truth and detections (every {}th frame)",
            out.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            a.svg_frame_every
        );
        let svg = claploc_plot::trajectory_with_detections(&s, &title, a.svg_frame_every)
            .map_err(|e| e.to_string())?;
        claploc_plot::write_svg(svg_path, &svg).map_err(|e| e.to_string())?;
        println!("drew {}", svg_path.display());
    }
    Ok(())
}

/// After this long a run shows its progress bar (on a terminal).
const PROGRESS_AFTER: Duration = Duration::from_secs(2);

/// [`claploc_sim::write_scenario`] in slices of simulated time, with a
/// progress bar that appears once the run has taken [`PROGRESS_AFTER`].
fn write_with_progress<W: std::io::Write>(mut sim: Simulator, out: W) -> std::io::Result<W> {
    let mut w = scenario::ScenarioWriter::new(out, &sim.header())?;
    let pb = progress::bar("sim");
    let on_terminal = !pb.is_hidden();
    pb.set_draw_target(ProgressDrawTarget::hidden());
    let start = Instant::now();
    let mut shown = false;
    let duration = sim.duration();
    let mut result = Ok(());
    let mut t = 0.0;
    while !sim.finished() {
        t += 1.0;
        sim.advance_to(t, &mut |r| {
            if result.is_ok() {
                result = w.write(r);
            }
        });
        if result.is_err() {
            break;
        }
        if on_terminal && !shown && start.elapsed() >= PROGRESS_AFTER {
            pb.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
        pb.set_position((1000.0 * (t / duration).min(1.0)) as u64);
    }
    pb.finish_and_clear();
    result?;
    w.finish()
}

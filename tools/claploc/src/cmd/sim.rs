//! `claploc sim`: write a simulated scenario file (and optionally its picture).

use claploc_sim::{
    KidnapTarget, OdometryNoise, SimError, SimOptions, Simulator, TrajectoryKind, VisionNoise,
};
use std::io::BufWriter;
use std::path::PathBuf;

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

/// Routes.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum TrajectoryArg {
    /// The rectangle through the right penalty area's corners (the paper's simulation).
    Box,
    /// A C shape in the right half, there and back (paper trajectory 1).
    C,
    /// A bow tie of two diagonals in the right half (paper trajectory 2).
    X,
    /// A zigzag across the right half, there and back (paper trajectory 3).
    Zigzag,
    /// A loop over the whole field.
    Tour,
    /// A square in the right half with a full turn in place at every corner.
    Spin,
    /// Box laps, then picked up at --kidnap-at (default: half the duration, or
    /// after the laps) and put down elsewhere (--kidnap-to).
    Kidnap,
}

/// Landmark noise models.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum NoiseArg {
    /// Exact observations.
    None,
    /// Uniform +-noise-amp m on each body axis (the paper's simulation).
    Uniform,
    /// The paper's range-dependent error: uniform +-share(range)*range per axis.
    PaperReal,
}

/// Odometry error models.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum OdomNoiseArg {
    /// Scale error and yaw drift (--odom-scale-error, --odom-yaw-drift).
    Drift,
    /// The paper's: uniform +-0.02 m and +-0.02 rad added every 10 ms.
    Paper,
}

/// Where a kidnapped robot is put down.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum KidnapArg {
    /// Right half, between the centre circle and the penalty area.
    SameHalf,
    /// Left half (not the mirror of the pick-up pose).
    OtherHalf,
}

/// Arguments of `claploc sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file to write (JSON Lines, format v1).
    #[arg(long)]
    out: PathBuf,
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
    /// Landmark position noise model.
    #[arg(long, value_enum, default_value = "uniform")]
    noise: NoiseArg,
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
    /// or under; the header says which); 0: none.
    #[arg(long, default_value_t = defaults().odom_scale_error, allow_negative_numbers = true)]
    odom_scale_error: f64,
    /// Odometry yaw drift, rad/s.
    #[arg(long, default_value_t = defaults().odom_yaw_drift, allow_negative_numbers = true)]
    odom_yaw_drift: f64,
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
    /// Exact data: no sensor noise, bias, drift, misses or false detections
    /// (overrides the noise options above).
    #[arg(long)]
    noiseless: bool,
    /// Leave the initial pose out of the header (the localizer must bootstrap).
    #[arg(long)]
    no_initial_pose: bool,
}

impl Args {
    /// The simulator options these arguments ask for.
    pub fn options(&self) -> SimOptions {
        let trajectory = match self.trajectory {
            TrajectoryArg::Box => TrajectoryKind::Box,
            TrajectoryArg::C => TrajectoryKind::C,
            TrajectoryArg::X => TrajectoryKind::X,
            TrajectoryArg::Zigzag => TrajectoryKind::Zigzag,
            TrajectoryArg::Tour => TrajectoryKind::Tour,
            TrajectoryArg::Spin => TrajectoryKind::Spin,
            TrajectoryArg::Kidnap => TrajectoryKind::Kidnap,
        };
        let opts = SimOptions {
            seed: self.seed,
            field: self.field.clone(),
            trajectory,
            laps: self.laps,
            speed: self.speed,
            duration: self.duration,
            corner_radius: self.corner_radius,
            turn_rate: self.turn_rate,
            kidnap_at: self.kidnap_at,
            kidnap_target: match self.kidnap_to {
                KidnapArg::SameHalf => KidnapTarget::SameHalf,
                KidnapArg::OtherHalf => KidnapTarget::OtherHalf,
            },
            fall_at: self.fall_at,
            fall_heading_change: self.fall_heading_change,
            lie_duration: self.lie_duration,
            vision_hz: self.vision_hz,
            fov: self.fov_deg.to_radians(),
            max_range: self.max_range,
            miss_prob: self.miss_prob,
            max_landmarks: self.max_landmarks,
            head_pan_amplitude: self.head_pan_deg.to_radians(),
            head_pan_period: self.head_pan_period,
            look_down_every: self.look_down_every,
            look_down_duration: self.look_down_duration,
            noise: match self.noise {
                NoiseArg::None => VisionNoise::None,
                NoiseArg::Uniform => VisionNoise::Uniform {
                    amp: self.noise_amp,
                },
                NoiseArg::PaperReal => VisionNoise::PaperReal,
            },
            outlier_ratio: self.outlier_ratio,
            neighbour_field: self.neighbour_field,
            bystanders: self.bystanders,
            raw_imu: !self.no_raw_imu,
            gyro_noise: self.gyro_noise,
            accel_noise: self.accel_noise,
            gyro_bias: self.gyro_bias,
            accel_bias: self.accel_bias,
            kinematics_noise: self.kinematics_noise,
            odom_noise: match self.odom_noise {
                OdomNoiseArg::Drift => OdometryNoise::Drift,
                OdomNoiseArg::Paper => OdometryNoise::Paper,
            },
            odom_scale_error: self.odom_scale_error,
            odom_yaw_drift: self.odom_yaw_drift,
            odom_step_noise_xy: self.odom_step_noise_xy,
            odom_step_noise_theta: self.odom_step_noise_theta,
            odometry_hz: self.odometry_hz,
            truth_hz: self.truth_hz,
            body_height: self.body_height,
            bob_amplitude: self.bob_amplitude,
            step_period: self.step_period,
            initial_pose: !self.no_initial_pose,
            ..defaults()
        };
        if self.noiseless {
            let keep_outliers = (opts.outlier_ratio, opts.neighbour_field, opts.bystanders);
            let mut o = opts.noiseless();
            // --noiseless removes sensor noise; false detections asked for stay
            (o.outlier_ratio, o.neighbour_field, o.bystanders) = keep_outliers;
            o
        } else {
            opts
        }
    }
}

/// The command-line flag of a [`SimOptions`] field, for error messages.
fn flag(option: &str) -> String {
    match option {
        "fov" => "--fov-deg".into(),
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
    let file = std::fs::File::create(&a.out)
        .map_err(|e| format!("cannot create {}: {e}", a.out.display()))?;
    claploc_sim::write_scenario(sim, BufWriter::with_capacity(1 << 20, file))
        .map_err(|e| format!("cannot write {}: {e}", a.out.display()))?;
    println!("wrote {} ({duration} s)", a.out.display());
    if let Some(svg_path) = &a.svg {
        // read back through the strict reader: the picture shows what the file says
        let s = scenario::Scenario::load(&a.out).map_err(|e| e.to_string())?;
        let title = format!(
            "{}: truth and detections (every {}th frame)",
            a.out
                .file_name()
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(args: &[&str]) -> Args {
        let mut v = vec!["sim"];
        v.extend_from_slice(args);
        Cli::try_parse_from(v).unwrap().args
    }

    #[test]
    fn defaults_are_the_library_defaults() {
        let a = parse(&["--out", "x.jsonl"]);
        let o = a.options();
        let d = SimOptions::default();
        assert_eq!(o.fov.to_degrees().round(), 110.0);
        assert!((o.head_pan_amplitude - d.head_pan_amplitude).abs() < 1e-12);
        assert_eq!(
            SimOptions {
                fov: d.fov,
                head_pan_amplitude: d.head_pan_amplitude,
                ..o
            },
            d
        );
    }

    #[test]
    fn flags_reach_the_options() {
        let a = parse(&[
            "--out",
            "x.jsonl",
            "--trajectory",
            "kidnap",
            "--kidnap-to",
            "same-half",
            "--noise",
            "paper-real",
            "--outlier-ratio",
            "1.2",
            "--neighbour-field",
            "--bystanders",
            "3",
            "--no-raw-imu",
            "--fall-at",
            "30",
            "--fall-heading-change",
            "-0.5",
            "--max-landmarks",
            "5",
            "--no-initial-pose",
            "--field",
            "kid-size",
        ]);
        let o = a.options();
        assert_eq!(o.trajectory, TrajectoryKind::Kidnap);
        assert_eq!(o.kidnap_target, KidnapTarget::SameHalf);
        assert_eq!(o.noise, VisionNoise::PaperReal);
        assert_eq!(o.outlier_ratio, 1.2);
        assert!(o.neighbour_field && !o.raw_imu && !o.initial_pose);
        assert_eq!(o.bystanders, 3);
        assert_eq!(o.fall_at, Some(30.0));
        assert_eq!(o.fall_heading_change, -0.5);
        assert_eq!(o.max_landmarks, 5);
        assert_eq!(o.field, "kid-size");
    }

    #[test]
    fn bad_values_name_the_flag() {
        let a = parse(&["--out", "x.jsonl", "--outlier-ratio", "9"]);
        let e = run(a).unwrap_err();
        assert!(e.contains("--outlier-ratio") && e.contains("within"), "{e}");
        let a = parse(&["--out", "x.jsonl", "--fov-deg", "0"]);
        assert!(run(a).unwrap_err().contains("--fov-deg"));
        let a = parse(&["--out", "x.jsonl", "--config", "/nonexistent/c.toml"]);
        assert!(run(a).unwrap_err().contains("/nonexistent/c.toml"));
    }

    #[test]
    fn writes_a_file_the_strict_reader_accepts_and_draws_it() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s.jsonl");
        let svg = dir.path().join("s.svg");
        let (o, s) = (out.to_str().unwrap(), svg.to_str().unwrap());
        let a = parse(&[
            "--out",
            o,
            "--svg",
            s,
            "--duration",
            "12",
            "--outlier-ratio",
            "0.5",
        ]);
        let opts = a.options();
        run(a).unwrap();
        let back = scenario::Scenario::load(&out).unwrap();
        assert_eq!(back, claploc_sim::generate(&opts).unwrap());
        assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    }
}

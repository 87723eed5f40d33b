//! The value kinds of `claploc sim`'s flags.

use claploc_sim::GyroScale;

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
    /// A scripted match from the own sideline: INITIAL, READY to the kickoff
    /// pose, SET, PLAYING through both halves, a penalty and its return,
    /// half time and the second half's start (--resets: the GameController's
    /// resets as records).
    Game,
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

/// How detections are put on the ground.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum ProjectionArg {
    /// Stereo depth: the 3-D point rotated with the nominal level attitude,
    /// its height dropped (a tilt b moves a point by about h*b).
    Stereo,
    /// Monocular: the pixel's ray intersected with the ground at the nominal
    /// height (a tilt moves a point at range r by about r^2/h*b, a height
    /// error dh by r*dh/h).
    Ground,
}

/// A gyro scale error: one typical magnitude (each axis draws its own) or three values.
pub(super) fn parse_gyro_scale(s: &str) -> Result<GyroScale, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let num = |x: &str| {
        x.parse::<f64>()
            .map_err(|_| format!("{x:?} is not a number (expected S or SX,SY,SZ)"))
    };
    match parts.as_slice() {
        [one] => Ok(GyroScale::Typical(num(one)?)),
        [x, y, z] => Ok(GyroScale::PerAxis([num(x)?, num(y)?, num(z)?])),
        _ => Err(format!(
            "expected one value or three comma-separated ones, got {} values",
            parts.len()
        )),
    }
}

/// Where a kidnapped robot is put down.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum KidnapArg {
    /// Right half, between the centre circle and the penalty area.
    SameHalf,
    /// Left half (not the mirror of the pick-up pose).
    OtherHalf,
}

//! The simulated scenarios of the experiments: what each one is and the
//! simulator options that make it.

use claploc_sim::{KidnapTarget, OdometryNoise, SimOptions, TrajectoryKind, VisionNoise};

/// The outlier ratios of the paper's robustness tests (false detections per
/// real detection of a frame), 0 to 120 %.
pub const PAPER_RATIOS: [f64; 7] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2];

/// The three trajectory shapes of the paper's real runs (its Fig. 5: C, X, zigzag).
pub const PAPER_TRAJECTORIES: [TrajectoryKind; 3] =
    [TrajectoryKind::C, TrajectoryKind::X, TrajectoryKind::Zigzag];

/// Half width of the paper's simulated uniform landmark noise, m.
pub const UNIFORM_AMP_M: f64 = 0.5;

/// Camera frame rate of the paper's simulation, Hz: "since this was
/// simulated, other components did not computationally bottleneck
/// localization, allowing it to run at +250 Hz" (its Results, Simulation).
/// The other scenarios keep the simulator's 40 Hz (the ZED 2i with YOLO of
/// the paper's real runs).
pub const PAPER_SIM_VISION_HZ: f64 = 250.0;

/// The kidnap comes this long after half the duration, s: the simulator's
/// stop before a pick-up at `T` (1 s standing after a rest-to-rest stop of at
/// most two 1 s ramps) then starts at half the duration, so the robot is
/// picked up where its walk was then (300 s: in the box's corner arc at
/// (4.0, 2.6), heading -100 degrees; the pick-up of the results before
/// `--kidnap-at` became the jump's time). At exactly half the duration it would be picked up on the top edge
/// heading -x, the opposite of the put-down's heading: the put-down's mirror
/// pose is then nearer the prior than the put-down itself, and every method
/// settles on the mirror (all 50 % diverged, never recovered), which a
/// symmetric field cannot tell apart.
pub const KIDNAP_AFTER_HALF_S: f64 = 3.0;

/// The landmark error model of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Noise {
    /// The paper's range-dependent bands (`--noise paper-real`).
    PaperReal,
    /// Uniform +-0.5 m per axis (`--noise uniform --noise-amp 0.5`, the paper's simulation).
    Uniform,
}

impl Noise {
    /// The `claploc sim --noise` name.
    pub fn name(self) -> &'static str {
        match self {
            Noise::PaperReal => "paper-real",
            Noise::Uniform => "uniform",
        }
    }
}

/// What a scenario is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// One point of the outlier sweep over the paper's trajectories.
    Sweep,
    /// The paper's simulation: box, uniform +-0.5 m noise, no false detections.
    PaperSim,
    /// A neighbouring field's landmarks in view, at the sweep's highest ratio.
    NeighbourField,
    /// Box laps, then a kidnap within the same half.
    KidnapSameHalf,
    /// A sweep point with a real humanoid's proprioception errors (foot
    /// slip, leg scale, gyro scale and bias walk:
    /// `SimOptions::realistic_odometry`, docs/simulator-effects.md).
    RealOdometry,
    /// The same-half kidnap with those errors.
    KidnapRealOdometry,
}

/// One simulated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// What it is for.
    pub kind: Kind,
    /// The route.
    pub trajectory: TrajectoryKind,
    /// Landmark noise.
    pub noise: Noise,
    /// False detections per real one.
    pub outlier_ratio: f64,
    /// Length, s.
    pub duration: f64,
    /// Simulator seed.
    pub seed: u64,
    /// Keep the estimated tracks for trajectory plots.
    pub plot: bool,
}

/// An outlier ratio as a whole percentage (1.2 -> 120).
pub fn percent(ratio: f64) -> i64 {
    (ratio * 100.0).round() as i64
}

impl Spec {
    /// A stable identifier, also the file stem of `--keep-scenarios` files.
    pub fn id(&self) -> String {
        let r = percent(self.outlier_ratio);
        let t = self.trajectory.name();
        match self.kind {
            Kind::Sweep => format!("{t}-{}-{r}", self.noise.name()),
            Kind::PaperSim => format!("{t}-{}-{r}", self.noise.name()),
            Kind::NeighbourField => format!("{t}-neighbour-field-{r}"),
            Kind::KidnapSameHalf => format!("kidnap-same-half-{r}"),
            Kind::RealOdometry => format!("{t}-real-odometry-{r}"),
            Kind::KidnapRealOdometry => format!("kidnap-real-odometry-{r}"),
        }
    }

    /// A short human description for tables.
    pub fn title(&self) -> String {
        let r = percent(self.outlier_ratio);
        let t = self.trajectory.name();
        match self.kind {
            Kind::Sweep => format!("{t}, paper-real noise, {r} % false"),
            Kind::PaperSim => format!("{t}, uniform +-{UNIFORM_AMP_M} m noise, {r} % false"),
            Kind::NeighbourField => {
                format!("{t}, neighbouring field in view, {r} % false")
            }
            Kind::KidnapSameHalf => format!("kidnap within the same half, {r} % false"),
            Kind::RealOdometry => format!("{t}, real odometry, paper-real noise, {r} % false"),
            Kind::KidnapRealOdometry => {
                format!("kidnap within the same half, real odometry, {r} % false")
            }
        }
    }

    /// The simulator options: odometry records only (no raw IMU, the InEKF
    /// is measured elsewhere; the real-odometry kinds' errors enter the
    /// records as they would the legs and the gyro), the initial pose in
    /// the header. The paper's simulation adds the paper's odometry noise
    /// (uniform +-0.02 m and +-0.02 rad every 10 ms) and its frame rate.
    pub fn sim_options(&self) -> SimOptions {
        let kidnap = matches!(self.kind, Kind::KidnapSameHalf | Kind::KidnapRealOdometry);
        let defaults = SimOptions::default();
        let o = SimOptions {
            seed: self.seed,
            trajectory: self.trajectory,
            duration: Some(self.duration),
            noise: match self.noise {
                Noise::PaperReal => VisionNoise::PaperReal,
                Noise::Uniform => VisionNoise::Uniform { amp: UNIFORM_AMP_M },
            },
            outlier_ratio: self.outlier_ratio,
            neighbour_field: self.kind == Kind::NeighbourField,
            kidnap_target: KidnapTarget::SameHalf,
            kidnap_at: kidnap.then_some(self.duration / 2.0 + KIDNAP_AFTER_HALF_S),
            raw_imu: false,
            odom_noise: if self.kind == Kind::PaperSim {
                OdometryNoise::Paper
            } else {
                OdometryNoise::Drift
            },
            vision_hz: if self.kind == Kind::PaperSim {
                PAPER_SIM_VISION_HZ
            } else {
                defaults.vision_hz
            },
            ..defaults
        };
        match self.kind {
            Kind::RealOdometry | Kind::KidnapRealOdometry => o.realistic_odometry(),
            _ => o,
        }
    }
}

/// The robustness suite: the sweep (every paper trajectory at every ratio,
/// plots kept at the highest ratio), the paper's simulation, and the extras
/// (neighbouring field on every paper trajectory at the highest ratio, the
/// same-half kidnap without and with false detections at the highest ratio).
pub fn robustness(duration: f64, ratios: &[f64], seed: u64) -> Vec<Spec> {
    let max = ratios.iter().copied().fold(0.0, f64::max);
    let spec = |kind, trajectory, noise, outlier_ratio: f64, plot| Spec {
        kind,
        trajectory,
        noise,
        outlier_ratio,
        duration,
        seed,
        plot,
    };
    let mut v = Vec::new();
    for t in PAPER_TRAJECTORIES {
        for &r in ratios {
            v.push(spec(Kind::Sweep, t, Noise::PaperReal, r, r == max));
        }
    }
    v.push(spec(
        Kind::PaperSim,
        TrajectoryKind::Box,
        Noise::Uniform,
        0.0,
        true,
    ));
    for t in PAPER_TRAJECTORIES {
        v.push(spec(Kind::NeighbourField, t, Noise::PaperReal, max, false));
    }
    for r in [0.0, max] {
        v.push(spec(
            Kind::KidnapSameHalf,
            TrajectoryKind::Kidnap,
            Noise::PaperReal,
            r,
            r == max,
        ));
    }
    for t in PAPER_TRAJECTORIES.into_iter().chain([TrajectoryKind::Tour]) {
        for r in [0.0, max] {
            v.push(spec(Kind::RealOdometry, t, Noise::PaperReal, r, false));
        }
    }
    v.push(spec(
        Kind::KidnapRealOdometry,
        TrajectoryKind::Kidnap,
        Noise::PaperReal,
        max,
        false,
    ));
    v.dedup_by(|a, b| a.id() == b.id());
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_suite_has_the_paper_sweep_and_the_extras() {
        let s = robustness(300.0, &PAPER_RATIOS, 1);
        assert_eq!(s.len(), 3 * 7 + 1 + 3 + 2 + 4 * 2 + 1);
        let ids: std::collections::BTreeSet<String> = s.iter().map(Spec::id).collect();
        assert_eq!(ids.len(), s.len(), "ids are unique");
        assert!(ids.contains("zigzag-paper-real-120"));
        assert!(ids.contains("box-uniform-0"));
        assert!(ids.contains("x-neighbour-field-120"));
        assert!(ids.contains("kidnap-same-half-0"));
        assert!(ids.contains("tour-real-odometry-120"));
        assert!(ids.contains("kidnap-real-odometry-120"));
        for sp in s.iter() {
            let o = sp.sim_options();
            let real = matches!(sp.kind, Kind::RealOdometry | Kind::KidnapRealOdometry);
            assert_eq!(o.walking_errors(), real, "{}", sp.id());
            assert_eq!(
                o.odom_noise == OdometryNoise::Paper,
                sp.kind == Kind::PaperSim
            );
            assert_eq!(
                o.vision_hz == PAPER_SIM_VISION_HZ,
                sp.kind == Kind::PaperSim,
                "{}",
                sp.id()
            );
        }
        // plots only at the highest ratio of the sweep
        for sp in s.iter().filter(|s| s.kind == Kind::Sweep) {
            assert_eq!(sp.plot, percent(sp.outlier_ratio) == 120, "{}", sp.id());
        }
    }

    #[test]
    fn options_are_valid_and_say_what_the_spec_says() {
        for sp in robustness(10.0, &[0.0, 1.2], 7) {
            let o = sp.sim_options();
            o.validate().unwrap();
            assert!(!o.raw_imu && o.initial_pose);
            assert_eq!(o.duration, Some(10.0));
            assert_eq!(o.neighbour_field, sp.kind == Kind::NeighbourField);
            assert_eq!(o.seed, 7);
        }
    }

    #[test]
    fn the_kidnap_puts_the_robot_down_nearer_the_prior_than_its_mirror() {
        // a symmetric field cannot tell a pose from its mirror (rotated by
        // pi about the centre); the one nearer the prior is taken
        let spec = robustness(300.0, &[0.0], 1)
            .into_iter()
            .find(|s| s.kind == Kind::KidnapSameHalf)
            .unwrap();
        let s = claploc_sim::generate(&spec.sim_options()).unwrap();
        let w = s
            .truth
            .windows(2)
            .find(|w| w[0].pose.distance(&w[1].pose) > 0.5)
            .expect("a kidnap");
        assert!(
            (w[1].t - (150.0 + KIDNAP_AFTER_HALF_S)).abs() < 0.011,
            "{}",
            w[1].t
        );
        let (up, down) = (w[0].pose, w[1].pose);
        let mirror =
            claploc_geometry::Pose::new(-down.x, -down.y, down.theta + std::f64::consts::PI);
        let metric = |a: &claploc_geometry::Pose, b: &claploc_geometry::Pose| {
            a.distance(b) + 1.5 * claploc_geometry::angle_diff(a.theta, b.theta).abs()
        };
        assert!(
            metric(&up, &down) < metric(&up, &mirror),
            "picked up at {up:?}: the put-down {down:?} is farther than its mirror"
        );
    }
}

//! The simulator: the 500 Hz tick loop that turns the planned motion into records.

use crate::camera::{Camera, DetectionStats};
use crate::gait::Gait;
use crate::options::{IMU_HZ, OdometryNoise, SimError, SimOptions};
use crate::so3::{self, Vec3};
use crate::timeline::{MotionSample, Timeline};
use claploc_geometry::Pose;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rt_config::FieldDimensions;
use scenario::{FootRecord, Header, Observation, Record};

/// Gravity, m/s^2, world frame (z up).
pub const GRAVITY: Vec3 = [0.0, 0.0, -9.81];

/// The true 3-D state of the body at one 500 Hz tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    /// Time, s.
    pub t: f64,
    /// Body to world rotation (row major).
    pub r: [[f64; 3]; 3],
    /// Body origin, m, world (field) frame.
    pub p: [f64; 3],
    /// Body velocity, m/s, world frame.
    pub v: [f64; 3],
}

impl TrueState {
    /// The planar pose: body origin on the ground plane and the heading of its x axis.
    pub fn planar(&self) -> Pose {
        Pose::new(self.p[0], self.p[1], so3::yaw_of(&self.r))
    }
}

/// Random streams, one per subsystem, so that changing one option does not
/// reshuffle the others (an outlier sweep keeps the same real detections).
mod stream {
    pub const IMU: u64 = 1;
    pub const KINEMATICS: u64 = 2;
    pub const ODOMETRY: u64 = 3;
    pub const CAMERA: u64 = 4;
    pub const OUTLIERS: u64 = 5;
    pub const WORLD: u64 = 6;
    pub const ODOMETRY_SCALE: u64 = 7;
}

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller; 1 - u keeps the logarithm finite
    let u1: f64 = 1.0 - rng.r#gen::<f64>();
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Share of the configured magnitude by which a run's odometry scale error
/// may differ from it: the magnitude is uniform in `[1 - this, 1 + this]`
/// times the configured one.
pub const ODOMETRY_SCALE_SPREAD: f64 = 0.5;

/// A run's odometry scale error for the configured `typical` one: its
/// magnitude uniform within +-[`ODOMETRY_SCALE_SPREAD`] of `|typical|`, its
/// sign random (a robot's odometry over- or under-reports; which, and by how
/// much, differs between robots and runs). 0 stays 0.
fn draw_scale_error(typical: f64, rng: &mut ChaCha8Rng) -> f64 {
    if typical == 0.0 {
        return 0.0;
    }
    let magnitude =
        typical.abs() * rng.gen_range(1.0 - ODOMETRY_SCALE_SPREAD..=1.0 + ODOMETRY_SCALE_SPREAD);
    if rng.gen_bool(0.5) {
        magnitude
    } else {
        -magnitude
    }
}

/// The simulated robot. Construct with [`Simulator::new`], then either pull
/// records in real time with [`Simulator::advance_to`] or run it to the end
/// with [`crate::write_scenario`] / [`crate::generate`]; both produce the same
/// records in the same order for the same options.
pub struct Simulator {
    opts: SimOptions,
    field: FieldDimensions,
    timeline: Timeline,
    gait: Gait,
    camera: Camera,
    /// Next tick to emit.
    tick: u64,
    last_tick: u64,
    dt: f64,
    /// State at `tick`.
    state: TrueState,
    plan: MotionSample,
    next_frame: u64,
    imu_rng: ChaCha8Rng,
    kin_rng: ChaCha8Rng,
    odom_rng: ChaCha8Rng,
    camera_rng: ChaCha8Rng,
    outlier_rng: ChaCha8Rng,
    gyro_bias: Vec3,
    accel_bias: Vec3,
    /// This run's odometry scale error (drawn from the seed).
    odom_scale_error: f64,
    odom_pose: Pose,
    odom_last_truth: Pose,
    /// Jumps since the last odometry record (hidden from it).
    odom_hidden: Pose,
    odom_every: u64,
    truth_every: u64,
    initial: Pose,
    feet: Vec<FootRecord>,
    observations: Vec<Observation>,
}

impl Simulator {
    /// Validates the options and plans the motion.
    pub fn new(opts: SimOptions) -> Result<Self, SimError> {
        opts.validate()?;
        let field = opts.field_dimensions()?;
        let timeline = Timeline::build(&opts, &field)?;
        let plan = timeline.eval(0.0);
        let dt = 1.0 / f64::from(IMU_HZ);
        let duration = opts.duration.unwrap_or(timeline.route_end() + 1.0);
        let last_tick = (duration * f64::from(IMU_HZ)).round() as u64;
        let mut imu_rng = rng(opts.seed, stream::IMU);
        let mut bias = |bound: f64| -> Vec3 {
            if bound > 0.0 {
                [0; 3].map(|_| imu_rng.gen_range(-bound..=bound))
            } else {
                [0.0; 3]
            }
        };
        let gyro_bias = bias(opts.gyro_bias);
        let accel_bias = bias(opts.accel_bias);
        let mut world_rng = rng(opts.seed, stream::WORLD);
        let camera = Camera::new(&opts, &field, &mut world_rng);
        let gait = Gait::new(&plan, &opts);
        let state = TrueState {
            t: 0.0,
            r: plan.r,
            p: plan.p,
            v: plan.v,
        };
        let initial = state.planar();
        let odom_scale_error = draw_scale_error(
            opts.odom_scale_error,
            &mut rng(opts.seed, stream::ODOMETRY_SCALE),
        );
        Ok(Self {
            odom_scale_error,
            field,
            gait,
            camera,
            tick: 0,
            last_tick,
            dt,
            state,
            plan,
            next_frame: 0,
            imu_rng,
            kin_rng: rng(opts.seed, stream::KINEMATICS),
            odom_rng: rng(opts.seed, stream::ODOMETRY),
            camera_rng: rng(opts.seed, stream::CAMERA),
            outlier_rng: rng(opts.seed, stream::OUTLIERS),
            gyro_bias,
            accel_bias,
            odom_pose: Pose::IDENTITY,
            odom_last_truth: initial,
            odom_hidden: Pose::IDENTITY,
            odom_every: u64::from(IMU_HZ / opts.odometry_hz),
            truth_every: u64::from(IMU_HZ / opts.truth_hz),
            initial,
            feet: Vec::with_capacity(2),
            observations: Vec::with_capacity(opts.max_frame_detections()),
            timeline,
            opts,
        })
    }

    /// The options.
    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    /// The scenario header: field, initial pose (unless disabled), description.
    pub fn header(&self) -> Header {
        Header {
            field_name: self.opts.field.clone(),
            field: self.field,
            initial_pose: self.opts.initial_pose.then_some(self.initial),
            description: match self.opts.odom_noise {
                OdometryNoise::Drift if self.opts.odom_scale_error != 0.0 => format!(
                    "{} (this run's scale error {:+.5})",
                    self.opts.describe(),
                    self.odom_scale_error
                ),
                _ => self.opts.describe(),
            },
            ignore_types: Vec::new(),
        }
    }

    /// The scenario's length, s.
    pub fn duration(&self) -> f64 {
        self.last_tick as f64 / f64::from(IMU_HZ)
    }

    /// True when every record has been emitted.
    pub fn finished(&self) -> bool {
        self.tick > self.last_tick
    }

    /// The true state at the next tick to be emitted.
    pub fn true_state(&self) -> TrueState {
        self.state
    }

    /// This run's odometry scale error: the odometry reports `1 + this`
    /// times the distance walked ([`SimOptions::odom_scale_error`] is its
    /// typical magnitude; 0 with [`OdometryNoise::Paper`]).
    pub fn odometry_scale_error(&self) -> f64 {
        match self.opts.odom_noise {
            OdometryNoise::Drift => self.odom_scale_error,
            OdometryNoise::Paper => 0.0,
        }
    }

    /// Detection counts so far.
    pub fn detection_stats(&self) -> DetectionStats {
        self.camera.stats()
    }

    /// Emits, in time order, every record with time <= `t` not emitted yet.
    /// Records of one tick come as imu, kinematics, odometry, landmarks,
    /// truth (the order [`scenario::Scenario::records`] restores).
    pub fn advance_to(&mut self, t: f64, out: &mut impl FnMut(&Record)) {
        while self.tick <= self.last_tick && self.tick_time(self.tick) <= t {
            self.step(out);
        }
    }

    /// Emits every remaining record.
    pub fn run_to_end(&mut self, out: &mut impl FnMut(&Record)) {
        while self.tick <= self.last_tick {
            self.step(out);
        }
    }

    fn tick_time(&self, k: u64) -> f64 {
        // exact decimal for every tick: k / 500 is the double nearest to it
        k as f64 / f64::from(IMU_HZ)
    }

    fn step(&mut self, out: &mut impl FnMut(&Record)) {
        let k = self.tick;
        let t = self.tick_time(k);
        let t_next = self.tick_time(k + 1);
        let dt = self.dt;
        let next = self.timeline.eval(t_next);
        let jump = self.timeline.jump_between(t, t_next);
        // the IMU sees the motion in the frame it had before any jump
        let (r_felt, v_felt) = match &jump {
            Some(j) => {
                let back = so3::rot_z(-j.theta);
                (so3::mul(&back, &next.r), so3::mul_vec(&back, &next.v))
            }
            None => (next.r, next.v),
        };
        // The sample held constant over [t, t_next] that moves the state
        // exactly to the planned attitude and velocity (crate docs): rate
        // from the relative rotation, specific force from the velocity step
        // through the inverse of the rotation's integral Gamma_1.
        let s = self.state;
        let rel = so3::mul(&so3::transpose(&s.r), &r_felt);
        let phi = so3::log(&rel);
        let w = phi.map(|x| x / dt);
        let dv_body = so3::mul_t_vec(
            &s.r,
            &std::array::from_fn(|i| (v_felt[i] - s.v[i]) / dt - GRAVITY[i]),
        );
        let f_body = so3::mul_vec(&so3::gamma1_inverse(&phi), &dv_body);
        let dp = so3::mul_vec(&s.r, &so3::mul_vec(&so3::gamma2(&phi), &f_body));
        let p_felt: Vec3 =
            std::array::from_fn(|i| s.p[i] + s.v[i] * dt + (dp[i] + 0.5 * GRAVITY[i]) * dt * dt);

        if self.opts.raw_imu {
            let (gn, an) = (self.opts.gyro_noise, self.opts.accel_noise);
            let mut gyro = [0.0; 3];
            let mut accel = [0.0; 3];
            for i in 0..3 {
                gyro[i] = w[i] + self.gyro_bias[i];
                accel[i] = f_body[i] + self.accel_bias[i];
                if gn > 0.0 {
                    gyro[i] += gn * gauss(&mut self.imu_rng);
                }
                if an > 0.0 {
                    accel[i] += an * gauss(&mut self.imu_rng);
                }
            }
            out(&Record::Imu { t, gyro, accel });
        }

        self.gait
            .step(t, &self.plan, &self.timeline, &s.r, &s.p, &mut self.feet);
        if self.opts.raw_imu {
            let sigma = self.opts.kinematics_noise;
            if sigma > 0.0 {
                for f in &mut self.feet {
                    for x in &mut f.pos {
                        *x += sigma * gauss(&mut self.kin_rng);
                    }
                    f.cov = Some([sigma * sigma; 3]);
                }
            }
            let rec = Record::Kinematics {
                t,
                feet: std::mem::take(&mut self.feet),
            };
            out(&rec);
            if let Record::Kinematics { feet, .. } = rec {
                self.feet = feet;
            }
        }

        let truth = s.planar();
        if k % self.odom_every == 0 {
            self.odometry(t, &truth, out);
        }

        if self.frame_tick(self.next_frame) == k {
            self.next_frame += 1;
            self.camera.frame(
                t,
                &truth,
                self.plan.upright,
                &mut self.camera_rng,
                &mut self.outlier_rng,
                &mut self.observations,
            );
            let rec = Record::Landmarks {
                t,
                observations: std::mem::take(&mut self.observations),
            };
            out(&rec);
            if let Record::Landmarks { observations, .. } = rec {
                self.observations = observations;
            }
        }

        if k % self.truth_every == 0 {
            out(&Record::Truth { t, pose: truth });
        }

        // advance the true state: R_{k+1} = R_k Exp(w dt), v_{k+1} the planned
        // velocity, p_{k+1} the held sample's double integral, then any
        // unfelt jump
        let mut p_next = p_felt;
        if let Some(j) = &jump {
            let q = j.transform_point([p_felt[0], p_felt[1]]);
            p_next = [q[0], q[1], p_felt[2]];
            self.gait.transform(j);
            self.odom_hidden = j.compose(&self.odom_hidden);
        }
        self.state = TrueState {
            t: t_next,
            r: next.r,
            p: p_next,
            v: next.v,
        };
        self.plan = next;
        self.tick += 1;
    }

    /// The tick of camera frame `n`: frames are put on the 500 Hz grid.
    fn frame_tick(&self, n: u64) -> u64 {
        (n as f64 * f64::from(IMU_HZ) / self.opts.vision_hz).round() as u64
    }

    fn odometry(&mut self, t: f64, truth: &Pose, out: &mut impl FnMut(&Record)) {
        if t > 0.0 {
            // the increment the robot felt: jumps since the last record taken out
            let felt = self.odom_hidden.inverse().compose(truth);
            let d = self.odom_last_truth.between(&felt);
            let dt = f64::from(self.opts.odometry_hz).recip();
            let (scale, drift, nxy, nth) = match self.opts.odom_noise {
                OdometryNoise::Drift => (
                    1.0 + self.odom_scale_error,
                    self.opts.odom_yaw_drift,
                    self.opts.odom_step_noise_xy,
                    self.opts.odom_step_noise_theta,
                ),
                OdometryNoise::Paper => (1.0, 0.0, 0.02, 0.02),
            };
            let mut uniform = |amp: f64| {
                if amp > 0.0 {
                    self.odom_rng.gen_range(-amp..=amp)
                } else {
                    0.0
                }
            };
            let inc = Pose {
                x: d.x * scale + uniform(nxy),
                y: d.y * scale + uniform(nxy),
                theta: claploc_geometry::wrap_angle(d.theta) + drift * dt + uniform(nth),
            };
            self.odom_pose = self.odom_pose.compose(&inc);
            self.odom_pose.theta = claploc_geometry::wrap_angle(self.odom_pose.theta);
        }
        self.odom_last_truth = *truth;
        self.odom_hidden = Pose::IDENTITY;
        out(&Record::Odometry {
            t,
            pose: self.odom_pose,
        });
    }
}

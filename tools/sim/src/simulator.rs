//! The simulator: the 500 Hz tick loop that turns the planned motion into records.

use crate::camera::{Camera, DetectionStats};
use crate::gait::Gait;
use crate::options::{GyroScale, IMU_HZ, OdometryNoise, SimError, SimOptions};
use crate::so3::{self, Vec3};
use crate::timeline::{MotionSample, Timeline};
use claploc_geometry::Pose;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rt_config::FieldDimensions;
use scenario::{FootRecord, Header, Observation, Record};
use std::collections::VecDeque;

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
    pub const SLIP: u64 = 8;
    pub const GYRO_WALK: u64 = 9;
    pub const GYRO_SCALE: u64 = 10;
    pub const CORRELATED: u64 = 11;
    pub const LATENCY: u64 = 12;
    pub const ROBOTS: u64 = 13;
}

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

pub(crate) fn gauss(rng: &mut ChaCha8Rng) -> f64 {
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
    /// The next of the timeline's resets to emit.
    next_reset: usize,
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
    /// This run's gyro scale errors (x, y, z).
    gyro_scale: Vec3,
    /// The gyro bias random walk's current value, rad/s.
    gyro_walk: Vec3,
    walk_rng: ChaCha8Rng,
    /// The bias walk runs boosted until then (an impact), s.
    boost_until: f64,
    /// Any proprioception effect on (the odometry then carries their errors).
    walking_errors: bool,
    /// The walking effects' odometry error since the last odometry record:
    /// x, y in the frame of that record's true pose, and heading.
    odom_err: [f64; 3],
    latency_rng: ChaCha8Rng,
    /// Frames exposed but not yet arrived: (stamp, detections), in order.
    pending: VecDeque<(f64, Vec<Observation>)>,
    /// Detection buffers not in flight.
    spare: Vec<Vec<Observation>>,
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
        let camera = Camera::new(
            &opts,
            &field,
            &mut world_rng,
            rng(opts.seed, stream::CORRELATED),
            rng(opts.seed, stream::ROBOTS),
        );
        let gait = Gait::new(&plan, &opts, rng(opts.seed, stream::SLIP));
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
        let gyro_scale = match opts.gyro_scale_error {
            GyroScale::PerAxis(v) => v,
            GyroScale::Typical(typical) => {
                let mut r = rng(opts.seed, stream::GYRO_SCALE);
                [0; 3].map(|_| draw_scale_error(typical, &mut r))
            }
        };
        // frames in flight at once: the latency's worth plus rounding slack
        let in_flight =
            ((opts.frame_latency + opts.frame_latency_jitter) * opts.vision_hz).ceil() as usize + 2;
        let frame_size = opts.max_frame_detections();
        Ok(Self {
            gyro_scale,
            gyro_walk: [0.0; 3],
            walk_rng: rng(opts.seed, stream::GYRO_WALK),
            boost_until: f64::NEG_INFINITY,
            walking_errors: opts.walking_errors(),
            odom_err: [0.0; 3],
            latency_rng: rng(opts.seed, stream::LATENCY),
            pending: VecDeque::with_capacity(in_flight),
            spare: (0..in_flight)
                .map(|_| Vec::with_capacity(frame_size))
                .collect(),
            odom_scale_error,
            field,
            gait,
            camera,
            tick: 0,
            next_reset: 0,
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
            description: {
                let mut d = match self.opts.odom_noise {
                    OdometryNoise::Drift if self.opts.odom_scale_error != 0.0 => format!(
                        "{} (this run's scale error {:+.5})",
                        self.opts.describe(),
                        self.odom_scale_error
                    ),
                    _ => self.opts.describe(),
                };
                if let GyroScale::Typical(x) = self.opts.gyro_scale_error
                    && x != 0.0
                {
                    let g = self.gyro_scale;
                    d.push_str(&format!(
                        " (this run's gyro scale errors {:+.5} {:+.5} {:+.5})",
                        g[0], g[1], g[2]
                    ));
                }
                d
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

    /// This run's gyro scale errors per axis: the gyro reports `1 + s_i`
    /// times the rate about axis `i` ([`SimOptions::gyro_scale_error`]).
    pub fn gyro_scale_error(&self) -> Vec3 {
        self.gyro_scale
    }

    /// The gyro bias random walk's current value, rad/s per axis (on top of
    /// the constant bias of [`SimOptions::gyro_bias`]).
    pub fn gyro_bias_walk(&self) -> Vec3 {
        self.gyro_walk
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
        // resets at the first tick at or after their time (a jump's shows
        // from the same tick on)
        while let Some((at, request)) = self.timeline.resets().get(self.next_reset) {
            if *at > t {
                break;
            }
            out(&Record::Reset {
                t,
                request: *request,
            });
            self.next_reset += 1;
        }
        // frames that arrived since the last tick (before this tick's imu)
        self.emit_arrived(t, false, out);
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
                if self.walking_errors {
                    gyro[i] += self.gyro_scale[i] * w[i] + self.gyro_walk[i];
                }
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

        let gait = self
            .gait
            .step(t, &self.plan, &self.timeline, &s.r, &s.p, &mut self.feet);
        if self.opts.raw_imu {
            let e = self.opts.kinematics_scale_error;
            if e != 0.0 {
                for f in &mut self.feet {
                    for x in &mut f.pos {
                        *x *= 1.0 + e;
                    }
                }
            }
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
        if k.is_multiple_of(self.odom_every) {
            self.odometry(t, &truth, out);
        }

        if self.walking_errors {
            self.walking_error_tick(t, &s, &p_felt, &w, &gait, &next);
        }

        if self.frame_tick(self.next_frame) == k {
            self.next_frame += 1;
            let mut buf = self
                .spare
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(self.opts.max_frame_detections()));
            self.camera.frame(
                t,
                &truth,
                (&s.r, &s.p),
                self.plan.upright,
                &mut self.camera_rng,
                &mut self.outlier_rng,
                &mut buf,
            );
            // exposed now, stamped on arrival
            let mut stamp = t + self.opts.frame_latency;
            let jitter = self.opts.frame_latency_jitter;
            if jitter > 0.0 {
                stamp += self.latency_rng.gen_range(0.0..=jitter);
            }
            self.pending.push_back((stamp, buf));
        }
        self.emit_arrived(t, true, out);

        if k.is_multiple_of(self.truth_every) {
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

    /// Emits the frames stamped before `t` (`at_t`: at or before `t`), in order.
    fn emit_arrived(&mut self, t: f64, at_t: bool, out: &mut impl FnMut(&Record)) {
        while let Some(&(stamp, _)) = self.pending.front() {
            if stamp > t || (!at_t && stamp == t) {
                break;
            }
            let Some((stamp, observations)) = self.pending.pop_front() else {
                break;
            };
            let rec = Record::Landmarks {
                t: stamp,
                observations,
            };
            out(&rec);
            if let Record::Landmarks {
                mut observations, ..
            } = rec
            {
                observations.clear();
                self.spare.push(observations);
            }
        }
    }

    /// One tick of the proprioception effects: the bias walk steps (boosted
    /// after impacts and while warming up), and the odometry takes the
    /// walking errors of the tick `[t, t + dt]` (docs/simulator-effects.md):
    /// the legs read the body's travel minus the mean slide of the feet in
    /// contact, times `1 + e`; the heading takes the gyro's yaw error
    /// `s_z w_z + b_walk_z`.
    fn walking_error_tick(
        &mut self,
        t: f64,
        s: &TrueState,
        p_felt: &Vec3,
        w: &Vec3,
        gait: &crate::gait::GaitTick,
        next: &MotionSample,
    ) {
        let o = &self.opts;
        if gait.landed {
            self.boost_until = self.boost_until.max(t + o.gyro_bias_walk_boost_time);
        }
        if self.plan.upright && !next.upright {
            // the fall: from tipping over until the boost time after the ground hit
            self.boost_until = t + crate::timeline::FALL_TIME + o.gyro_bias_walk_boost_time;
        }
        let dt = self.dt;
        // the odometry error of this tick, with the bias and scale the gyro had
        let mut e = [0.0; 2];
        if gait.contacts > 0 {
            let n = f64::from(gait.contacts);
            let k = o.kinematics_scale_error;
            for i in 0..2 {
                let slide = gait.slide[i] / n;
                let travel = p_felt[i] - s.p[i];
                e[i] = -slide + k * (travel - slide);
            }
        }
        let (sn, cs) = self.odom_last_truth.theta.sin_cos();
        self.odom_err[0] += cs * e[0] + sn * e[1];
        self.odom_err[1] += -sn * e[0] + cs * e[1];
        self.odom_err[2] += (self.gyro_scale[2] * w[2] + self.gyro_walk[2]) * dt;
        if o.gyro_bias_walk > 0.0 {
            let boosted = t < self.boost_until || t < o.imu_warmup;
            let rate = o.gyro_bias_walk * if boosted { o.gyro_bias_walk_boost } else { 1.0 };
            let sigma = rate * dt.sqrt();
            for b in &mut self.gyro_walk {
                *b += sigma * gauss(&mut self.walk_rng);
            }
        }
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
            let mut d = Pose {
                theta: claploc_geometry::wrap_angle(d.theta),
                ..d
            };
            if self.walking_errors {
                // what the legs and the gyro got wrong since the last record
                d.x += self.odom_err[0];
                d.y += self.odom_err[1];
                d.theta += self.odom_err[2];
                self.odom_err = [0.0; 3];
            }
            let inc = Pose {
                x: d.x * scale + uniform(nxy),
                y: d.y * scale + uniform(nxy),
                theta: d.theta + drift * dt + uniform(nth),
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

//! The planned motion: a sequence of phases (stand, walk, turn, fall, lie)
//! with closed-form attitude and velocity at any time, plus the instants at
//! which the robot is moved without feeling it (kidnap, slip while lying).

use crate::options::{SimError, SimOptions, TrajectoryKind, WALK_YAW_FADE_M};
use crate::path::Path;
use crate::route::{Leg, kidnap_route, route};
use crate::so3::{self, Mat3, Vec3};
use claploc_geometry::Pose;
use rt_config::FieldDimensions;
use shared_types::ResetRequest;
use std::f64::consts::{FRAC_PI_2, PI};

mod builder;
use builder::{Builder, Phase, PhaseKind, pose2d, smooth_step};

/// Tilt of a fallen robot, rad (beyond 60 degrees: a fall detector sees it).
pub(crate) const FALL_TILT: f64 = 80.0 * PI / 180.0;
/// Time from upright to lying, s.
pub(crate) const FALL_TIME: f64 = 1.0;
/// Time from lying to upright, s.
const GET_UP_TIME: f64 = 2.5;
/// Standing still before the route starts and around a kidnap, s.
const STAND_TIME: f64 = 1.0;
/// The game: INITIAL at the sideline, s.
const GAME_INITIAL_TIME: f64 = 3.0;
/// The game: SET at the kickoff pose, s.
const GAME_SET_TIME: f64 = 2.0;
/// The game: penalized at the sideline, s.
const GAME_PENALTY_TIME: f64 = 3.0;

/// The planned state of the body at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MotionSample {
    /// Body (IMU) origin, m, world frame.
    pub p: Vec3,
    /// Its velocity, m/s, world frame.
    pub v: Vec3,
    /// Body to world rotation.
    pub r: Mat3,
    /// The ground point the robot stands on (or fell around) and its heading.
    pub ground: Pose,
    /// False while falling, lying or getting up.
    pub upright: bool,
}

/// Arc length, speed and acceleration along a rest-to-rest walk of `len` m
/// lasting `duration` s at cruise speed `v` with cosine ramps of `ramp` s.
fn walk_profile(tau: f64, duration: f64, len: f64, v: f64, ramp: f64) -> (f64, f64, f64) {
    let tau = tau.clamp(0.0, duration);
    let k = PI / ramp;
    let up = |t: f64| {
        (
            0.5 * v * (t - (k * t).sin() / k),
            0.5 * v * (1.0 - (k * t).cos()),
            0.5 * v * k * (k * t).sin(),
        )
    };
    if tau < ramp {
        up(tau)
    } else if tau > duration - ramp {
        let (s, sd, sdd) = up(duration - tau);
        (len - s, sd, -sdd)
    } else {
        (0.5 * v * ramp + v * (tau - ramp), v, 0.0)
    }
}

/// The whole planned motion.
#[derive(Debug, Clone)]
pub(crate) struct Timeline {
    starts: Vec<f64>,
    phases: Vec<Phase>,
    paths: Vec<Path>,
    /// (time, world transform): applied between the last tick before and the first at or after.
    jumps: Vec<(f64, Pose)>,
    /// The resets the situation implies, in time order.
    resets: Vec<(f64, ResetRequest)>,
    route_end: f64,
    body_height: f64,
    bob: f64,
    sway_roll: f64,
    sway_pitch: f64,
    sway_yaw: f64,
    walk_yaw: f64,
    walk_yaw_period: f64,
    step_period: f64,
    ramp: f64,
}

impl Timeline {
    /// Plans the motion for the options.
    pub fn build(opts: &SimOptions, d: &FieldDimensions) -> Result<Timeline, SimError> {
        let kind = opts.trajectory;
        let start = match kind {
            // at the own half's sideline, facing into the field
            TrajectoryKind::Game => Pose {
                x: -0.25 * d.length,
                y: -d.width / 2.0,
                theta: FRAC_PI_2,
            },
            _ => first_pose(&route(kind, d, 1))
                .ok_or_else(|| SimError::new("trajectory", "route has no walk"))?,
        };
        let mut b = Builder {
            opts,
            phases: Vec::new(),
            paths: Vec::new(),
            pose: start,
            resets: Vec::new(),
        };
        if kind == TrajectoryKind::Game {
            b.game(d);
        } else if kind == TrajectoryKind::Kidnap {
            b.stand(STAND_TIME);
            match kidnap_time(opts) {
                Some(t) => {
                    // picked up at rest at exactly t: the walk is cut early
                    // enough to stop (a rest-to-rest part lasts at most two
                    // ramps longer than the time it covered) and stand
                    // STAND_TIME; a turn in place under way is completed
                    // first, which can only delay it
                    b.legs_until(&|laps| route(kind, d, laps), t);
                    b.cut_at((t - STAND_TIME - 2.0 * opts.accel_time).max(0.0));
                    let rest = (t - b.time()).max(STAND_TIME);
                    b.stand(rest);
                }
                None => {
                    b.legs(&route(kind, d, opts.laps));
                    b.stand(STAND_TIME);
                }
            }
            let post = |laps| kidnap_route(opts.kidnap_target, d, laps);
            let put_down = first_pose(&post(1))
                .ok_or_else(|| SimError::new("trajectory", "kidnap route has no walk"))?;
            b.put_down(put_down);
            // the referee's placement, when announced
            b.announce(ResetRequest::set_pose(pose2d(put_down), [0.0; 3]));
            b.stand(STAND_TIME);
            match opts.duration {
                Some(t) => b.legs_until(&post, t),
                None => b.legs(&post(opts.laps)),
            }
        } else {
            b.stand(STAND_TIME);
            match opts.duration {
                Some(t) => b.legs_until(&|laps| route(kind, d, laps), t),
                None => b.legs(&route(kind, d, opts.laps)),
            }
        }
        if let Some(t) = opts.fall_at {
            let before = b.time();
            let tail = b.cut_at(t);
            b.fall(opts.fall_heading_change);
            b.phases.extend(tail);
            // what was planned after the fall comes that much later
            let delay = b.time() - before;
            for r in b.resets.iter_mut().filter(|r| r.0 > t) {
                r.0 += delay;
            }
        }
        let route_end = b.time();
        b.stand(f64::INFINITY);

        let mut starts = Vec::with_capacity(b.phases.len());
        let mut phases = Vec::with_capacity(b.phases.len());
        let mut jumps = Vec::new();
        let mut t = 0.0;
        for p in b.phases {
            if let PhaseKind::Jump(j) = p.kind {
                jumps.push((t, j));
                continue;
            }
            starts.push(t);
            t += p.duration;
            phases.push(p);
        }
        Ok(Timeline {
            starts,
            phases,
            paths: b.paths,
            jumps,
            resets: b.resets,
            route_end,
            body_height: opts.body_height,
            bob: opts.bob_amplitude,
            sway_roll: opts.sway_roll,
            sway_pitch: opts.sway_pitch,
            sway_yaw: opts.sway_yaw,
            walk_yaw: opts.walk_yaw,
            walk_yaw_period: opts.walk_yaw_period,
            step_period: opts.step_period,
            ramp: opts.accel_time,
        })
    }

    /// The resets the situation implies (planned time, request), in time
    /// order.
    pub fn resets(&self) -> &[(f64, ResetRequest)] {
        &self.resets
    }

    /// When the route ends (the robot stands still afterwards), s.
    pub fn route_end(&self) -> f64 {
        self.route_end
    }

    /// The composition of the jumps in (t0, t1], if any.
    pub fn jump_between(&self, t0: f64, t1: f64) -> Option<Pose> {
        let i = self.jumps.partition_point(|(t, _)| *t <= t0);
        let mut out: Option<Pose> = None;
        for (t, j) in &self.jumps[i..] {
            if *t > t1 {
                break;
            }
            out = Some(match out {
                Some(o) => j.compose(&o),
                None => *j,
            });
        }
        out
    }

    /// The planned state at time `t` (s, >= 0).
    pub fn eval(&self, t: f64) -> MotionSample {
        let i = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        let phase = &self.phases[i];
        let tau = (t - self.starts[i]).max(0.0);
        let h = self.body_height;
        let level = |pose: Pose, upright| MotionSample {
            p: [pose.x, pose.y, h],
            v: [0.0; 3],
            r: so3::rot_z(pose.theta),
            ground: pose,
            upright,
        };
        match &phase.kind {
            PhaseKind::Stand { pose } => level(*pose, true),
            PhaseKind::Turn { pose, sweep } => {
                let (sigma, _) = smooth_step(tau / phase.duration);
                level(
                    Pose {
                        theta: pose.theta + sweep * sigma,
                        ..*pose
                    },
                    true,
                )
            }
            PhaseKind::Walk { path, s0, len, v } => {
                let (s, sd, sdd) = walk_profile(tau, phase.duration, *len, *v, self.ramp);
                let pt = self.paths[*path].eval(s0 + s);
                let w = PI / self.step_period;
                let sin = (w * tau).sin();
                let z = h - self.bob * (sd / v) * sin * sin;
                let zd = -self.bob * ((sdd / v) * sin * sin + (sd / v) * w * (2.0 * w * tau).sin());
                let (hs, hc) = pt.heading.sin_cos();
                // the torso's heading: along the walk, off it by the
                // omnidirectional walking's yaw (0 by default), faded in
                // and out with the walk
                let (fade, _) = smooth_step(s.min(len - s) / WALK_YAW_FADE_M);
                let phase = 2.0 * PI * t / self.walk_yaw_period;
                let heading = pt.heading + self.walk_yaw * fade * phase.sin();
                let mut r = so3::rot_z(heading);
                if self.sway_roll > 0.0 || self.sway_pitch > 0.0 || self.sway_yaw > 0.0 {
                    // torso sway about the body origin, in step with the
                    // gait (step n, from n * period, swings foot n % 2: the
                    // torso rolls over the other, stance, foot), faded with
                    // the speed as the bob:
                    // R = Rz(heading + yaw) Ry(pitch) Rx(roll)
                    let u = PI * t / self.step_period;
                    let fade = sd / v;
                    let roll = self.sway_roll * fade * u.sin();
                    let pitch = self.sway_pitch * fade * (2.0 * u).sin();
                    let yaw = -self.sway_yaw * fade * u.cos();
                    r = so3::mul(
                        &so3::rot_z(heading + yaw),
                        &so3::mul(&so3::rot_y(pitch), &so3::rot_x(roll)),
                    );
                }
                MotionSample {
                    p: [pt.pos[0], pt.pos[1], z],
                    v: [sd * hc, sd * hs, zd],
                    r,
                    ground: Pose {
                        x: pt.pos[0],
                        y: pt.pos[1],
                        theta: heading,
                    },
                    upright: true,
                }
            }
            PhaseKind::Fall { pose, rising } => {
                let (sigma, rate) = smooth_step(tau / phase.duration);
                let (beta, beta_d) = if *rising {
                    (
                        FALL_TILT * (1.0 - sigma),
                        -FALL_TILT * rate / phase.duration,
                    )
                } else {
                    (FALL_TILT * sigma, FALL_TILT * rate / phase.duration)
                };
                tilted(*pose, beta, beta_d, h)
            }
            PhaseKind::Lie { pose } => tilted(*pose, FALL_TILT, 0.0, h),
            PhaseKind::Jump(_) => level(Pose::IDENTITY, true),
        }
    }
}

/// When a kidnap is planned to happen, s: `kidnap_at`, else half the
/// duration; `None` (no duration): after the laps. Only the kidnap
/// trajectory is kidnapped.
pub(crate) fn kidnap_time(opts: &SimOptions) -> Option<f64> {
    opts.kidnap_at.or(opts.duration.map(|t| t / 2.0))
}

/// Pitched forward by `beta` about the ground point: body at pivot + Rz Ry (0, 0, h).
fn tilted(pose: Pose, beta: f64, beta_d: f64, h: f64) -> MotionSample {
    let rz = so3::rot_z(pose.theta);
    let (bs, bc) = beta.sin_cos();
    let off = so3::mul_vec(&rz, &[h * bs, 0.0, h * bc]);
    MotionSample {
        p: [pose.x + off[0], pose.y + off[1], off[2]],
        v: so3::mul_vec(&rz, &[h * bc * beta_d, 0.0, -h * bs * beta_d]),
        r: so3::mul(&rz, &so3::rot_y(beta)),
        ground: pose,
        upright: false,
    }
}

/// Where a route starts: its first point, facing along its first walk.
fn first_pose(legs: &[Leg]) -> Option<Pose> {
    legs.iter().find_map(|l| match l {
        Leg::Walk(points) if points.len() >= 2 => Some(Pose {
            x: points[0][0],
            y: points[0][1],
            theta: (points[1][1] - points[0][1]).atan2(points[1][0] - points[0][0]),
        }),
        _ => None,
    })
}

#[cfg(test)]
mod tests;

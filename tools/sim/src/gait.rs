//! Two feet alternating stance with double support; a stance foot is fixed in the world.

use crate::so3::{self, Mat3, Vec3};
use crate::timeline::{MotionSample, Timeline};
use claploc_geometry::Pose;
use rand_chacha::ChaCha8Rng;
use scenario::FootRecord;

/// What one tick of the gait did besides placing the feet.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct GaitTick {
    /// A foot landed (an impact) at this tick.
    pub landed: bool,
    /// Sum over the feet in contact of their slide in the world since the last tick, m.
    pub slide: [f64; 2],
    /// Feet in contact.
    pub contacts: u32,
}

/// The slide of a stance foot on the turf (docs/simulator-effects.md):
/// `d(t) = d_land + rho * s(u) - f * (travel of the body since landing)`,
/// `s(u) = (1 - cos(pi u)) / 2`, `u = (t - t_land) / T_stance` clamped to
/// [0, 1], `rho` drawn per stance (N(0, sigma^2) per axis).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Slide {
    rho: [f64; 2],
    t_land: f64,
    /// The random part applied so far.
    applied: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum FootState {
    /// On the ground at this world point (contact from the previous landing).
    Stance(Vec3),
    /// Lifts off `from` at `t0`, lands on `to` at `t1` (on the ground before `t0`).
    Swing {
        from: Vec3,
        to: Vec3,
        t0: f64,
        t1: f64,
    },
    /// Not on the ground (fallen): held at the nominal body-frame place.
    Limp,
}

/// The feet of the robot.
#[derive(Debug, Clone)]
pub(crate) struct Gait {
    feet: [FootState; 2],
    /// Index of the next step to plan; step n starts at n * period, moves foot n % 2.
    next_step: u64,
    period: f64,
    double_support: f64,
    spacing: f64,
    step_height: f64,
    body_height: f64,
    slip_random: f64,
    slip_backward: f64,
    /// Nominal stance of one foot: a period plus one double support, s.
    stance: f64,
    slides: [Slide; 2],
    rng: ChaCha8Rng,
    last_t: f64,
}

impl Gait {
    /// Both feet on the ground under the start pose.
    pub fn new(start: &MotionSample, opts: &crate::SimOptions, rng: ChaCha8Rng) -> Self {
        let mut g = Self {
            slip_random: opts.slip_random,
            slip_backward: opts.slip_backward,
            stance: opts.step_period * (1.0 + opts.double_support),
            slides: [Slide::default(); 2],
            rng,
            last_t: 0.0,
            feet: [FootState::Limp; 2],
            next_step: 0,
            period: opts.step_period,
            double_support: opts.double_support * opts.step_period,
            spacing: opts.foot_spacing,
            step_height: opts.step_height,
            body_height: opts.body_height,
        };
        for i in 0..2 {
            g.feet[i] = FootState::Stance(g.footprint(i, &start.ground));
            g.land(i, 0.0);
        }
        g
    }

    /// A new stance of `foot` from `t`: its random slide is drawn (only
    /// when slip is on, so that the stream is untouched otherwise).
    fn land(&mut self, foot: usize, t: f64) {
        let rho = if self.slip_random > 0.0 {
            let s = self.slip_random;
            [
                s * crate::simulator::gauss(&mut self.rng),
                s * crate::simulator::gauss(&mut self.rng),
            ]
        } else {
            [0.0; 2]
        };
        self.slides[foot] = Slide {
            rho,
            t_land: t,
            applied: [0.0; 2],
        };
    }

    fn footprint(&self, foot: usize, ground: &Pose) -> Vec3 {
        let side = if foot == 0 { 0.5 } else { -0.5 } * self.spacing;
        let p = ground.transform_point([0.0, side]);
        [p[0], p[1], 0.0]
    }

    /// Updates the feet for time `t` (the robot's planned state `now`) and
    /// writes the feet in the body frame of the true state (`r`, `p`).
    pub fn step(
        &mut self,
        t: f64,
        now: &MotionSample,
        timeline: &Timeline,
        r: &Mat3,
        p: &Vec3,
        out: &mut Vec<FootRecord>,
    ) -> GaitTick {
        let mut tick = GaitTick::default();
        let dt = t - self.last_t;
        self.last_t = t;
        if !now.upright {
            self.feet = [FootState::Limp; 2];
        } else if self.feet.contains(&FootState::Limp) {
            // back on its feet after getting up
            for i in 0..2 {
                self.feet[i] = FootState::Stance(self.footprint(i, &now.ground));
                self.land(i, t);
            }
            tick.landed = true;
        }
        while (self.next_step as f64) * self.period <= t + 1e-9 {
            let n = self.next_step;
            self.next_step += 1;
            let foot = (n % 2) as usize;
            let t0 = n as f64 * self.period + 0.5 * self.double_support;
            let t1 = (n + 1) as f64 * self.period - 0.5 * self.double_support;
            let plan = timeline.eval(t1);
            if !now.upright || !plan.upright {
                continue;
            }
            let mut to = self.footprint(foot, &plan.ground);
            // a jump before the landing (a kidnap, a referee's placement)
            // moves the feet with the body when it happens (`transform`):
            // until then the target is kept where it lies before the jump
            if let Some(j) = timeline.jump_between(t, t1) {
                let q = j.inverse_transform_point([to[0], to[1]]);
                to = [q[0], q[1], to[2]];
            }
            let from = match self.feet[foot] {
                FootState::Stance(d) => d,
                FootState::Swing { to, .. } => to,
                FootState::Limp => continue,
            };
            let moved = (to[0] - from[0]).hypot(to[1] - from[1]);
            if moved > 1e-3 {
                self.feet[foot] = FootState::Swing { from, to, t0, t1 };
            }
        }
        out.clear();
        for i in 0..2 {
            if let FootState::Swing { to, t1, .. } = self.feet[i]
                && t >= t1
            {
                self.feet[i] = FootState::Stance(to);
                self.land(i, t);
                tick.landed = true;
            }
        }
        if self.slip_random > 0.0 || self.slip_backward != 0.0 {
            for i in 0..2 {
                if let Some(d) = self.slide(i, t, dt, now) {
                    tick.slide[0] += d[0];
                    tick.slide[1] += d[1];
                }
            }
        }
        for (i, foot) in self.feet.iter_mut().enumerate() {
            if matches!(foot, FootState::Stance(_))
                || matches!(foot, FootState::Swing { t0, .. } if t < *t0)
            {
                tick.contacts += 1;
            }
            let side = if i == 0 { 0.5 } else { -0.5 } * self.spacing;
            let (contact, pos) = match *foot {
                FootState::Stance(d) => (true, to_body(r, p, &d)),
                FootState::Swing { from, t0, .. } if t < t0 => (true, to_body(r, p, &from)),
                FootState::Swing { from, to, t0, t1 } => {
                    let u = (t - t0) / (t1 - t0);
                    let s = 0.5 - 0.5 * (std::f64::consts::PI * u).cos();
                    let w = [
                        from[0] + s * (to[0] - from[0]),
                        from[1] + s * (to[1] - from[1]),
                        self.step_height * (std::f64::consts::PI * u).sin(),
                    ];
                    (false, to_body(r, p, &w))
                }
                FootState::Limp => (false, [0.0, side, -self.body_height]),
            };
            out.push(FootRecord {
                id: i as u8,
                contact,
                pos,
                cov: None,
            });
        }
        tick
    }

    /// Slides foot `i` if it is on the ground: the random part's increment
    /// to time `t` and the systematic part `-f v dt` (against the body's
    /// planned horizontal velocity). Returns the world displacement.
    fn slide(&mut self, i: usize, t: f64, dt: f64, now: &MotionSample) -> Option<[f64; 2]> {
        let point = match &mut self.feet[i] {
            FootState::Stance(d) => d,
            FootState::Swing { from, t0, .. } if t < *t0 => from,
            _ => return None,
        };
        let sl = &mut self.slides[i];
        let u = ((t - sl.t_land) / self.stance).clamp(0.0, 1.0);
        let s = 0.5 - 0.5 * (std::f64::consts::PI * u).cos();
        let mut d = [0.0; 2];
        for k in 0..2 {
            let want = sl.rho[k] * s;
            d[k] = want - sl.applied[k] - self.slip_backward * now.v[k] * dt;
            sl.applied[k] = want;
            point[k] += d[k];
        }
        Some(d)
    }

    /// Applies a world transform to the feet (the robot was carried or slipped).
    pub fn transform(&mut self, j: &Pose) {
        let tf = |d: &mut Vec3| {
            let q = j.transform_point([d[0], d[1]]);
            d[0] = q[0];
            d[1] = q[1];
        };
        for foot in &mut self.feet {
            match foot {
                FootState::Stance(d) => tf(d),
                FootState::Swing { from, to, .. } => {
                    tf(from);
                    tf(to);
                }
                FootState::Limp => {}
            }
        }
    }
}

/// `R^T (d - p)`: a world point in the body frame.
fn to_body(r: &Mat3, p: &Vec3, d: &Vec3) -> Vec3 {
    so3::mul_t_vec(r, &[d[0] - p[0], d[1] - p[1], d[2] - p[2]])
}

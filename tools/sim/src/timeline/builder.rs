//! The phases of a planned motion and the builder that lays them out
//! along a route.

use super::*;
use crate::options::SimOptions;
use crate::path::Path;
use crate::route::Leg;
use claploc_geometry::{Pose, wrap_angle};
use rt_config::{FieldDimensions, GameControllerConfig};
use shared_types::{Pose2d, ResetRequest, reset_kind};
use std::f64::consts::{FRAC_PI_2, TAU};

#[derive(Debug, Clone, PartialEq)]
pub(super) enum PhaseKind {
    Stand {
        pose: Pose,
    },
    Walk {
        path: usize,
        s0: f64,
        len: f64,
        /// cruise speed of this walk, m/s
        v: f64,
    },
    Turn {
        pose: Pose,
        sweep: f64,
    },
    /// Falling forward (`rising == false`) or getting up, pivoting about the ground point.
    Fall {
        pose: Pose,
        rising: bool,
    },
    Lie {
        pose: Pose,
    },
    /// Moved without feeling it: the world transform applied to the robot.
    Jump(Pose),
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Phase {
    pub(super) duration: f64,
    pub(super) kind: PhaseKind,
}

/// Rest-to-rest smooth step: `u - sin(2 pi u) / (2 pi)`, zero rate at both ends.
pub(super) fn smooth_step(u: f64) -> (f64, f64) {
    let u = u.clamp(0.0, 1.0);
    (u - (TAU * u).sin() / TAU, 1.0 - (TAU * u).cos())
}

pub(super) struct Builder<'a> {
    pub(super) opts: &'a SimOptions,
    pub(super) phases: Vec<Phase>,
    pub(super) paths: Vec<Path>,
    pub(super) pose: Pose,
    /// The resets the situation implies, at their planned time.
    pub(super) resets: Vec<(f64, ResetRequest)>,
}

pub(super) fn pose2d(p: Pose) -> Pose2d {
    Pose2d {
        x: p.x,
        y: p.y,
        theta: p.theta,
    }
}

impl<'a> Builder<'a> {
    pub(super) fn walk_timing(&self, len: f64) -> (f64, f64) {
        let (v, ramp) = (self.opts.speed, self.opts.accel_time);
        if len >= v * ramp {
            (v, len / v + ramp)
        } else {
            (len / ramp, 2.0 * ramp)
        }
    }

    pub(super) fn push(&mut self, duration: f64, kind: PhaseKind) {
        self.phases.push(Phase { duration, kind });
    }

    /// A reset now, when the options ask for the implied resets.
    pub(super) fn announce(&mut self, request: ResetRequest) {
        if self.opts.resets {
            let t = self.time();
            self.resets.push((t, request));
        }
    }

    /// Picked up and put down at `pose` without feeling it.
    pub(super) fn put_down(&mut self, pose: Pose) {
        self.jump(pose.compose(&self.pose.inverse()));
        self.pose = pose;
    }

    /// The scripted match of [`TrajectoryKind::Game`], from its start at
    /// the own sideline (the builder's pose).
    pub(super) fn game(&mut self, d: &FieldDimensions) {
        let (hl, hw) = (d.length / 2.0, d.width / 2.0);
        let gc = GameControllerConfig::default();
        let kickoff = Pose {
            x: -0.25 * hl,
            y: 0.0,
            theta: 0.0,
        };
        let start = self.pose;
        // INITIAL: at the sideline
        self.announce(ResetRequest::of_kind(reset_kind::OWN_HALF));
        self.stand(GAME_INITIAL_TIME);
        // READY: to the kickoff pose
        self.walk(&[[start.x, start.y], [start.x, -0.4 * hw], [kickoff.x, 0.0]]);
        self.turn(wrap_angle(kickoff.theta - self.pose.theta));
        // SET
        self.announce(ResetRequest::set_pose(pose2d(kickoff), gc.kickoff_spread));
        self.stand(GAME_SET_TIME);
        // PLAYING: into the opponent half and back
        self.walk(&[
            [kickoff.x, 0.0],
            [0.2 * hl, 0.3 * hw],
            [0.2 * hl, -0.3 * hw],
            [-0.4 * hl, -0.3 * hw],
        ]);
        self.stand(STAND_TIME);
        // a penalty: on the nearer sideline beside the own penalty mark,
        // facing into the field, until it ends
        let x = -(hl - d.penalty_mark_distance);
        let side = if self.pose.y >= 0.0 { 1.0 } else { -1.0 };
        self.put_down(Pose {
            x,
            y: side * hw,
            theta: -side * FRAC_PI_2,
        });
        self.stand(GAME_PENALTY_TIME);
        let sidelines = [
            Pose2d {
                x,
                y: hw,
                theta: -FRAC_PI_2,
            },
            Pose2d {
                x,
                y: -hw,
                theta: FRAC_PI_2,
            },
        ];
        self.announce(ResetRequest::candidates(
            &sidelines,
            gc.penalty_return_spread,
        ));
        self.walk(&[[x, side * hw], [x, side * 0.3 * hw], [-0.3 * hl, 0.0]]);
        self.stand(STAND_TIME);
        // half time: the teams change ends; the own half is x < 0 in
        // either half, the robot starts from its other sideline
        self.put_down(Pose {
            x: start.x,
            y: -start.y,
            theta: -start.theta,
        });
        self.announce(ResetRequest::of_kind(reset_kind::OWN_HALF));
        self.stand(GAME_INITIAL_TIME);
        self.walk(&[[start.x, -start.y], [start.x, 0.4 * hw], [kickoff.x, 0.0]]);
        self.turn(wrap_angle(kickoff.theta - self.pose.theta));
    }

    pub(super) fn stand(&mut self, duration: f64) {
        self.push(duration, PhaseKind::Stand { pose: self.pose });
    }

    pub(super) fn turn(&mut self, sweep: f64) {
        if sweep.abs() < 1e-12 {
            return;
        }
        let duration = 2.0 * sweep.abs() / self.opts.turn_rate;
        self.push(
            duration,
            PhaseKind::Turn {
                pose: self.pose,
                sweep,
            },
        );
        self.pose.theta += sweep;
    }

    pub(super) fn walk(&mut self, points: &[[f64; 2]]) {
        let path = Path::rounded(points, self.opts.corner_radius);
        if path.length() < 1e-9 {
            return;
        }
        let start = path.eval(0.0);
        self.turn(wrap_angle(start.heading - self.pose.theta));
        let len = path.length();
        self.paths.push(path);
        self.walk_part(self.paths.len() - 1, 0.0, len);
    }

    pub(super) fn walk_part(&mut self, path: usize, s0: f64, len: f64) {
        if len < 1e-9 {
            return;
        }
        let (v, duration) = self.walk_timing(len);
        self.push(duration, PhaseKind::Walk { path, s0, len, v });
        let end = self.paths[path].eval(s0 + len);
        self.pose = Pose {
            x: end.pos[0],
            y: end.pos[1],
            theta: end.heading,
        };
    }

    pub(super) fn legs(&mut self, legs: &[Leg]) {
        for leg in legs {
            match leg {
                Leg::Walk(points) => self.walk(points),
                Leg::Turn(sweep) => self.turn(*sweep),
            }
        }
    }

    pub(super) fn time(&self) -> f64 {
        self.phases.iter().map(|p| p.duration).sum()
    }

    /// Legs repeated until the builder's time reaches `until`.
    pub(super) fn legs_until(&mut self, make: &dyn Fn(u32) -> Vec<Leg>, until: f64) {
        let lap_time = {
            let mut b = Builder {
                opts: self.opts,
                phases: Vec::new(),
                paths: Vec::new(),
                pose: self.pose,
                resets: Vec::new(),
            };
            b.legs(&make(1));
            b.time().max(1.0)
        };
        let laps = ((until - self.time()).max(0.0) / lap_time).ceil() as u32 + 1;
        self.legs(&make(laps));
    }

    /// Moves the robot without it feeling it.
    pub(super) fn jump(&mut self, j: Pose) {
        self.push(0.0, PhaseKind::Jump(j));
        self.pose = j.compose(&self.pose);
    }

    /// Cuts the phases at time `t`: a walk or stand containing `t` is split
    /// there (both parts rest to rest), a turn is completed first. Returns the
    /// phases after the cut; the builder's pose is the pose at the cut.
    pub(super) fn cut_at(&mut self, t: f64) -> Vec<Phase> {
        let mut t0 = 0.0;
        let mut i = 0;
        while i < self.phases.len() && t0 + self.phases[i].duration <= t {
            t0 += self.phases[i].duration;
            i += 1;
        }
        if i == self.phases.len() {
            return Vec::new();
        }
        let mut tail = self.phases.split_off(i);
        let phase = tail.remove(0);
        self.pose = self.pose_before(i);
        let tau = t - t0;
        match phase.kind {
            PhaseKind::Walk { path, s0, len, v } => {
                let (s, _, _) = walk_profile(tau, phase.duration, len, v, self.opts.accel_time);
                self.walk_part(path, s0, s);
                let after = self.pose;
                let mut rest = Builder {
                    opts: self.opts,
                    phases: Vec::new(),
                    paths: std::mem::take(&mut self.paths),
                    pose: after,
                    resets: Vec::new(),
                };
                rest.walk_part(path, s0 + s, len - s);
                self.paths = rest.paths;
                rest.phases.extend(tail);
                self.pose = after;
                rest.phases
            }
            PhaseKind::Stand { pose } => {
                self.push(tau, PhaseKind::Stand { pose });
                tail.insert(
                    0,
                    Phase {
                        duration: phase.duration - tau,
                        kind: PhaseKind::Stand { pose },
                    },
                );
                tail
            }
            kind => {
                self.phases.push(Phase {
                    duration: phase.duration,
                    kind,
                });
                self.pose = self.pose_before(self.phases.len());
                tail
            }
        }
    }

    /// The ground pose at the start of phase `i` (the end of phase `i - 1`).
    pub(super) fn pose_before(&self, i: usize) -> Pose {
        let mut pose = self.start_pose();
        for p in &self.phases[..i] {
            pose = match &p.kind {
                PhaseKind::Stand { pose }
                | PhaseKind::Fall { pose, .. }
                | PhaseKind::Lie { pose } => *pose,
                PhaseKind::Turn { pose, sweep } => Pose {
                    theta: pose.theta + sweep,
                    ..*pose
                },
                PhaseKind::Walk { path, s0, len, .. } => {
                    let e = self.paths[*path].eval(s0 + len);
                    Pose {
                        x: e.pos[0],
                        y: e.pos[1],
                        theta: e.heading,
                    }
                }
                PhaseKind::Jump(j) => j.compose(&pose),
            };
        }
        pose
    }

    pub(super) fn start_pose(&self) -> Pose {
        match self.phases.first().map(|p| &p.kind) {
            Some(PhaseKind::Stand { pose }) => *pose,
            _ => self.pose,
        }
    }

    /// Falls forward at the current pose, lies, slips by `heading_change`
    /// (unfelt), gets up and turns back to the heading it had.
    pub(super) fn fall(&mut self, heading_change: f64) {
        let pose = self.pose;
        let lie = self.opts.lie_duration;
        self.push(
            FALL_TIME,
            PhaseKind::Fall {
                pose,
                rising: false,
            },
        );
        self.push(lie / 2.0, PhaseKind::Lie { pose });
        // rotation about the ground point: x' = c + R (x - c)
        let (s, c) = heading_change.sin_cos();
        let slip = Pose {
            x: pose.x - (c * pose.x - s * pose.y),
            y: pose.y - (s * pose.x + c * pose.y),
            theta: heading_change,
        };
        self.jump(slip);
        let down = self.pose;
        self.push(lie / 2.0, PhaseKind::Lie { pose: down });
        self.push(
            GET_UP_TIME,
            PhaseKind::Fall {
                pose: down,
                rising: true,
            },
        );
        self.turn(-heading_change);
    }
}

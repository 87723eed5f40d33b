//! `[gamecontroller]`: the GameController listener (`claploc
//! gamecontroller`): which broadcast it reads, whose robot this is, and the
//! poses the game gives.

use crate::error::Validator;
use crate::intake::Cidr;
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;

/// Which league's packet layout the GameController sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GameControllerProtocol {
    /// The Humanoid League's `HlRoboCupGameControlData`, version 12.
    Hl,
    /// The Standard Platform League's `RoboCupGameControlData`, version 15.
    Spl,
}

/// `[gamecontroller]`: the GameController listener.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GameControllerConfig {
    /// `claploc run` starts the listener beside the services (as the
    /// process `gamecontroller`, supervised like them). Default false: run
    /// it by hand or as a unit of its own.
    pub enabled: bool,
    /// Local address (`IP:PORT`) the listener binds. Default
    /// `"0.0.0.0:3838"` (the GameController's broadcast port).
    pub bind: String,
    /// Senders accepted: IPs or CIDRs; others are dropped and counted.
    /// Default any IPv4 and IPv6 sender (the referee's computer is not
    /// known in advance).
    pub allow: Vec<String>,
    /// The packet layout: `hl` (Humanoid League, version 12) or `spl`
    /// (Standard Platform League, version 15). Default `hl`.
    pub protocol: GameControllerProtocol,
    /// This robot's team number (1-255); 0: not configured (the listener
    /// does not start). Default 0.
    pub team: u8,
    /// This robot's player number (from 1). Default 1.
    pub player: u8,
    /// Field-frame x of the sideline poses a robot returns to after a
    /// penalty (beside the own penalty mark), m; absent: the own penalty
    /// mark's x of the field, `-(length / 2 - penalty_mark_distance)`.
    /// Default absent.
    pub penalty_return_x: Option<f64>,
    /// Standard deviations of the penalty return poses (m, m, rad).
    /// Default [0.2, 0.2, 0.15].
    pub penalty_return_spread: [f64; 3],
    /// This player's kickoff pose when its team kicks off, field frame
    /// (x, y, theta); the SET reset. Absent: no reset at SET. Default absent.
    pub kickoff_pose: Option<[f64; 3]>,
    /// This player's kickoff pose when the other team kicks off; absent:
    /// `kickoff_pose`. Default absent.
    pub kickoff_pose_defending: Option<[f64; 3]>,
    /// Standard deviations of the kickoff poses (m, m, rad). Default
    /// [0.3, 0.3, 0.2].
    pub kickoff_spread: [f64; 3],
    /// Packets in a row with an old or repeated packet number before the
    /// sender counts as restarted (a restarted GameController counts from
    /// 0 again) and its packet is accepted. Default 5.
    pub resync_after: u32,
}

impl Default for GameControllerConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            bind: "0.0.0.0:3838".into(),
            allow: vec!["0.0.0.0/0".into(), "::/0".into()],
            protocol: GameControllerProtocol::Hl,
            team: 0,
            player: 1,
            penalty_return_x: None,
            penalty_return_spread: [0.2, 0.2, 0.15],
            kickoff_pose: None,
            kickoff_pose_defending: None,
            kickoff_spread: [0.3, 0.3, 0.2],
            resync_after: 5,
        }
    }
}

impl GameControllerConfig {
    /// The parsed `allow` list (entries that do not parse are left out;
    /// [`crate::Config::validate`] reports them).
    pub fn allow_list(&self) -> Vec<Cidr> {
        self.allow
            .iter()
            .filter_map(|s| Cidr::parse(s).ok())
            .collect()
    }

    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            !self.enabled || self.team != 0,
            "gamecontroller.enabled",
            "the listener is enabled but gamecontroller.team is not set (0)",
        );
        v.check(
            self.bind.parse::<SocketAddr>().is_ok(),
            "gamecontroller.bind",
            &format!("{:?} is not an IP:PORT address", self.bind),
        );
        for a in &self.allow {
            if let Err(e) = Cidr::parse(a) {
                v.check(false, "gamecontroller.allow", &e);
            }
        }
        v.count_in_range("gamecontroller.player", self.player as usize, 1, 20);
        if let Some(x) = self.penalty_return_x {
            v.finite("gamecontroller.penalty_return_x", x);
        }
        for (key, s) in [
            (
                "gamecontroller.penalty_return_spread",
                self.penalty_return_spread,
            ),
            ("gamecontroller.kickoff_spread", self.kickoff_spread),
        ] {
            v.check(
                s.iter().all(|x| x.is_finite() && *x >= 0.0),
                key,
                "must be three finite, non-negative numbers",
            );
        }
        for (key, p) in [
            ("gamecontroller.kickoff_pose", self.kickoff_pose),
            (
                "gamecontroller.kickoff_pose_defending",
                self.kickoff_pose_defending,
            ),
        ] {
            if let Some(p) = p {
                v.check(
                    p.iter().all(|x| x.is_finite()),
                    key,
                    "must be three finite numbers",
                );
            }
        }
        v.count_in_range(
            "gamecontroller.resync_after",
            self.resync_after as usize,
            1,
            1000,
        );
    }
}

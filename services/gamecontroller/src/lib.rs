//! The GameController in a match: its UDP broadcast parsed and validated
//! ([`parse`]), and the game turned into resets ([`GameTracker`]).
//!
//! Pure and deterministic: bytes in, a [`ResetRequest`] (or nothing) out;
//! the socket, the allow-list and the publishing are the listener's
//! (`claploc gamecontroller`).
//!
//! # The packet
//!
//! The Humanoid League's `HlRoboCupGameControlData` (header `"RGme"`,
//! `HL_GAMECONTROLLER_STRUCT_VERSION` 12, 688 bytes, little endian) from
//! `RoboCupGameControlData.h` of the league's GameController, and the
//! SPL's `RoboCupGameControlData` (`GAMECONTROLLER_STRUCT_VERSION` 15, 118
//! bytes). The offsets are in [`hl`] and [`spl`]. A packet is used only
//! when its header, version and size are right, the configured team is one
//! of its two teams, its state is known, the player number is within the
//! league's players, and its packet number is newer than the last one's
//! (with wrap-around; [`GameControllerConfig::resync_after`] old ones in a
//! row count as a restarted GameController). Every other packet is dropped
//! and counted by [`DropReason`].
//!
//! # The game as resets
//!
//! The field frame is claploc's: +x towards the opponent goal, so the own
//! half is x < 0 whichever end of the field the team defends. A change of
//! halves (the teams change ends) therefore moves the own half to the
//! other physical end, and with it the prior: the robot is carried over and
//! starts again from its own half.
//!
//! | the game | reset |
//! |---|---|
//! | INITIAL entered (the start of a half, a timeout), or the first packet seen in INITIAL or READY | `OWN_HALF` |
//! | the halves change (`firstHalf` flips) outside PLAYING | `OWN_HALF` |
//! | the robot's penalty ends (its penalty becomes `PENALTY_NONE`; not in INITIAL or FINISHED) | `SET_POSE` to two candidates: the sidelines beside the own penalty mark, facing into the field |
//! | SET entered, kickoff poses configured, not in a penalty shoot-out | `SET_POSE` to the kickoff pose of the kicking or the defending side |
//! | READY entered from INITIAL, or after a goal; PLAYING; FINISHED | nothing |
//!
//! While the robot is penalized nothing is sent but the end of its penalty.
//! READY from INITIAL sends nothing: INITIAL did, and what the robot saw
//! standing at the sideline since is kept. READY after a goal sends
//! nothing: the robot may be anywhere, and its track is right.

#![warn(missing_docs)]

use rt_config::{FieldDimensions, GameControllerConfig, GameControllerProtocol};
use shared_types::{Pose2d, ResetRequest, reset_kind};

/// The packets' header.
pub const HEADER: &[u8; 4] = b"RGme";

/// Game states (`STATE_*`), the same in both leagues.
pub mod state {
    /// Robots stand at the sideline.
    pub const INITIAL: u8 = 0;
    /// Robots walk to their kickoff positions.
    pub const READY: u8 = 1;
    /// Robots stand at their kickoff positions.
    pub const SET: u8 = 2;
    /// The game runs.
    pub const PLAYING: u8 = 3;
    /// The half is over.
    pub const FINISHED: u8 = 4;

    /// The state's name.
    pub fn name(s: u8) -> &'static str {
        match s {
            INITIAL => "INITIAL",
            READY => "READY",
            SET => "SET",
            PLAYING => "PLAYING",
            FINISHED => "FINISHED",
            _ => "unknown",
        }
    }
}

/// `PENALTY_NONE`: not penalized.
pub const PENALTY_NONE: u8 = 0;

/// The Humanoid League's `HlRoboCupGameControlData`, version 12: offsets.
pub mod hl {
    /// `HL_GAMECONTROLLER_STRUCT_VERSION`.
    pub const VERSION: u16 = 12;
    /// `HL_MAX_NUM_PLAYERS`.
    pub const MAX_PLAYERS: usize = 11;
    /// `SPL_COACH_MESSAGE_SIZE` (SPLCoachMessage.h).
    pub const COACH_MESSAGE_SIZE: usize = 253;
    /// `uint16_t version` at 4.
    pub const VERSION_AT: usize = 4;
    /// `uint8_t packetNumber`.
    pub const PACKET_NUMBER_AT: usize = 6;
    /// `uint8_t playersPerTeam`.
    pub const PLAYERS_PER_TEAM_AT: usize = 7;
    /// `uint8_t state`.
    pub const STATE_AT: usize = 9;
    /// `uint8_t firstHalf`.
    pub const FIRST_HALF_AT: usize = 10;
    /// `uint8_t kickOffTeam`.
    pub const KICK_OFF_TEAM_AT: usize = 11;
    /// `uint8_t secondaryState`.
    pub const SECONDARY_STATE_AT: usize = 12;
    /// `STATE2_PENALTYSHOOT`.
    pub const STATE2_PENALTYSHOOT: u8 = 1;
    /// `struct HlTeamInfo teams[2]`.
    pub const TEAMS_AT: usize = 24;
    /// `HlRobotInfo`: penalty, secsTillUnpenalised, numberOfWarnings,
    /// yellowCardCount, redCardCount, goalKeeper.
    pub const ROBOT_SIZE: usize = 6;
    /// `HlTeamInfo.players` within the team: after teamNumber,
    /// fieldPlayerColour, score, penaltyShot, singleShots (u16),
    /// coachSequence, coachMessage and the coach.
    pub const PLAYERS_IN_TEAM_AT: usize = 7 + COACH_MESSAGE_SIZE + ROBOT_SIZE;
    /// `sizeof(HlTeamInfo)`.
    pub const TEAM_SIZE: usize = PLAYERS_IN_TEAM_AT + ROBOT_SIZE * MAX_PLAYERS;
    /// `sizeof(HlRoboCupGameControlData)`.
    pub const SIZE: usize = TEAMS_AT + 2 * TEAM_SIZE;
    const _: () = assert!(TEAM_SIZE == 332 && SIZE == 688);
}

/// The SPL's `RoboCupGameControlData`, version 15: offsets.
pub mod spl {
    /// `GAMECONTROLLER_STRUCT_VERSION`.
    pub const VERSION: u8 = 15;
    /// `MAX_NUM_PLAYERS`.
    pub const MAX_PLAYERS: usize = 20;
    /// `uint8_t version` at 4.
    pub const VERSION_AT: usize = 4;
    /// `uint8_t packetNumber`.
    pub const PACKET_NUMBER_AT: usize = 5;
    /// `uint8_t playersPerTeam`.
    pub const PLAYERS_PER_TEAM_AT: usize = 6;
    /// `uint8_t gamePhase`.
    pub const GAME_PHASE_AT: usize = 9;
    /// `GAME_PHASE_PENALTYSHOOT`.
    pub const GAME_PHASE_PENALTYSHOOT: u8 = 1;
    /// `uint8_t state`.
    pub const STATE_AT: usize = 10;
    /// `uint8_t firstHalf`.
    pub const FIRST_HALF_AT: usize = 12;
    /// `uint8_t kickingTeam`.
    pub const KICKING_TEAM_AT: usize = 13;
    /// `struct TeamInfo teams[2]`.
    pub const TEAMS_AT: usize = 18;
    /// `RobotInfo`: penalty, secsTillUnpenalised.
    pub const ROBOT_SIZE: usize = 2;
    /// `TeamInfo.players` within the team: after teamNumber,
    /// fieldPlayerColour, goalkeeperColour, goalkeeper, score, penaltyShot,
    /// singleShots (u16) and messageBudget (u16).
    pub const PLAYERS_IN_TEAM_AT: usize = 10;
    /// `sizeof(TeamInfo)`.
    pub const TEAM_SIZE: usize = PLAYERS_IN_TEAM_AT + ROBOT_SIZE * MAX_PLAYERS;
    /// `sizeof(RoboCupGameControlData)`.
    pub const SIZE: usize = TEAMS_AT + 2 * TEAM_SIZE;
    const _: () = assert!(TEAM_SIZE == 50 && SIZE == 118);
}

shared_types::reject_reasons! {
    /// Why a packet was dropped. Its code is its index in the listener's
    /// `Health::rejected`; its name is the variant's in snake_case.
    pub enum DropReason {
        /// The sender is not in `gamecontroller.allow`.
        NotAllowed,
        /// Shorter than the layout.
        Short,
        /// Longer than the layout.
        Long,
        /// The header is not `"RGme"`.
        BadHeader,
        /// Another version than the configured league's.
        WrongVersion,
        /// Neither team is the configured team.
        WrongTeam,
        /// The configured player number is beyond the league's players.
        WrongPlayer,
        /// A state the protocol does not define.
        UnknownState,
        /// The packet number is the last one's (a duplicate) or older.
        StalePacket,
    }
}

/// Drops counted by [`DropReason`].
pub type DropCounters = shared_types::reject::Counters<DropReason>;

/// What a valid packet says about the game and this robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Game {
    /// `packetNumber`.
    pub packet_number: u8,
    /// One of [`state`].
    pub state: u8,
    /// `firstHalf` is 1.
    pub first_half: bool,
    /// The team number of the team to kick off (255: dropped ball).
    pub kicking_team: u8,
    /// A penalty shoot-out is on.
    pub penalty_shootout: bool,
    /// 0 or 1: which of the packet's teams is ours.
    pub team_index: u8,
    /// This robot's penalty (`PENALTY_NONE` when it plays).
    pub penalty: u8,
}

/// A packet of `protocol` for `team` and `player`, validated (module doc);
/// the packet number is checked by the [`GameTracker`].
pub fn parse(
    bytes: &[u8],
    protocol: GameControllerProtocol,
    team: u8,
    player: u8,
) -> Result<Game, DropReason> {
    let size = match protocol {
        GameControllerProtocol::Hl => hl::SIZE,
        GameControllerProtocol::Spl => spl::SIZE,
    };
    let version_end = match protocol {
        GameControllerProtocol::Hl => hl::VERSION_AT + 2,
        GameControllerProtocol::Spl => spl::VERSION_AT + 1,
    };
    if bytes.len() < version_end {
        return Err(DropReason::Short);
    }
    if &bytes[..4] != HEADER {
        return Err(DropReason::BadHeader);
    }
    // the version before the size: a packet of another version has another size
    let version_ok = match protocol {
        GameControllerProtocol::Hl => {
            u16::from_le_bytes([bytes[hl::VERSION_AT], bytes[hl::VERSION_AT + 1]]) == hl::VERSION
        }
        GameControllerProtocol::Spl => bytes[spl::VERSION_AT] == spl::VERSION,
    };
    if !version_ok {
        return Err(DropReason::WrongVersion);
    }
    if bytes.len() < size {
        return Err(DropReason::Short);
    }
    if bytes.len() > size {
        return Err(DropReason::Long);
    }
    let (packet_number, state, first_half, kicking_team, shootout, teams_at, team_size) =
        match protocol {
            GameControllerProtocol::Hl => (
                bytes[hl::PACKET_NUMBER_AT],
                bytes[hl::STATE_AT],
                bytes[hl::FIRST_HALF_AT],
                bytes[hl::KICK_OFF_TEAM_AT],
                bytes[hl::SECONDARY_STATE_AT] == hl::STATE2_PENALTYSHOOT,
                hl::TEAMS_AT,
                hl::TEAM_SIZE,
            ),
            GameControllerProtocol::Spl => (
                bytes[spl::PACKET_NUMBER_AT],
                bytes[spl::STATE_AT],
                bytes[spl::FIRST_HALF_AT],
                bytes[spl::KICKING_TEAM_AT],
                bytes[spl::GAME_PHASE_AT] == spl::GAME_PHASE_PENALTYSHOOT,
                spl::TEAMS_AT,
                spl::TEAM_SIZE,
            ),
        };
    let team_index = (0..2u8)
        .find(|i| bytes[teams_at + *i as usize * team_size] == team)
        .ok_or(DropReason::WrongTeam)?;
    let (max_players, players_at, robot_size) = match protocol {
        GameControllerProtocol::Hl => (hl::MAX_PLAYERS, hl::PLAYERS_IN_TEAM_AT, hl::ROBOT_SIZE),
        GameControllerProtocol::Spl => (spl::MAX_PLAYERS, spl::PLAYERS_IN_TEAM_AT, spl::ROBOT_SIZE),
    };
    if player == 0 || player as usize > max_players {
        return Err(DropReason::WrongPlayer);
    }
    if state > state::FINISHED {
        return Err(DropReason::UnknownState);
    }
    let robot = teams_at
        + team_index as usize * team_size
        + players_at
        + (player as usize - 1) * robot_size;
    Ok(Game {
        packet_number,
        state,
        first_half: first_half != 0,
        kicking_team,
        penalty_shootout: shootout,
        team_index,
        penalty: bytes[robot],
    })
}

/// A reset the game asks for, and why (for the listener's log).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GameReset {
    /// The request to publish.
    pub request: ResetRequest,
    /// What in the game caused it.
    pub why: &'static str,
}

/// The game state to resets policy (module doc), one packet at a time.
pub struct GameTracker {
    protocol: GameControllerProtocol,
    team: u8,
    player: u8,
    resync_after: u32,
    penalty_poses: [Pose2d; 2],
    penalty_spread: [f64; 3],
    kickoff: Option<Pose2d>,
    kickoff_defending: Option<Pose2d>,
    kickoff_spread: [f64; 3],
    last: Option<Game>,
    stale_in_row: u32,
    counters: DropCounters,
}

fn pose(p: [f64; 3]) -> Pose2d {
    Pose2d {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

impl GameTracker {
    /// A tracker for the config's team, player and poses on `field`.
    pub fn new(config: &GameControllerConfig, field: &FieldDimensions) -> Self {
        let x = config
            .penalty_return_x
            .unwrap_or(-(field.length / 2.0 - field.penalty_mark_distance));
        let w = field.width / 2.0;
        let half_pi = core::f64::consts::FRAC_PI_2;
        Self {
            protocol: config.protocol,
            team: config.team,
            player: config.player,
            resync_after: config.resync_after,
            // facing into the field from either sideline
            penalty_poses: [
                Pose2d {
                    x,
                    y: w,
                    theta: -half_pi,
                },
                Pose2d {
                    x,
                    y: -w,
                    theta: half_pi,
                },
            ],
            penalty_spread: config.penalty_return_spread,
            kickoff: config.kickoff_pose.map(pose),
            kickoff_defending: config
                .kickoff_pose_defending
                .or(config.kickoff_pose)
                .map(pose),
            kickoff_spread: config.kickoff_spread,
            last: None,
            stale_in_row: 0,
            counters: DropCounters::default(),
        }
    }

    /// Drops by reason since construction.
    pub fn counters(&self) -> &DropCounters {
        &self.counters
    }

    /// Counts a drop the listener decided (a sender not allowed).
    pub fn count(&mut self, reason: DropReason) {
        self.counters.count(reason);
    }

    /// The two sideline poses of a penalty return.
    pub fn penalty_poses(&self) -> [Pose2d; 2] {
        self.penalty_poses
    }

    /// The last valid packet's game.
    pub fn game(&self) -> Option<&Game> {
        self.last.as_ref()
    }

    /// One datagram: `Ok(Some)` with the reset it asks for, `Ok(None)` when
    /// valid but no reset is due, `Err` when dropped (counted).
    pub fn packet(&mut self, bytes: &[u8]) -> Result<Option<GameReset>, DropReason> {
        let game = match parse(bytes, self.protocol, self.team, self.player) {
            Ok(g) => g,
            Err(r) => {
                self.counters.count(r);
                return Err(r);
            }
        };
        if let Some(last) = &self.last {
            // newer with wrap-around: 1..=127 ahead
            let ahead = game.packet_number.wrapping_sub(last.packet_number);
            if ahead == 0 || ahead > 127 {
                self.stale_in_row += 1;
                if self.stale_in_row < self.resync_after {
                    self.counters.count(DropReason::StalePacket);
                    return Err(DropReason::StalePacket);
                }
            }
        }
        self.stale_in_row = 0;
        let reset = self.step(&game);
        self.last = Some(game);
        Ok(reset)
    }

    fn step(&self, g: &Game) -> Option<GameReset> {
        let own_half = |why| {
            Some(GameReset {
                request: ResetRequest::of_kind(reset_kind::OWN_HALF),
                why,
            })
        };
        let Some(last) = &self.last else {
            // the first packet: the robot was just started
            return match (g.penalty, g.state) {
                (PENALTY_NONE, state::INITIAL) => own_half("first packet, INITIAL"),
                (PENALTY_NONE, state::READY) => own_half("first packet, READY"),
                _ => None,
            };
        };
        if last.penalty != PENALTY_NONE && g.penalty == PENALTY_NONE {
            return match g.state {
                state::INITIAL => own_half("penalty ended in INITIAL"),
                state::FINISHED => None,
                _ => Some(GameReset {
                    request: ResetRequest::candidates(&self.penalty_poses, self.penalty_spread),
                    why: "penalty ended: back at the sideline beside the penalty mark",
                }),
            };
        }
        if g.penalty != PENALTY_NONE {
            return None;
        }
        if g.first_half != last.first_half && g.state != state::PLAYING {
            return own_half("the halves changed");
        }
        if g.state == last.state {
            return None;
        }
        match g.state {
            state::INITIAL => own_half("INITIAL"),
            state::SET if !g.penalty_shootout => {
                let ours = g.kicking_team == self.team;
                let p = if ours {
                    self.kickoff
                } else {
                    self.kickoff_defending
                }?;
                Some(GameReset {
                    request: ResetRequest::set_pose(p, self.kickoff_spread),
                    why: if ours {
                        "SET: our kickoff pose"
                    } else {
                        "SET: the defending kickoff pose"
                    },
                })
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;

//! The parser on packets built from the header's byte layout, and a game
//! played through the tracker.

use super::*;

const TEAM: u8 = 23;
const OTHER: u8 = 7;
const PLAYER: u8 = 3;

/// An HL packet (version 12) built byte by byte from
/// `HlRoboCupGameControlData` (not from the parser's constants).
#[derive(Clone, Copy)]
struct Hl {
    packet_number: u8,
    state: u8,
    first_half: bool,
    kick_off_team: u8,
    secondary_state: u8,
    teams: [u8; 2],
    /// Penalty of our player (in whichever slot holds our team).
    penalty: u8,
}

impl Hl {
    fn new() -> Self {
        Hl {
            packet_number: 0,
            state: state::INITIAL,
            first_half: true,
            kick_off_team: TEAM,
            secondary_state: 0,
            teams: [TEAM, OTHER],
            penalty: 0,
        }
    }

    fn bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(b"RGme");
        b.extend_from_slice(&12u16.to_le_bytes());
        b.push(self.packet_number);
        b.push(4); // playersPerTeam
        b.push(0); // gameType
        b.push(self.state);
        b.push(self.first_half as u8);
        b.push(self.kick_off_team);
        b.push(self.secondary_state);
        b.extend_from_slice(&[0; 4]); // secondaryStateInfo
        b.push(0); // dropInTeam
        b.extend_from_slice(&0xffffu16.to_le_bytes()); // dropInTime
        b.extend_from_slice(&300u16.to_le_bytes()); // secsRemaining
        b.extend_from_slice(&0u16.to_le_bytes()); // secondaryTime
        assert_eq!(b.len(), 24);
        for team in self.teams {
            b.extend_from_slice(&[team, 0, 0, 0]); // number, colour, score, penaltyShot
            b.extend_from_slice(&0u16.to_le_bytes()); // singleShots
            b.push(0); // coachSequence
            b.extend_from_slice(&[0; 253]); // coachMessage
            b.extend_from_slice(&[0; 6]); // coach
            for p in 1..=11u8 {
                let penalty = if team == TEAM && p == PLAYER {
                    self.penalty
                } else {
                    0
                };
                b.extend_from_slice(&[penalty, 0, 0, 0, 0, 0]);
            }
        }
        b
    }
}

/// An SPL packet (version 15) from `RoboCupGameControlData`.
fn spl_bytes(packet_number: u8, state: u8, penalty: u8) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(b"RGme");
    b.extend_from_slice(&[15, packet_number, 5, 0, 0, 0, state, 0, 1, TEAM]);
    b.extend_from_slice(&600i16.to_le_bytes());
    b.extend_from_slice(&0i16.to_le_bytes());
    assert_eq!(b.len(), 18);
    for team in [OTHER, TEAM] {
        b.extend_from_slice(&[team, 0, 1, 1, 0, 0]);
        b.extend_from_slice(&0u16.to_le_bytes());
        b.extend_from_slice(&1200u16.to_le_bytes());
        for p in 1..=20u8 {
            let pen = if team == TEAM && p == PLAYER {
                penalty
            } else {
                0
            };
            b.extend_from_slice(&[pen, 0]);
        }
    }
    b
}

fn config() -> GameControllerConfig {
    GameControllerConfig {
        team: TEAM,
        player: PLAYER,
        ..GameControllerConfig::default()
    }
}

fn kid_size() -> FieldDimensions {
    FieldDimensions::preset("kid-size").unwrap()
}

#[test]
fn the_layouts_have_the_headers_sizes() {
    assert_eq!(Hl::new().bytes().len(), hl::SIZE);
    assert_eq!(spl_bytes(0, 0, 0).len(), spl::SIZE);
}

#[test]
fn a_valid_packet_says_the_state_and_our_penalty() {
    let mut p = Hl::new();
    p.state = state::SET;
    p.first_half = false;
    p.penalty = 34;
    p.teams = [OTHER, TEAM];
    p.packet_number = 200;
    let g = parse(&p.bytes(), GameControllerProtocol::Hl, TEAM, PLAYER).unwrap();
    assert_eq!(
        g,
        Game {
            packet_number: 200,
            state: state::SET,
            first_half: false,
            kicking_team: TEAM,
            penalty_shootout: false,
            team_index: 1,
            penalty: 34,
        }
    );
    let g = parse(
        &spl_bytes(9, state::PLAYING, 5),
        GameControllerProtocol::Spl,
        TEAM,
        PLAYER,
    )
    .unwrap();
    assert_eq!(
        (g.packet_number, g.state, g.team_index, g.penalty),
        (9, 3, 1, 5)
    );
    assert!(g.first_half);
}

#[test]
fn hostile_packets_are_dropped_with_their_reason() {
    let good = Hl::new().bytes();
    let hl = |b: &[u8]| parse(b, GameControllerProtocol::Hl, TEAM, PLAYER).unwrap_err();
    assert_eq!(hl(&good[..good.len() - 1]), DropReason::Short);
    assert_eq!(hl(&good[..3]), DropReason::Short);
    assert_eq!(hl(&[]), DropReason::Short);
    let mut long = good.clone();
    long.push(0);
    assert_eq!(hl(&long), DropReason::Long);
    let mut header = good.clone();
    header[0] = b'X';
    assert_eq!(hl(&header), DropReason::BadHeader);
    let mut version = good.clone();
    version[4] = 11;
    assert_eq!(hl(&version), DropReason::WrongVersion);
    // an SPL packet to an HL listener: wrong version
    assert_eq!(hl(&spl_bytes(1, 0, 0)), DropReason::WrongVersion);
    let mut team = Hl::new();
    team.teams = [OTHER, OTHER + 1];
    assert_eq!(hl(&team.bytes()), DropReason::WrongTeam);
    let mut st = Hl::new();
    st.state = 9;
    assert_eq!(hl(&st.bytes()), DropReason::UnknownState);
    assert_eq!(
        parse(&good, GameControllerProtocol::Hl, TEAM, 12).unwrap_err(),
        DropReason::WrongPlayer
    );
    assert_eq!(
        parse(&good, GameControllerProtocol::Spl, TEAM, PLAYER).unwrap_err(),
        DropReason::WrongVersion
    );
}

#[test]
fn stale_and_duplicate_packets_are_dropped_until_the_sender_restarted() {
    let mut t = GameTracker::new(&config(), &kid_size());
    let mut p = Hl::new();
    p.packet_number = 250;
    assert!(t.packet(&p.bytes()).is_ok());
    // duplicate, then older
    assert_eq!(t.packet(&p.bytes()), Err(DropReason::StalePacket));
    p.packet_number = 200;
    assert_eq!(t.packet(&p.bytes()), Err(DropReason::StalePacket));
    // wrap-around is newer
    p.packet_number = 3;
    assert!(t.packet(&p.bytes()).is_ok());
    // a restarted GameController counts from 0 again: after resync_after
    // old packets in a row its packets are taken
    let mut taken = 0;
    for k in 0..5u8 {
        p.packet_number = 200 + k;
        if t.packet(&p.bytes()).is_ok() {
            taken += 1;
        }
    }
    assert_eq!(taken, 1);
    assert_eq!(t.counters().get(DropReason::StalePacket), 2 + 4);
    // a bad packet counts too and leaves the game as it was
    let before = *t.game().unwrap();
    assert_eq!(t.packet(&[0; 10]), Err(DropReason::BadHeader));
    assert_eq!(*t.game().unwrap(), before);
    assert_eq!(t.counters().get(DropReason::BadHeader), 1);
}

/// Plays `states` (state, first half, penalty) with rising packet numbers;
/// the resets' kinds and poses by packet.
fn play(t: &mut GameTracker, states: &[(u8, bool, u8)]) -> Vec<Option<ResetRequest>> {
    states
        .iter()
        .enumerate()
        .map(|(k, (s, first, penalty))| {
            let mut p = Hl::new();
            p.packet_number = k as u8;
            p.state = *s;
            p.first_half = *first;
            p.penalty = *penalty;
            t.packet(&p.bytes()).unwrap().map(|r| r.request)
        })
        .collect()
}

#[test]
fn a_game_gives_own_half_penalty_return_kickoff_and_nothing_while_playing() {
    use state::*;
    let mut cfg = config();
    cfg.kickoff_pose = Some([-0.5, 0.0, 0.0]);
    cfg.kickoff_pose_defending = Some([-1.5, 0.5, 0.0]);
    let mut t = GameTracker::new(&cfg, &kid_size());
    let pushing = 31;
    let script = [
        (INITIAL, true, 0),       // 0: own half
        (INITIAL, true, 0),       // 1: nothing (still INITIAL)
        (READY, true, 0),         // 2: nothing (READY from INITIAL)
        (SET, true, 0),           // 3: our kickoff pose
        (PLAYING, true, 0),       // 4
        (PLAYING, true, pushing), // 5: penalized: nothing
        (PLAYING, true, pushing), // 6
        (PLAYING, true, 0),       // 7: the penalty ends: both sidelines
        (PLAYING, true, 0),       // 8
        (READY, true, 0),         // 9: after a goal: nothing
        (SET, true, 0),           // 10: kickoff (ours in this script)
        (PLAYING, true, 0),       // 11
        (FINISHED, true, 0),      // 12: half time: nothing
        (INITIAL, false, 0),      // 13: the second half: own half (the ends changed)
        (READY, false, 0),        // 14
    ];
    let r = play(&mut t, &script);
    let kinds: Vec<Option<u32>> = r.iter().map(|r| r.map(|r| r.kind)).collect();
    let (o, s) = (Some(reset_kind::OWN_HALF), Some(reset_kind::SET_POSE));
    assert_eq!(
        kinds,
        [
            o, None, None, s, None, None, None, s, None, None, s, None, None, o, None
        ]
    );
    let set = r[3].unwrap();
    assert_eq!(
        (set.count, set.poses[0].x, set.spread),
        (1, -0.5, [0.3, 0.3, 0.2])
    );
    let back = r[7].unwrap();
    assert_eq!(back.count, 2);
    let h = core::f64::consts::FRAC_PI_2;
    // kid-size: 9 m x 6 m, penalty mark 1.5 m from the goal line
    assert_eq!(
        back.poses(),
        [
            Pose2d {
                x: -3.0,
                y: 3.0,
                theta: -h
            },
            Pose2d {
                x: -3.0,
                y: -3.0,
                theta: h
            },
        ]
    );
    assert_eq!(back.spread, [0.2, 0.2, 0.15]);
}

#[test]
fn the_defending_kickoff_shootouts_and_unconfigured_kickoffs() {
    use state::*;
    // no kickoff pose configured: SET sends nothing
    let mut t = GameTracker::new(&config(), &kid_size());
    assert_eq!(
        play(&mut t, &[(READY, true, 0), (SET, true, 0)]),
        [Some(ResetRequest::of_kind(reset_kind::OWN_HALF)), None]
    );
    let mut cfg = config();
    cfg.kickoff_pose = Some([-0.5, 0.0, 0.0]);
    let mut t = GameTracker::new(&cfg, &kid_size());
    let mut p = Hl::new();
    p.state = SET;
    p.kick_off_team = OTHER;
    let r = t.packet(&p.bytes()).unwrap();
    assert!(r.is_none(), "first packet in SET: nothing");
    p.packet_number = 1;
    p.state = READY;
    t.packet(&p.bytes()).unwrap();
    p.packet_number = 2;
    p.state = SET;
    // defending without its own pose: the kickoff pose
    let r = t.packet(&p.bytes()).unwrap().unwrap();
    assert_eq!(r.request.poses[0].x, -0.5);
    assert!(r.why.contains("defending"));
    // a penalty shoot-out's SET: nothing
    p.packet_number = 3;
    p.state = READY;
    t.packet(&p.bytes()).unwrap();
    p.packet_number = 4;
    p.state = SET;
    p.secondary_state = hl::STATE2_PENALTYSHOOT;
    assert!(t.packet(&p.bytes()).unwrap().is_none());
}

#[test]
fn a_penalty_ending_outside_play_and_a_configured_return_line() {
    use state::*;
    let mut cfg = config();
    cfg.penalty_return_x = Some(-2.0);
    let mut t = GameTracker::new(&cfg, &kid_size());
    let r = play(
        &mut t,
        &[
            (PLAYING, true, 0),
            (PLAYING, true, 34),
            (READY, true, 34), // penalized: nothing
            (READY, true, 0),  // ends in READY: the sidelines
            (PLAYING, true, 34),
            (FINISHED, true, 34),
            (FINISHED, true, 0), // ends at FINISHED: nothing
            (INITIAL, false, 34),
            (INITIAL, false, 0), // ends in INITIAL: own half
        ],
    );
    let kinds: Vec<Option<u32>> = r.iter().map(|r| r.map(|r| r.kind)).collect();
    let (o, s) = (Some(reset_kind::OWN_HALF), Some(reset_kind::SET_POSE));
    assert_eq!(kinds, [None, None, None, s, None, None, None, None, o]);
    assert_eq!(r[3].unwrap().poses[1].x, -2.0);
    // the halves changing while penalized sends nothing either
}

#[test]
fn an_spl_game_is_tracked_the_same_way() {
    let mut cfg = config();
    cfg.protocol = GameControllerProtocol::Spl;
    let mut t = GameTracker::new(&cfg, &kid_size());
    assert_eq!(
        t.packet(&spl_bytes(1, state::INITIAL, 0))
            .unwrap()
            .unwrap()
            .request
            .kind,
        reset_kind::OWN_HALF
    );
    assert!(
        t.packet(&spl_bytes(2, state::PLAYING, 0))
            .unwrap()
            .is_none()
    );
    assert!(
        t.packet(&spl_bytes(3, state::PLAYING, 5))
            .unwrap()
            .is_none()
    );
    assert_eq!(
        t.packet(&spl_bytes(4, state::PLAYING, 0))
            .unwrap()
            .unwrap()
            .request
            .count,
        2
    );
}

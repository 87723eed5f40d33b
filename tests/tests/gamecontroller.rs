//! A game scripted over real UDP: `claploc gamecontroller` (its own
//! process) reads GameController packets built here byte by byte from the
//! Humanoid League's `HlRoboCupGameControlData` (version 12), and the real
//! fusion and global-verifier processes, fed with odometry by this test,
//! take the resets it sends: INITIAL, READY, SET (the kickoff pose),
//! PLAYING, a penalty and its return (both sidelines), half time and the
//! second half's INITIAL. Hostile packets in between (short, long, wrong
//! version, wrong team, a duplicate) produce no reset and are counted in
//! the listener's health by reason.

use claploc_integration_tests::{
    Services, StandingOdometry, TestPrefix, alive_pid, claploc_command, terminate,
};
use claploc_runtime::{Runtime, Subscriber, topics};
use shared_types::{FusedPose, Health, ResetRequest, pose_status, reset_kind};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

use crate::support;

/// A bound against hanging, not a timing assertion.
const WAIT: Duration = Duration::from_secs(20);
const TEAM: u8 = 23;
const OTHER: u8 = 7;
const PLAYER: u8 = 3;

const INITIAL: u8 = 0;
const READY: u8 = 1;
const SET: u8 = 2;
const PLAYING: u8 = 3;
const FINISHED: u8 = 4;
/// HL_PHYSICAL_CONTACT (pushing).
const PUSHING: u8 = 31;

/// `HlRoboCupGameControlData` (RoboCupGameControlData.h of the Humanoid
/// League's GameController), little endian, 688 bytes.
fn packet(number: u8, state: u8, first_half: bool, penalty: u8, teams: [u8; 2]) -> Vec<u8> {
    let mut b = Vec::with_capacity(688);
    b.extend_from_slice(b"RGme"); // header[4]
    b.extend_from_slice(&12u16.to_le_bytes()); // version
    b.push(number); // packetNumber
    b.push(4); // playersPerTeam
    b.push(0); // gameType: GAME_KID_SIZE
    b.push(state); // state
    b.push(first_half as u8); // firstHalf
    b.push(TEAM); // kickOffTeam
    b.push(0); // secondaryState: STATE2_NORMAL
    b.extend_from_slice(&[0; 4]); // secondaryStateInfo[4]
    b.push(0); // dropInTeam
    b.extend_from_slice(&u16::MAX.to_le_bytes()); // dropInTime
    b.extend_from_slice(&600u16.to_le_bytes()); // secsRemaining
    b.extend_from_slice(&0u16.to_le_bytes()); // secondaryTime
    for team in teams {
        // HlTeamInfo: teamNumber, fieldPlayerColour, score, penaltyShot
        b.extend_from_slice(&[team, 0, 0, 0]);
        b.extend_from_slice(&0u16.to_le_bytes()); // singleShots
        b.push(0); // coachSequence
        b.extend_from_slice(&[0; 253]); // coachMessage[SPL_COACH_MESSAGE_SIZE]
        b.extend_from_slice(&[0; 6]); // coach: HlRobotInfo
        for p in 1..=11u8 {
            // HlRobotInfo: penalty, secsTillUnpenalised, numberOfWarnings,
            // yellowCardCount, redCardCount, goalKeeper
            let pen = if team == TEAM && p == PLAYER {
                penalty
            } else {
                0
            };
            b.extend_from_slice(&[pen, 0, 0, 0, 0, 0]);
        }
    }
    assert_eq!(b.len(), 688);
    b
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The next reset on the topic (a bound against hanging).
fn next_reset(sub: &Subscriber<ResetRequest>, processes: &mut Services) -> ResetRequest {
    let deadline = Instant::now() + WAIT;
    loop {
        let mut got = None;
        sub.drain(|r| {
            if got.is_none() {
                got = Some(*r)
            }
        })
        .unwrap();
        if let Some(r) = got {
            return r;
        }
        let gone = processes.exited();
        assert!(gone.is_empty(), "exited: {gone:?}");
        assert!(Instant::now() < deadline, "no reset came");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Fusion's answer to `r` (the pose carrying its origin).
fn answer(poses: &Subscriber<FusedPose>, r: &ResetRequest) -> FusedPose {
    let deadline = Instant::now() + WAIT;
    loop {
        let mut got = None;
        poses
            .drain(|p| {
                if p.header.origin_ns == r.header.origin_ns {
                    got = Some(*p)
                }
            })
            .unwrap();
        if let Some(p) = got {
            return p;
        }
        assert!(Instant::now() < deadline, "fusion did not answer {r:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn a_scripted_game_drives_the_resets_of_the_running_services() {
    let _turn = crate::one_module_at_a_time(module_path!());
    let prefix = TestPrefix::new("gamecontroller");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-gc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = free_port();
    let config = dir.join("match.toml");
    std::fs::write(
        &config,
        format!(
            "[field]\npreset = \"kid-size\"\n\n[gamecontroller]\nbind = \"127.0.0.1:{port}\"\n\
             allow = [\"127.0.0.1/32\"]\nteam = {TEAM}\nplayer = {PLAYER}\n\
             kickoff_pose = [-0.5, 0.0, 0.0]\n"
        ),
    )
    .unwrap();
    {
        let mut processes = Services::start(&["global-verifier", "fusion"], &p);
        let odometry = StandingOdometry::start(&p);
        let rt = Runtime::with_prefix("gc-test", &p).unwrap();
        let resets = rt.subscriber(&topics::RESET).unwrap();
        let poses = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        let mut cmd = claploc_command();
        cmd.args(["gamecontroller", "--prefix", &p, "--config"])
            .arg(&config);
        processes.spawn_command("gamecontroller", cmd);
        // the listener is up once it reports its health
        let deadline = Instant::now() + WAIT;
        loop {
            let mut up = false;
            health
                .drain(|h| up |= h.service_name() == "gamecontroller")
                .unwrap();
            if up {
                break;
            }
            let gone = processes.exited();
            assert!(gone.is_empty(), "exited: {gone:?}");
            assert!(Instant::now() < deadline, "the listener did not start");
            std::thread::sleep(Duration::from_millis(10));
        }
        let gc = UdpSocket::bind("127.0.0.1:0").unwrap();
        let send = |b: &[u8]| {
            gc.send_to(b, ("127.0.0.1", port)).unwrap();
        };
        let ours = [TEAM, OTHER];

        // INITIAL: own half
        send(&packet(0, INITIAL, true, 0, ours));
        let r = next_reset(&resets, &mut processes);
        assert_eq!(r.kind, reset_kind::OWN_HALF);
        assert!(answer(&poses, &r).status & pose_status::NOT_LOCALIZED != 0);
        send(&packet(1, INITIAL, true, 0, ours));
        // hostile packets: none gives a reset
        let good = packet(2, READY, true, 0, ours);
        send(&good[..100]); // short
        let mut long = good.clone();
        long.push(0);
        send(&long); // long
        let mut version = good.clone();
        version[4] = 11;
        send(&version); // wrong version
        send(&packet(2, SET, true, 0, [OTHER, OTHER + 1])); // wrong team
        send(&packet(1, SET, true, 0, ours)); // duplicate packet number
        // READY from INITIAL: nothing; SET: the kickoff pose
        send(&good);
        send(&packet(3, SET, true, 0, ours));
        let r = next_reset(&resets, &mut processes);
        assert_eq!((r.kind, r.count), (reset_kind::SET_POSE, 1));
        assert_eq!((r.poses[0].x, r.poses[0].y), (-0.5, 0.0));
        let a = answer(&poses, &r);
        assert!(
            a.status & pose_status::RESET != 0 && (a.pose.x + 0.5).abs() < 0.5,
            "{a:?}"
        );
        // PLAYING, a penalty: nothing; its end: both sidelines
        send(&packet(4, PLAYING, true, 0, ours));
        send(&packet(5, PLAYING, true, PUSHING, ours));
        send(&packet(6, PLAYING, true, PUSHING, ours));
        send(&packet(7, PLAYING, true, 0, ours));
        let r = next_reset(&resets, &mut processes);
        assert_eq!((r.kind, r.count), (reset_kind::SET_POSE, 2));
        // kid-size: the own penalty mark at x = -(4.5 - 1.5), sidelines at y = +-3
        for (c, y) in r.poses().iter().zip([3.0, -3.0]) {
            assert_eq!((c.x, c.y), (-3.0, y));
            assert!((c.theta + y.signum() * std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        }
        let a = answer(&poses, &r);
        assert!(a.status & pose_status::CANDIDATES != 0, "{a:?}");
        // one of the sidelines in the own half, never the mirrored one
        assert!(
            (a.pose.x + 3.0).abs() < 0.5 && (a.pose.y.abs() - 3.0).abs() < 0.5,
            "{a:?}"
        );
        // half time, the teams change ends: the second half's INITIAL
        send(&packet(8, FINISHED, true, 0, ours));
        send(&packet(9, INITIAL, false, 0, [OTHER, TEAM]));
        let r = next_reset(&resets, &mut processes);
        assert_eq!(r.kind, reset_kind::OWN_HALF);
        assert!(answer(&poses, &r).status & pose_status::NOT_LOCALIZED != 0);
        send(&packet(10, READY, false, 0, [OTHER, TEAM]));

        // the drops by reason in the listener's health; no other reset came
        let want = [(1usize, 1u64), (2, 1), (4, 1), (5, 1), (8, 1)];
        let deadline = Instant::now() + WAIT;
        loop {
            let mut h: Option<Health> = None;
            health
                .drain(|x| {
                    if x.service_name() == "gamecontroller" {
                        h = Some(*x)
                    }
                })
                .unwrap();
            if let Some(h) = h
                && want.iter().all(|(code, n)| h.rejected[*code] == *n)
            {
                assert_eq!(h.rejected.iter().sum::<u64>(), 5, "{:?}", h.rejected);
                break;
            }
            assert!(Instant::now() < deadline, "drops not reported: {h:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
        let mut extra = Vec::new();
        resets.drain(|r| extra.push(*r)).unwrap();
        assert!(extra.is_empty(), "{extra:?}");

        drop(odometry);
        drop((resets, poses, health, rt));
        for (name, s) in processes.stop() {
            assert_eq!(s.code(), Some(0), "{name} exited with {s}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    prefix.finish();
}

/// `claploc run` with `[gamecontroller] enabled = true`: the listener runs
/// as a supervised child under the stack's prefix (its first packet gives
/// the own-half reset), is restarted after a SIGKILL (and the new one
/// answers its first packet too), and is stopped first on SIGTERM.
#[test]
fn claploc_run_starts_and_supervises_the_enabled_listener() {
    let _turn = crate::one_module_at_a_time(module_path!());
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let prefix = TestPrefix::new("gcrun");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-gcrun-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = free_port();
    let config = dir.join("run.toml");
    std::fs::write(
        &config,
        format!(
            "[runtime]\nrestart_backoff_initial_s = 0.2\n\n[gamecontroller]\nenabled = true\n\
             bind = \"127.0.0.1:{port}\"\nallow = [\"127.0.0.1/32\"]\nteam = {TEAM}\n\
             player = {PLAYER}\n"
        ),
    )
    .unwrap();
    let mut run = claploc_command()
        .arg("run")
        .arg("--config")
        .arg(&config)
        .args(["--prefix", &p, "--services", "fusion"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start claploc run");
    let err = run.stderr.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            eprintln!("run: {line}");
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    {
        let rt = Runtime::with_prefix("gc-run-test", &p).unwrap();
        let resets = rt.subscriber(&topics::RESET).unwrap();
        let gc = UdpSocket::bind("127.0.0.1:0").unwrap();
        // the listener's first packet: the own half; sent until it is up
        let first_reset = |number: u8| {
            let deadline = Instant::now() + WAIT;
            loop {
                gc.send_to(
                    &packet(number, INITIAL, true, 0, [TEAM, OTHER]),
                    ("127.0.0.1", port),
                )
                .unwrap();
                std::thread::sleep(Duration::from_millis(50));
                let mut got = None;
                resets.drain(|r| got = Some(*r)).unwrap();
                if let Some(r) = got {
                    return r;
                }
                assert!(Instant::now() < deadline, "the listener sent no reset");
            }
        };
        assert_eq!(first_reset(0).kind, reset_kind::OWN_HALF);
        let victim = alive_pid(&p, "gamecontroller").expect("the listener's node");
        // SAFETY: kill(2) on the listener of this test's own prefix.
        assert_eq!(unsafe { libc::kill(victim, libc::SIGKILL) }, 0);
        let deadline = Instant::now() + WAIT;
        while alive_pid(&p, "gamecontroller").is_none_or(|pid| pid == victim) {
            assert!(Instant::now() < deadline, "the listener was not restarted");
            std::thread::sleep(Duration::from_millis(10));
        }
        // a new listener: its first packet is the own half again
        assert_eq!(first_reset(1).kind, reset_kind::OWN_HALF);
    }
    let status = terminate(&mut run, "claploc run", WAIT);
    let lines: Vec<String> = lines.iter().collect();
    assert!(status.success(), "claploc run: {status}\n{lines:#?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("gamecontroller (pid") && l.contains("SIGKILL")),
        "the death was not reported: {lines:#?}"
    );
    let stopped: Vec<&str> = lines
        .iter()
        .filter_map(|l| l.strip_prefix("claploc: stopped "))
        .collect();
    assert_eq!(stopped.len(), 2, "{lines:#?}");
    assert!(
        stopped[0].starts_with("gamecontroller: exited with status 0")
            && stopped[1].starts_with("fusion: exited with status 0"),
        "{lines:#?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");
}

/// The game's GameController at scenario time `t`: the packet it
/// broadcasts (state, firstHalf, this robot's penalty, the teams in the
/// packet's order), from the times of the scenario's events.
struct Script {
    set: f64,
    penalized: f64,
    unpenalized: f64,
    half_time: f64,
}

impl Script {
    fn at(&self, t: f64) -> (u8, bool, u8, [u8; 2]) {
        let first = [TEAM, OTHER];
        let second = [OTHER, TEAM];
        if t >= self.half_time + 1.0 {
            (READY, false, 0, second)
        } else if t >= self.half_time {
            (INITIAL, false, 0, second)
        } else if t >= self.half_time - 0.5 {
            (FINISHED, true, 0, first)
        } else if t >= self.unpenalized {
            (PLAYING, true, 0, first)
        } else if t >= self.penalized {
            (PLAYING, true, PUSHING, first)
        } else if t >= self.set + 1.0 {
            (PLAYING, true, 0, first)
        } else if t >= self.set {
            (SET, true, 0, first)
        } else if t >= self.set / 2.0 {
            (READY, true, 0, first)
        } else {
            (INITIAL, true, 0, first)
        }
    }
}

/// The game of `claploc sim --trajectory game --resets` on the kid-size
/// field, its robot walking at 0.5 m/s, played in real time through the
/// five service processes, with `claploc gamecontroller` reading real
/// packets (every 0.5 s and at every change, as the GameController
/// broadcasts) that follow the scenario's events: INITIAL at the sideline,
/// READY, SET at the kickoff pose, PLAYING through both halves, a penalty
/// (the robot is put on the sideline beside the own penalty mark) and its
/// end, half time (put on the other sideline) and the second half's
/// INITIAL and READY. The listener's resets are the scenario's, and at
/// every check (4 a second, outside the settling after a reset and the
/// penalty) the fused pose is localized and within 0.5 m and 0.3 rad of
/// the truth: never the mirrored pose, whose heading is pi off.
#[test]
fn a_scripted_game_on_a_walking_robot_is_followed_and_never_mirrored() {
    let _turn = crate::one_module_at_a_time(module_path!());
    use claploc_sim::{SimOptions, TrajectoryKind, VisionNoise};
    use support::robot::Robot;
    const SERVICES: [&str; 5] = ["intake", "inekf", "clap-local", "global-verifier", "fusion"];
    /// Settling after a reset that starts again (the own half), s.
    const BOOTSTRAP_S: f64 = 2.5;
    /// Settling after the penalty's two candidates, s.
    const CANDIDATES_S: f64 = 1.5;
    let scenario = claploc_sim::generate(&SimOptions {
        field: "kid-size".into(),
        trajectory: TrajectoryKind::Game,
        resets: true,
        speed: 0.5,
        noise: VisionNoise::PaperReal,
        initial_pose: false,
        ..SimOptions::default()
    })
    .unwrap();
    // the scenario's events: its resets and the truth's jumps
    let want: Vec<(f64, ResetRequest)> = scenario.resets.iter().map(|r| (r.t, r.request)).collect();
    let kinds: Vec<(u32, u32)> = want.iter().map(|(_, r)| (r.kind, r.count)).collect();
    assert_eq!(
        kinds,
        [
            (reset_kind::OWN_HALF, 0),
            (reset_kind::SET_POSE, 1),
            (reset_kind::SET_POSE, 2),
            (reset_kind::OWN_HALF, 0)
        ]
    );
    let truth = claploc_eval::Truth::new(&scenario.truth);
    let jumps: Vec<f64> = truth.kidnap_times().collect();
    assert_eq!(jumps.len(), 2, "{jumps:?}");
    let script = Script {
        set: want[1].0,
        penalized: jumps[0],
        unpenalized: want[2].0,
        half_time: want[3].0,
    };
    assert!(script.set < script.penalized && script.penalized < script.unpenalized);
    let kickoff = want[1].1.poses[0];
    let end = scenario.truth.last().unwrap().t;

    let prefix = TestPrefix::new("gamewalk");
    let p = prefix.as_str().to_string();
    let dir = std::env::temp_dir().join(format!("claploc-gamewalk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let port = free_port();
    let config = dir.join("match.toml");
    std::fs::write(
        &config,
        format!(
            "[field]\npreset = \"kid-size\"\n\n[gamecontroller]\nbind = \"127.0.0.1:{port}\"\n\
             allow = [\"127.0.0.1/32\"]\nteam = {TEAM}\nplayer = {PLAYER}\n\
             kickoff_pose = [{}, {}, {}]\n",
            kickoff.x, kickoff.y, kickoff.theta
        ),
    )
    .unwrap();
    let config_arg = config.to_str().unwrap().to_string();
    let records = scenario.records();
    let (poses, got) = {
        let mut processes = Services::start(&[], &p);
        for name in SERVICES {
            processes.spawn(
                name,
                &p,
                &["--config", &config_arg],
                std::process::Stdio::null(),
            );
        }
        let mut cmd = claploc_command();
        cmd.args(["gamecontroller", "--prefix", &p, "--config", &config_arg]);
        processes.spawn_command("gamecontroller", cmd);
        let rt = Runtime::with_prefix("gamewalk-test", &p).unwrap();
        let robot = Robot::new(&rt);
        let resets = rt.subscriber(&topics::RESET).unwrap();
        let pose_sub = rt.subscriber(&topics::POSE).unwrap();
        let health = rt.subscriber(&topics::HEALTH).unwrap();
        // every process reports from inside its loop: all ports exist
        let mut up: Vec<String> = Vec::new();
        let deadline = Instant::now() + WAIT;
        while up.len() < SERVICES.len() + 1 {
            health
                .drain(|h| {
                    let n = h.service_name().to_string();
                    if !up.contains(&n) {
                        up.push(n)
                    }
                })
                .unwrap();
            let gone = processes.exited();
            assert!(gone.is_empty(), "exited: {gone:?}");
            assert!(Instant::now() < deadline, "not up: {up:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
        let gc = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut number = 0u8;
        let mut last: Option<(u8, bool, u8, [u8; 2])> = None;
        let mut next_broadcast = 0.0;
        let mut poses: Vec<FusedPose> = Vec::with_capacity(2 * scenario.imu.len());
        let mut got: Vec<ResetRequest> = Vec::new();
        let start = Instant::now();
        robot.play(&records, 0.0, f64::INFINITY, start, true, |t| {
            let now = script.at(t);
            if last != Some(now) || t >= next_broadcast {
                let (state, first_half, penalty, teams) = now;
                gc.send_to(
                    &packet(number, state, first_half, penalty, teams),
                    ("127.0.0.1", port),
                )
                .unwrap();
                number = number.wrapping_add(1);
                last = Some(now);
                next_broadcast = t + 0.5;
            }
            pose_sub.drain(|p| poses.push(*p)).unwrap();
            resets.drain(|r| got.push(*r)).unwrap();
        });
        std::thread::sleep(Duration::from_millis(300));
        pose_sub.drain(|p| poses.push(*p)).unwrap();
        resets.drain(|r| got.push(*r)).unwrap();
        let gone = processes.exited();
        assert!(gone.is_empty(), "exited during the game: {gone:?}");
        drop((robot, resets, pose_sub, health, rt));
        for (name, s) in processes.stop() {
            assert_eq!(s.code(), Some(0), "{name} exited with {s}");
        }
        (poses, got)
    };
    let _ = std::fs::remove_dir_all(&dir);
    let report = prefix.finish();
    assert!(report.was_clean(), "{report:?}");

    // the listener sent the scenario's resets, in order
    let same = |a: &ResetRequest, b: &ResetRequest| {
        a.kind == b.kind && a.count == b.count && a.poses() == b.poses() && a.spread == b.spread
    };
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, (t, w)) in got.iter().zip(&want) {
        assert!(same(g, w), "at {t} s: sent {g:?}, the scenario has {w:?}");
    }
    // the fused pose against the truth, 4 times a second
    let settled = |t: f64| {
        (t >= BOOTSTRAP_S && t < script.penalized)
            || (t >= script.unpenalized + CANDIDATES_S && t < script.half_time)
            || t >= script.half_time + BOOTSTRAP_S
    };
    let mut checks = 0;
    let mut worst = (0.0f64, 0.0f64);
    let mut i = 0;
    let mut tc = 0.0;
    while tc <= end {
        // the newest pose stamped at or before the check
        while i + 1 < poses.len() && poses[i + 1].header.stamp_ns as f64 * 1e-9 <= tc {
            i += 1;
        }
        let p = &poses[i];
        let t = p.header.stamp_ns as f64 * 1e-9;
        if settled(tc) && t <= tc && tc - t < 0.1 {
            let truth_pose = truth.at(t).expect("truth at the pose's time");
            let est = claploc_geometry::Pose::new(p.pose.x, p.pose.y, p.pose.theta);
            let (d, h) = (truth_pose.distance(&est), truth_pose.heading_error(&est));
            let mirror = claploc_geometry::Pose::new(
                -truth_pose.x,
                -truth_pose.y,
                truth_pose.theta + std::f64::consts::PI,
            );
            assert!(
                p.status & pose_status::NOT_LOCALIZED == 0 && d < 0.5 && h < 0.3,
                "at {tc:.2} s: fused ({:.3}, {:.3}, {:.3}) status {:#x}, truth ({:.3}, {:.3}, {:.3}): \
                 {d:.3} m, {h:.3} rad off ({:.3} m from the mirrored pose)",
                est.x,
                est.y,
                est.theta,
                p.status,
                truth_pose.x,
                truth_pose.y,
                truth_pose.theta,
                mirror.distance(&est)
            );
            worst = (worst.0.max(d), worst.1.max(h));
            checks += 1;
        }
        tc += 0.25;
    }
    println!(
        "game on a walking robot: {} poses, {checks} checks over {end:.1} s, worst {:.3} m / {:.2} deg",
        poses.len(),
        worst.0,
        worst.1.to_degrees()
    );
    // most of the game is checked (a stalled pose stream fails the
    // `tc - t` condition and would leave checks out)
    let span = (script.penalized - BOOTSTRAP_S)
        + (script.half_time - script.unpenalized - CANDIDATES_S)
        + (end - script.half_time - BOOTSTRAP_S);
    assert!(
        checks as f64 >= 0.9 * 4.0 * span,
        "{checks} checks over {span:.1} s of settled game"
    );
}

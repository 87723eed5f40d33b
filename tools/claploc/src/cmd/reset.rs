//! `claploc reset`: sends one `ResetRequest` to running services and waits
//! for fusion's answer.
//!
//! Fusion answers every reset it takes with a pose at once, carrying the
//! request's `origin_ns`; the command waits for that pose (exit 0 when it
//! shows the reset: at one of the requested poses with `RESET` set, or
//! `NOT_LOCALIZED` after `--own-half` and `--global`), or gives up after
//! `--timeout` (exit 1). Nothing running under the prefix, or bad input
//! (a pose that is not three finite numbers, a negative spread, a poses file
//! with no pose, more than 4, or a bad line) is exit 2.

use crate::cmd::attach;
use crate::error::CliError;
use claploc_runtime::{Runtime, monotonic_ns, topics};
use shared_types::{FusedPose, MAX_RESET_POSES, Pose2d, ResetRequest, pose_status, reset_kind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How often the request is sent again while fusion has not answered (its
/// reset reader may connect to the new publisher late).
const RESEND: Duration = Duration::from_millis(500);
/// Polling period while waiting.
const POLL: Duration = Duration::from_millis(5);

/// Arguments of `claploc reset`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["pose", "own_half", "global", "fallen", "poses"])))]
pub struct Args {
    /// Place the robot at X,Y,THETA (field frame, m, m, rad): `SET_POSE`.
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pose: Option<String>,
    /// Standard deviations around the pose or poses, SX,SY,STH (m, m, rad;
    /// SX and SY: the larger is used); default: the config's
    /// `fusion.reset_pos_std` and `fusion.reset_heading_std`.
    #[arg(long, value_name = "SX,SY,STH")]
    spread: Option<String>,
    /// Re-initialise with the own-half prior (`OWN_HALF`).
    #[arg(long)]
    own_half: bool,
    /// Re-initialise without any prior (`GLOBAL`).
    #[arg(long)]
    global: bool,
    /// Report a fall (`FALLEN`): the heading spread widens, the verifier
    /// decides the heading.
    #[arg(long)]
    fallen: bool,
    /// A reset to the candidate poses of FILE (`SET_POSE` with 1 to 4
    /// poses, one X,Y,THETA per line; blank lines and lines starting with
    /// `#` are skipped): the robot is at one of them.
    #[arg(long, value_name = "FILE")]
    poses: Option<PathBuf>,
    #[command(flatten)]
    stack: crate::cmd::attach::StackArgs,
    /// Seconds to wait for fusion's answer.
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
}

/// Three comma-separated finite numbers of option `what`.
pub fn parse_triple(s: &str, what: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "{what}: expected three comma-separated numbers, got {s:?}"
        ));
    }
    let mut v = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .map_err(|_| format!("{what}: {p:?} is not a number (in {s:?})"))?;
        if !v[i].is_finite() {
            return Err(format!("{what}: {p:?} is not finite (in {s:?})"));
        }
    }
    Ok(v)
}

fn pose_of(v: [f64; 3]) -> Pose2d {
    Pose2d {
        x: v[0],
        y: v[1],
        theta: v[2],
    }
}

/// The poses of a poses file's text (`name` for the messages): one
/// X,Y,THETA per line, 1 to [`MAX_RESET_POSES`].
pub fn parse_poses(text: &str, name: &str) -> Result<Vec<Pose2d>, String> {
    let mut poses = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v = parse_triple(line, &format!("{name}:{}", i + 1))?;
        poses.push(pose_of(v));
        if poses.len() > MAX_RESET_POSES {
            return Err(format!(
                "{name}:{}: more than {MAX_RESET_POSES} poses (a reset carries at most {MAX_RESET_POSES})",
                i + 1
            ));
        }
    }
    if poses.is_empty() {
        return Err(format!("{name}: no pose (one X,Y,THETA per line)"));
    }
    Ok(poses)
}

fn read_poses(path: &Path) -> Result<Vec<Pose2d>, String> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("--poses {name}: {e}"))?;
    parse_poses(&text, &name)
}

/// The request the arguments ask for.
fn request(a: &Args) -> Result<ResetRequest, String> {
    let spread = match &a.spread {
        Some(s) => {
            let v = parse_triple(s, "--spread")?;
            if v.iter().any(|x| *x < 0.0) {
                return Err(format!("--spread: must not be negative (got {s:?})"));
            }
            v
        }
        None => [0.0; 3],
    };
    if a.spread.is_some() && a.pose.is_none() && a.poses.is_none() {
        return Err("--spread goes with --pose or --poses".into());
    }
    Ok(if let Some(p) = &a.pose {
        ResetRequest::set_pose(pose_of(parse_triple(p, "--pose")?), spread)
    } else if let Some(f) = &a.poses {
        ResetRequest::candidates(&read_poses(f)?, spread)
    } else if a.own_half {
        ResetRequest::of_kind(reset_kind::OWN_HALF)
    } else if a.global {
        ResetRequest::of_kind(reset_kind::GLOBAL)
    } else {
        ResetRequest::of_kind(reset_kind::FALLEN)
    })
}

/// Whether fusion's answer `a` shows the reset `r`: `Err` says how not.
/// `SET_POSE`: `RESET` set and the pose within 0.5 m plus three spreads of
/// a requested pose (`default_spread` when the request has none);
/// `OWN_HALF` and `GLOBAL`: `NOT_LOCALIZED`; `FALLEN`: any answer.
pub fn check_answer(r: &ResetRequest, a: &FusedPose, default_spread: f64) -> Result<(), String> {
    match r.kind {
        reset_kind::SET_POSE => {
            if a.status & pose_status::RESET == 0 {
                return Err("fusion answered without the RESET status bit".into());
            }
            let s = if r.spread == [0.0; 3] {
                default_spread
            } else {
                r.spread[0].max(r.spread[1])
            };
            let gate = 0.5 + 3.0 * s;
            let near = r
                .poses()
                .iter()
                .map(|p| (p.x - a.pose.x).hypot(p.y - a.pose.y))
                .fold(f64::INFINITY, f64::min);
            if near > gate {
                return Err(format!(
                    "fusion's pose ({:.3}, {:.3}, {:.3}) is {near:.2} m from the nearest requested pose (more than {gate:.2} m)",
                    a.pose.x, a.pose.y, a.pose.theta
                ));
            }
            Ok(())
        }
        reset_kind::OWN_HALF | reset_kind::GLOBAL => {
            if a.status & pose_status::NOT_LOCALIZED == 0 {
                return Err("fusion answered still localized".into());
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The names of a pose's status bits.
pub fn status_names(status: u32) -> String {
    let names = [
        (pose_status::LOCALIZED, "LOCALIZED"),
        (pose_status::ODOMETRY_ONLY, "ODOMETRY_ONLY"),
        (pose_status::RESET, "RESET"),
        (pose_status::NOT_LOCALIZED, "NOT_LOCALIZED"),
        (pose_status::FALLEN, "FALLEN"),
        (pose_status::CANDIDATES, "CANDIDATES"),
    ];
    let v: Vec<&str> = names
        .iter()
        .filter(|(b, _)| status & b != 0)
        .map(|(_, n)| *n)
        .collect();
    v.join("|")
}

/// Sends `r` under `prefix` (as node `node_name`) until fusion answers or
/// `timeout` passes; the answer, `Ok(None)` on timeout.
pub fn send_and_wait(
    node_name: &str,
    prefix: &str,
    mut r: ResetRequest,
    timeout: Duration,
) -> Result<Option<FusedPose>, String> {
    let rt = Runtime::with_prefix(node_name, prefix).map_err(|e| e.to_string())?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let publisher = rt.publisher(&topics::RESET).map_err(|e| e.to_string())?;
    r.header.origin_ns = monotonic_ns();
    let start = Instant::now();
    let mut last_sent: Option<Instant> = None;
    loop {
        if last_sent.is_none_or(|t| t.elapsed() >= RESEND) {
            publisher.publish(&r).map_err(|e| e.to_string())?;
            last_sent = Some(Instant::now());
        }
        std::thread::sleep(POLL);
        let mut answer = None;
        poses
            .drain(|p| {
                if p.header.origin_ns == r.header.origin_ns {
                    answer = Some(*p);
                }
            })
            .map_err(|e| e.to_string())?;
        if answer.is_some() {
            return Ok(answer);
        }
        if start.elapsed() >= timeout {
            return Ok(None);
        }
    }
}

/// What `r` asks for, for the messages.
pub fn describe(r: &ResetRequest) -> String {
    let kind = reset_kind::name(r.kind).unwrap_or("unknown");
    if r.kind != reset_kind::SET_POSE {
        return kind.to_uppercase();
    }
    let poses: Vec<String> = r
        .poses()
        .iter()
        .map(|p| format!("({:.3}, {:.3}, {:.3})", p.x, p.y, p.theta))
        .collect();
    format!("SET_POSE {}", poses.join(" or "))
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), CliError> {
    if !(a.timeout.is_finite() && a.timeout > 0.0 && a.timeout <= 3600.0) {
        return Err(CliError::Usage(format!(
            "--timeout must be within (0, 3600] s (got {})",
            a.timeout
        )));
    }
    let r = request(&a)?;
    let config = a.stack.load()?;
    let prefix = config.runtime.prefix.clone();
    attach::require_running("claploc reset", &prefix, "")?;
    let what = describe(&r);
    let answer = send_and_wait(
        &format!("reset-{}", std::process::id()),
        &prefix,
        r,
        Duration::from_secs_f64(a.timeout),
    )
    .map_err(CliError::Failed)?;
    let Some(p) = answer else {
        return Err(CliError::failed(format!(
            "claploc reset: {what}: no answer from fusion under prefix {prefix:?} within {} s (is claploc-fusion running? a rejected reset is counted in its health)",
            a.timeout
        )));
    };
    let line = format!(
        "fused pose ({:.3}, {:.3}, {:.3}) [{}], resets {}",
        p.pose.x,
        p.pose.y,
        p.pose.theta,
        status_names(p.status),
        p.resets
    );
    check_answer(&r, &p, config.fusion.reset_pos_std)
        .map_err(|e| CliError::failed(format!("claploc reset: {what}: {e}; {line}")))?;
    println!("claploc reset: {what}: taken: {line}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples_and_poses_files_are_parsed_or_refused_with_where_and_what() {
        assert_eq!(
            parse_triple("-1.5, 2,0.25", "--pose").unwrap(),
            [-1.5, 2.0, 0.25]
        );
        for (bad, says) in [
            ("1,2", "three"),
            ("1,2,3,4", "three"),
            ("1,x,3", "\"x\" is not a number"),
            ("1,NaN,3", "not finite"),
            ("1,inf,3", "not finite"),
        ] {
            let e = parse_triple(bad, "--pose").unwrap_err();
            assert!(e.starts_with("--pose: ") && e.contains(says), "{e}");
        }
        let p = parse_poses("# penalty return\n-3,3,-1.5708\n\n-3,-3,1.5708\n", "f").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].y, -3.0);
        let e = parse_poses("1,2,3\n1,2\n", "f.txt").unwrap_err();
        assert!(e.starts_with("f.txt:2: "), "{e}");
        let e = parse_poses("# nothing\n", "f.txt").unwrap_err();
        assert!(e.contains("no pose"), "{e}");
        let e = parse_poses(&"0,0,0\n".repeat(5), "f.txt").unwrap_err();
        assert!(e.starts_with("f.txt:5: more than 4"), "{e}");
    }

    #[test]
    fn an_answer_shows_the_reset_or_says_why_not() {
        let r = ResetRequest::candidates(
            &[pose_of([-3.0, 3.0, -1.57]), pose_of([-3.0, -3.0, 1.57])],
            [0.0; 3],
        );
        let mut a = FusedPose {
            pose: pose_of([-3.05, -2.9, 1.5]),
            status: pose_status::LOCALIZED | pose_status::RESET | pose_status::CANDIDATES,
            ..FusedPose::default()
        };
        check_answer(&r, &a, 0.1).unwrap();
        a.pose.y = 0.0;
        assert!(
            check_answer(&r, &a, 0.1)
                .unwrap_err()
                .contains("from the nearest")
        );
        a.pose.y = 3.0;
        a.status = pose_status::LOCALIZED;
        assert!(check_answer(&r, &a, 0.1).unwrap_err().contains("RESET"));
        let own = ResetRequest::of_kind(reset_kind::OWN_HALF);
        assert!(check_answer(&own, &a, 0.1).is_err());
        a.status = pose_status::NOT_LOCALIZED;
        check_answer(&own, &a, 0.1).unwrap();
        assert_eq!(status_names(a.status), "NOT_LOCALIZED");
        assert_eq!(describe(&own), "OWN_HALF");
        assert!(describe(&r).contains(" or "));
    }
}

//! The `reset` record: read strictly (every error names the line and the
//! key), written back as read, and kept in order among the other records.

use scenario::{Record, Scenario, ScenarioWriter};
use shared_types::{Pose2d, ResetRequest, reset_kind};

const HEADER: &str =
    r#"{"type":"header","format":"claploc-scenario","version":1,"field":"kid-size"}"#;

fn read(lines: &[&str]) -> Result<Scenario, scenario::ScenarioError> {
    let mut text = String::from(HEADER);
    for l in lines {
        text.push('\n');
        text.push_str(l);
    }
    Scenario::from_reader(text.as_bytes(), "match.jsonl")
}

#[test]
fn reset_records_read_into_requests() {
    let s = read(&[
        r#"{"type":"odometry","t":0.5,"x":0,"y":0,"theta":0}"#,
        r#"{"type":"reset","t":1.0,"kind":"set_pose","poses":[[-3.0,3.0,-1.25],[-3.0,-3.0,1.25]],"spread":[0.2,0.2,0.15]}"#,
        r#"{"type":"reset","t":2.0,"kind":"set_pose","poses":[[1,2,0.5]]}"#,
        r#"{"type":"reset","t":3.0,"kind":"own_half"}"#,
        r#"{"type":"reset","t":3.0,"kind":"fallen"}"#,
        r#"{"type":"reset","t":4.0,"kind":"global"}"#,
    ])
    .unwrap();
    assert_eq!(s.resets.len(), 5);
    let p = |x, y, theta| Pose2d { x, y, theta };
    assert_eq!(
        s.resets[0].request,
        ResetRequest::candidates(
            &[p(-3.0, 3.0, -1.25), p(-3.0, -3.0, 1.25)],
            [0.2, 0.2, 0.15]
        )
    );
    assert_eq!(
        s.resets[1].request,
        ResetRequest::set_pose(p(1.0, 2.0, 0.5), [0.0; 3])
    );
    let kinds: Vec<u32> = s.resets.iter().map(|r| r.request.kind).collect();
    assert_eq!(
        kinds,
        [
            reset_kind::SET_POSE,
            reset_kind::SET_POSE,
            reset_kind::OWN_HALF,
            reset_kind::FALLEN,
            reset_kind::GLOBAL
        ]
    );
    assert_eq!(s.duration(), 4.0);
    // written and read back: the same scenario, the same order
    let mut out = Vec::new();
    let mut w = ScenarioWriter::new(&mut out, &s.header).unwrap();
    for r in s.records() {
        w.write(&r).unwrap();
    }
    w.finish().unwrap();
    let back = Scenario::from_reader(out.as_slice(), "back.jsonl").unwrap();
    assert_eq!(back, s);
    assert!(matches!(back.records()[1], Record::Reset { t, .. } if t == 1.0));
}

#[test]
fn bad_reset_records_are_refused_naming_the_line_and_the_key() {
    let good = r#"{"type":"odometry","t":0.5,"x":0,"y":0,"theta":0}"#;
    for (line, says) in [
        (
            r#"{"type":"reset","kind":"own_half"}"#,
            "reset: missing key `t`",
        ),
        (r#"{"type":"reset","t":1}"#, "reset: missing key `kind`"),
        (
            r#"{"type":"reset","t":1,"kind":"jump"}"#,
            "`kind`: \"jump\" is not one of",
        ),
        (
            r#"{"type":"reset","t":1,"kind":3}"#,
            "`kind`: expected a string, got a number",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose"}"#,
            "set_pose without a pose",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[]}"#,
            "set_pose without a pose",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[[1,2]]}"#,
            "`poses[0]`: expected 3 numbers, got 2",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[[1,2,"x"]]}"#,
            "`poses[0]`[2]: expected a number, got a string",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":{"x":1}}"#,
            "`poses`: expected an array, got an object",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}"#,
            "5 poses, at most 4",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[[0,0,0]],"spread":[0,-1,0]}"#,
            "negative",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"set_pose","poses":[[0,0,0]],"spread":[0,0]}"#,
            "`spread`: expected 3 numbers",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"own_half","poses":[[0,0,0]]}"#,
            "own_half takes no poses and no spread",
        ),
        (
            r#"{"type":"reset","t":1,"kind":"global","spread":[0,0,0]}"#,
            "global takes no poses and no spread",
        ),
        (
            r#"{"type":"reset","t":0.1,"kind":"fallen"}"#,
            "time goes backwards",
        ),
    ] {
        let e = read(&[good, line]).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("match.jsonl", 3), "{line}: {e}");
        assert!(e.to_string().contains(says), "{line}: {e} lacks {says:?}");
    }
}

#[test]
fn the_writer_refuses_a_reset_the_reader_would_refuse() {
    let s = read(&[]).unwrap();
    let mut out = Vec::new();
    let mut w = ScenarioWriter::new(&mut out, &s.header).unwrap();
    for request in [
        ResetRequest::of_kind(9),
        ResetRequest::candidates(&[], [0.0; 3]),
        ResetRequest {
            count: 1,
            ..ResetRequest::of_kind(reset_kind::OWN_HALF)
        },
        ResetRequest::set_pose(Pose2d::default(), [0.0, -0.1, 0.0]),
    ] {
        let e = w.write(&Record::Reset { t: 1.0, request }).unwrap_err();
        assert!(e.to_string().contains("reset at t = 1"), "{e}");
    }
    // nothing half-written
    w.finish().unwrap();
    assert_eq!(String::from_utf8(out).unwrap().lines().count(), 1);
}

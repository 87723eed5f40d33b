use super::*;
use crate::Scenario;
use crate::{FootRecord, Header, Observation, Record};
use claploc_geometry::Pose;
use rt_config::FieldDimensions;
use shared_types::Label;

const HEADER: &str =
    r#"{"type":"header","format":"claploc-scenario","version":1,"field":"adult-size"}"#;

fn read(text: &str) -> Result<Scenario, ScenarioError> {
    let fast = Scenario::from_reader(text.as_bytes(), "s.jsonl");
    assert_eq!(fast, read_with(text.as_bytes(), false), "{text}");
    fast
}

/// Reads with or without the typed fast path.
fn read_with(bytes: &[u8], fast_path: bool) -> Result<Scenario, ScenarioError> {
    let mut r = ScenarioReader::new(bytes, "s.jsonl")?;
    r.fast_path = fast_path;
    let mut s = Scenario::new(r.header().clone());
    while let Some(rec) = r.next_record()? {
        s.push(rec);
    }
    Ok(s)
}

#[test]
fn reads_the_documented_examples() {
    let text = format!(
        "{}\n\n{}\n{}\n{}\n{}\n{}\n",
        r#"{"type":"header","format":"claploc-scenario","version":1,"field":"adult-size","initial_pose":{"x":-3.0,"y":-2.0,"theta":0.0},"description":"free text"}"#,
        r#"{"type":"imu","t":0.002,"gyro":[0.0,0.0,0.01],"accel":[0.02,0.0,9.81]}"#,
        r#"{"type":"kinematics","t":0.002,"feet":[{"id":0,"contact":true,"pos":[0.02,0.10,-0.85]},{"id":1,"contact":false,"pos":[0.15,-0.10,-0.80],"cov":[1e-4,1e-4,1e-4]}]}"#,
        r#"{"type":"odometry","t":0.010,"x":0.31,"y":-0.02,"theta":0.05}"#,
        r#"{"type":"landmarks","t":0.025,"observations":[{"label":"L","x":2.10,"y":0.80},{"label":"T","x":3.40,"y":-1.20,"confidence":0.9}],"extra":1}"#,
        r#"{"type":"truth","t":0.030,"x":-2.99,"y":-2.0,"theta":7.0}"#,
    );
    let s = read(&text).unwrap();
    assert_eq!(s.header.initial_pose, Some(Pose::new(-3.0, -2.0, 0.0)));
    assert_eq!(s.imu.len(), 1);
    assert_eq!(s.kinematics[0].feet.len(), 2);
    assert!(s.kinematics[0].feet[0].contact);
    assert_eq!(s.kinematics[0].feet[1].cov, Some([1e-4; 3]));
    assert_eq!(s.odometry[0].pose.x, 0.31);
    assert_eq!(s.landmarks[0].observations[1].confidence, Some(0.9));
    assert!((s.truth[0].pose.theta - (7.0 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
}

#[test]
fn custom_field_object_and_ignored_types() {
    let text = concat!(
        r#"{"type":"header","format":"claploc-scenario","version":1,"field":{"length":9,"width":6,"goal_area_length":1,"goal_area_width":3,"penalty_area_length":2,"penalty_area_width":5,"penalty_mark_distance":1.5,"centre_circle_diameter":1.5,"goal_width":2.6,"border":1},"ignore_types":["ball"]}"#,
        "\n",
        r#"{"type":"ball","t":0.1,"x":1}"#,
        "\n",
        r#"{"type":"truth","t":0.2,"x":0,"y":0,"theta":0}"#,
        "\n"
    );
    let s = read(text).unwrap();
    assert_eq!(s.header.field, FieldDimensions::KID_SIZE);
    assert_eq!(s.truth.len(), 1);
}

/// The table of malformed inputs: each line after the header, the
/// expected line number and a fragment of the expected message.
#[test]
fn malformed_inputs_give_file_line_and_reason() {
    let cases: &[(&str, usize, &str)] = &[
        // header problems (whole text given)
        ("", 0, "s.jsonl: empty file: the header line is missing"),
        ("\n\n", 0, "header line is missing"),
        (
            r#"{"type":"imu","t":0,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            1,
            "first record must be the header",
        ),
        (
            r#"{"type":"header","format":"other","version":1,"field":"adult-size"}"#,
            1,
            "key `format`",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":2,"field":"adult-size"}"#,
            1,
            "unsupported version 2",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","field":"adult-size"}"#,
            1,
            "missing key `version`",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1}"#,
            1,
            "missing key `field`",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"mini"}"#,
            1,
            "unknown preset \"mini\"",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":{"length":9}}"#,
            1,
            "field.width",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"spl","initial_pose":{"x":1,"y":2}}"#,
            1,
            "missing key `theta`",
        ),
        (
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"spl","ignore_types":"ball"}"#,
            1,
            "ignore_types",
        ),
        ("[1,2,3]", 1, "expected a JSON object"),
        ("{not json", 1, "bad JSON"),
    ];
    for (text, line, msg) in cases {
        let e = read(text).unwrap_err();
        assert_eq!(e.line, *line, "{text:?}: {e}");
        assert!(e.to_string().contains(msg), "{text:?}: {e}");
    }
    // record problems (after a good header and one good record)
    let body: &[(&str, &str)] = &[
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,NaN]}"#,
            "bad JSON",
        ),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,Infinity]}"#,
            "bad JSON",
        ),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,1e999]}"#,
            "bad JSON",
        ),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0],"accel":[0,0,0]}"#,
            "imu: key `gyro`: expected 3 numbers, got 2",
        ),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,"a"],"accel":[0,0,0]}"#,
            "key `gyro`: expected a number, got a string",
        ),
        (
            r#"{"type":"imu","t":1,"gyro":[0,0,0]}"#,
            "imu: missing key `accel`",
        ),
        (
            r#"{"type":"imu","gyro":[0,0,0],"accel":[0,0,0]}"#,
            "imu: missing key `t`",
        ),
        (
            r#"{"type":"imu","t":"1","gyro":[0,0,0],"accel":[0,0,0]}"#,
            "key `t`: expected a number, got a string",
        ),
        (
            r#"{"type":"imu","t":0.5,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            "time goes backwards",
        ),
        (
            r#"{"type":"truth","t":-1,"x":0,"y":0,"theta":0}"#,
            "negative time",
        ),
        (
            r#"{"type":"landmarks","t":1,"observations":[{"label":"Y","x":1,"y":1}]}"#,
            "unknown label \"Y\"",
        ),
        (
            r#"{"type":"landmarks","t":1,"observations":[{"label":3,"x":1,"y":1}]}"#,
            "key `label`: expected a string",
        ),
        (
            r#"{"type":"landmarks","t":1,"observations":[{"label":"L","y":1}]}"#,
            "observations[0]: missing key `x`",
        ),
        (
            r#"{"type":"landmarks","t":1,"observations":[{"label":"L","x":1,"y":1,"confidence":1.5}]}"#,
            "outside [0, 1]",
        ),
        (
            r#"{"type":"landmarks","t":1,"observations":{"label":"L"}}"#,
            "key `observations`: expected an array",
        ),
        (
            r#"{"type":"landmarks","t":1}"#,
            "missing key `observations`",
        ),
        (
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":1,"pos":[0,0,0]}]}"#,
            "key `contact`: expected a boolean",
        ),
        (
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},{"id":0,"contact":true,"pos":[0,0,0]}]}"#,
            "duplicate foot id 0",
        ),
        (
            r#"{"type":"kinematics","t":1,"feet":[{"id":-1,"contact":true,"pos":[0,0,0]}]}"#,
            "key `id`",
        ),
        (
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0],"cov":[-1,0,0]}]}"#,
            "must not be negative",
        ),
        (
            r#"{"type":"kinematics","t":1,"feet":[{},{},{},{},{}]}"#,
            "at most 4",
        ),
        (
            r#"{"type":"odometry","t":1,"x":0,"y":0}"#,
            "odometry: missing key `theta`",
        ),
        (
            r#"{"type":"odometry","t":1,"x":null,"y":0,"theta":0}"#,
            "expected a number, got null",
        ),
        (r#"{"type":"ball","t":1}"#, "unknown record type \"ball\""),
        (r#"{"t":1}"#, "missing key `type`"),
        (r#"{"type":7,"t":1}"#, "key `type`: expected a string"),
        (HEADER, "a second header"),
        ("\"just a string\"", "expected a JSON object"),
    ];
    for (line, msg) in body {
        let text = format!(
            "{HEADER}\n{}\n{line}\n",
            r#"{"type":"truth","t":0.75,"x":0,"y":0,"theta":0}"#
        );
        let e = read(&text).unwrap_err();
        assert_eq!(e.line, 3, "{line}: {e}");
        let s = e.to_string();
        assert!(s.starts_with("s.jsonl:3: "), "{s}");
        assert!(s.contains(msg), "{line}: got {s:?}, expected {msg:?}");
    }
}

#[test]
fn invalid_utf8_is_an_error_not_a_panic() {
    let mut bytes = format!("{HEADER}\n").into_bytes();
    bytes.extend_from_slice(b"{\"type\":\"imu\",\xff}\n");
    let e = Scenario::from_reader(&bytes[..], "s.jsonl").unwrap_err();
    assert_eq!(e.line, 2);
    assert!(e.message.contains("UTF-8"));
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    const GOOD: &[&str] = &[
        r#"{"type":"imu","t":1,"gyro":[0,0,0.01],"accel":[0.02,0,9.81]}"#,
        r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0.02,0.1,-0.85]}]}"#,
        r#"{"type":"landmarks","t":1,"observations":[{"label":"L","x":2.1,"y":0.8,"confidence":0.9}]}"#,
        r#"{"type":"odometry","t":1,"x":0.31,"y":-0.02,"theta":0.05}"#,
    ];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut input = format!("{HEADER}\n").into_bytes();
            input.extend_from_slice(&bytes);
            let _ = Scenario::from_reader(&input[..], "f");
            let _ = Scenario::from_reader(&bytes[..], "f");
        }

        #[test]
        fn mutated_lines_never_panic(which in 0usize..4, pos in 0usize..200, byte in any::<u8>(), cut in 0usize..200) {
            let mut line = GOOD[which].as_bytes().to_vec();
            let p = pos % line.len();
            line[p] = byte;
            line.truncate(cut.max(1).min(line.len()));
            let mut input = format!("{HEADER}\n").into_bytes();
            input.extend_from_slice(&line);
            input.push(b'\n');
            let _ = Scenario::from_reader(&input[..], "f");
        }
    }

    /// Lines of every hot kind, with optional keys, unknown keys and
    /// numbers in all the forms JSON allows.
    const HOT: &[&str] = &[
        r#"{"type":"imu","t":1,"gyro":[-0.0,1e-3,-2E+2],"accel":[0.02,0,9.81]}"#,
        r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0.02,0.1,-0.85],"cov":[9e-6,9e-6,9e-6]},{"id":3,"contact":false,"pos":[1,2,3],"cov":null,"x":[{}]}]}"#,
        r#"{"type":"landmarks","t":1,"observations":[{"label":"L","x":2.1,"y":0.8,"confidence":0.9},{"label":"G","x":-1,"y":5e0,"confidence":null}],"n":2}"#,
        r#"{"type":"odometry","t":1,"x":0.31,"y":-0.02,"theta":0.05,"note":"a\u00e9\n"}"#,
        r#"{ "type" : "truth" , "t" : 1.5 , "x" : 123456789012345678901234 , "y" : -0 , "theta" : 31.4 }"#,
    ];

    fn same_on_both_paths(input: &[u8]) -> Result<(), TestCaseError> {
        let fast = read_with(input, true);
        let strict = read_with(input, false);
        prop_assert_eq!(&fast, &strict, "{}", String::from_utf8_lossy(input));
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        /// The fast path changes nothing: mutated lines (a byte replaced,
        /// inserted or removed, the line cut) give the same records or the
        /// same FILE:LINE error on both paths.
        #[test]
        fn fast_and_strict_paths_agree_on_mutated_lines(
            which in 0usize..5,
            edits in proptest::collection::vec((0u8..3, 0usize..400, any::<u8>()), 0..3),
            cut in 0usize..400,
        ) {
            let mut line = HOT[which].as_bytes().to_vec();
            for (op, pos, byte) in edits {
                let p = pos % (line.len() + 1);
                match op {
                    0 if p < line.len() => line[p] = byte,
                    1 => line.insert(p, byte),
                    _ if p < line.len() => {
                        line.remove(p);
                    }
                    _ => {}
                }
            }
            line.truncate(cut.max(1).min(line.len()));
            let mut input = format!("{HEADER}\n{}\n", HOT[(which + 1) % HOT.len()]).into_bytes();
            input.extend_from_slice(&line);
            input.push(b'\n');
            same_on_both_paths(&input)?;
        }

        /// Written numbers of any magnitude read back to the same bits on
        /// both paths.
        #[test]
        fn fast_and_strict_paths_agree_on_written_records(
            bits in proptest::collection::vec(any::<u64>(), 12),
            t in 0.0f64..1e6,
            id in any::<u8>(),
            contact in any::<bool>(),
        ) {
            let v: Vec<f64> = bits
                .iter()
                .map(|&b| f64::from_bits(b))
                .map(|x| if x.is_finite() { x } else { 0.5 })
                .collect();
            let header = Header::for_preset("spl", None, "").unwrap();
            let mut w = crate::ScenarioWriter::new(Vec::new(), &header).unwrap();
            let records = [
                Record::Imu { t, gyro: [v[0], v[1], v[2]], accel: [v[3], v[4], v[5]] },
                Record::Kinematics {
                    t,
                    feet: vec![FootRecord {
                        id,
                        contact,
                        pos: [v[6], v[7], v[8]],
                        cov: Some([v[9].abs(), v[10].abs(), v[11].abs()]),
                    }],
                },
                Record::Odometry { t, pose: Pose::new(v[0], v[1], v[2]) },
                Record::Landmarks {
                    t,
                    observations: vec![Observation {
                        label: Label::X,
                        x: v[3],
                        y: v[4],
                        confidence: Some(v[5].abs().fract()),
                    }],
                },
                Record::Truth { t, pose: Pose::new(v[6], v[7], v[8]) },
            ];
            for r in &records {
                w.write(r).unwrap();
            }
            let bytes = w.finish().unwrap();
            same_on_both_paths(&bytes)?;
            let s = read_with(&bytes, true).unwrap();
            prop_assert_eq!(s.imu.len() + s.kinematics.len() + s.odometry.len()
                + s.landmarks.len() + s.truth.len(), 5);
            prop_assert_eq!(s.imu[0].gyro[0].to_bits(), v[0].to_bits());
        }
    }
}

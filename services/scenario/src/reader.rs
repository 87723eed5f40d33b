//! The strict streaming reader. A record line first tries the fast paths
//! (`canonical.rs`: the writer's own imu and kinematics lines; `fast.rs`:
//! any layout of the five record kinds), which answer only for lines this
//! strict path would accept, with the same record; every other line, and
//! every error message, is this path's.

use crate::fast::parse_hot;
use crate::{FORMAT_NAME, FORMAT_VERSION, FootRecord, Header, Observation, Record};
use claploc_geometry::Pose;
use rt_config::{FieldConfig, FieldDimensions};
use serde_json::{Map, Value};
use shared_types::{Label, MAX_FEET};
use std::fmt;
use std::io::BufRead;

/// A scenario error: `FILE:LINE: what is wrong` (line 0: the file as a whole).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// File name as given.
    pub file: String,
    /// 1-based line number; 0 when the error is not about a line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}:{}: {}", self.file, self.line, self.message)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Reads a scenario one record at a time.
pub struct ScenarioReader<R> {
    input: R,
    name: String,
    line_no: usize,
    buf: String,
    header: Header,
    last_t: f64,
    /// Try the typed fast path (`fast.rs`) before the strict path; off only
    /// in the tests that compare the two.
    fast_path: bool,
    /// Bytes read so far, line ends included.
    consumed: u64,
    /// The reader ends before a line that starts at or after this byte (a
    /// part of a file read on two threads, `load.rs`); `u64::MAX` otherwise.
    stop_at: u64,
    /// The first time checked for order (`load.rs` checks it against the end
    /// of the part before).
    first_t: Option<f64>,
}

type Res<T> = Result<T, String>;

impl<R: BufRead> ScenarioReader<R> {
    /// Opens a scenario: reads and checks the header line.
    pub fn new(input: R, name: &str) -> Result<Self, ScenarioError> {
        let mut r = Self {
            input,
            name: name.to_string(),
            line_no: 0,
            buf: String::with_capacity(512),
            header: Header {
                field_name: String::new(),
                field: FieldDimensions::ADULT_SIZE,
                initial_pose: None,
                description: String::new(),
                ignore_types: Vec::new(),
            },
            last_t: 0.0,
            fast_path: true,
            consumed: 0,
            stop_at: u64::MAX,
            first_t: None,
        };
        if !r.next_line()? {
            return Err(r.err_at(0, "empty file: the header line is missing"));
        }
        let obj = r.object()?;
        let ty = obj.get("type").and_then(Value::as_str).unwrap_or("");
        if ty != "header" {
            return Err(r.err("the first record must be the header (`\"type\":\"header\"`)"));
        }
        r.header = parse_header(&obj).map_err(|m| r.err(&m))?;
        Ok(r)
    }

    /// A reader of the second part of a file whose header is `header`:
    /// `input` starts at a line start after the header; line numbers count
    /// from that line, and time order is checked from there on (the caller
    /// checks [`Self::times`] against the end of the part before).
    pub(crate) fn continuing(input: R, name: &str, header: Header) -> Self {
        Self {
            input,
            name: name.to_string(),
            line_no: 0,
            buf: String::with_capacity(512),
            header,
            last_t: f64::NEG_INFINITY,
            fast_path: true,
            consumed: 0,
            stop_at: u64::MAX,
            first_t: None,
        }
    }

    /// Ends the reader before the first line that starts at or after byte
    /// `offset` of its input.
    pub(crate) fn stop_at(&mut self, offset: u64) {
        self.stop_at = offset;
    }

    /// The first record time checked for order, and the last.
    pub(crate) fn times(&self) -> (Option<f64>, f64) {
        (self.first_t, self.last_t)
    }

    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The next record; `Ok(None)` at the end of the file.
    pub fn next_record(&mut self) -> Result<Option<Record>, ScenarioError> {
        loop {
            if !self.next_line()? {
                return Ok(None);
            }
            if self.fast_path
                && let Some(rec) = parse_hot(self.line())
            {
                self.check_time(rec.t())?;
                return Ok(Some(rec));
            }
            let obj = self.object()?;
            let ty = match obj.get("type") {
                Some(Value::String(s)) => s.as_str(),
                Some(_) => return Err(self.err("key `type`: expected a string")),
                None => return Err(self.err("missing key `type`")),
            };
            let rec = match ty {
                "imu" => parse_imu(&obj),
                "kinematics" => parse_kinematics(&obj),
                "odometry" => parse_odometry(&obj),
                "landmarks" => parse_landmarks(&obj),
                "truth" => parse_truth(&obj),
                "header" => Err(
                    "a second header (the header must be the only one, on the first line)".into(),
                ),
                other => {
                    if self.header.ignore_types.iter().any(|t| t == other) {
                        // still keep time order when the ignored record has a time
                        if let Some(t) = obj.get("t").and_then(Value::as_f64) {
                            self.check_time(t)?;
                        }
                        continue;
                    }
                    Err(format!(
                        "unknown record type {other:?} (not listed in the header's ignore_types)"
                    ))
                }
            }
            .map_err(|m| self.err(&format!("{ty}: {m}")))?;
            self.check_time(rec.t())?;
            return Ok(Some(rec));
        }
    }

    fn check_time(&mut self, t: f64) -> Result<(), ScenarioError> {
        if t < self.last_t {
            return Err(self.err(&format!(
                "time goes backwards: t = {t} after t = {}",
                self.last_t
            )));
        }
        self.last_t = t;
        self.first_t.get_or_insert(t);
        Ok(())
    }

    /// Reads the next non-blank line into the buffer; `false` at the end.
    fn next_line(&mut self) -> Result<bool, ScenarioError> {
        loop {
            if self.consumed >= self.stop_at {
                return Ok(false);
            }
            self.buf.clear();
            let n = self.input.read_line(&mut self.buf).map_err(|e| {
                let line = self.line_no + 1;
                if e.kind() == std::io::ErrorKind::InvalidData {
                    self.err_at(line, "not valid UTF-8")
                } else {
                    self.err_at(line, &format!("read error: {e}"))
                }
            })?;
            if n == 0 {
                return Ok(false);
            }
            self.consumed += n as u64;
            self.line_no += 1;
            if !self.line().trim().is_empty() {
                return Ok(true);
            }
        }
    }

    /// The current line without its line end.
    fn line(&self) -> &str {
        self.buf.trim_end_matches(['\n', '\r'])
    }

    /// The current line as a JSON object (the strict path).
    fn object(&self) -> Result<Map<String, Value>, ScenarioError> {
        match serde_json::from_str::<Value>(self.line()) {
            Ok(Value::Object(m)) => Ok(m),
            Ok(_) => Err(self.err("expected a JSON object")),
            Err(e) => Err(self.err(&format!("bad JSON: {e}"))),
        }
    }

    fn err(&self, message: &str) -> ScenarioError {
        self.err_at(self.line_no, message)
    }

    fn err_at(&self, line: usize, message: &str) -> ScenarioError {
        ScenarioError {
            file: self.name.clone(),
            line,
            message: message.to_string(),
        }
    }
}

impl<R: BufRead> Iterator for ScenarioReader<R> {
    type Item = Result<Record, ScenarioError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_record().transpose()
    }
}

/// A JSON value's kind as error messages name it ("a string", "null").
pub fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn get<'a>(o: &'a Map<String, Value>, key: &str) -> Res<&'a Value> {
    o.get(key).ok_or_else(|| format!("missing key `{key}`"))
}

fn number(v: &Value, what: &str) -> Res<f64> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what}: not a finite number")),
        other => Err(format!(
            "{what}: expected a number, got {}",
            json_kind(other)
        )),
    }
}

fn num(o: &Map<String, Value>, key: &str) -> Res<f64> {
    number(get(o, key)?, &format!("key `{key}`"))
}

fn time(o: &Map<String, Value>) -> Res<f64> {
    let t = num(o, "t")?;
    if t < 0.0 {
        return Err(format!("key `t`: negative time {t}"));
    }
    Ok(t)
}

fn vec3(v: &Value, what: &str) -> Res<[f64; 3]> {
    let a = v.as_array().ok_or_else(|| {
        format!(
            "{what}: expected an array of 3 numbers, got {}",
            json_kind(v)
        )
    })?;
    if a.len() != 3 {
        return Err(format!("{what}: expected 3 numbers, got {}", a.len()));
    }
    Ok([
        number(&a[0], what)?,
        number(&a[1], what)?,
        number(&a[2], what)?,
    ])
}

fn pose_of(o: &Map<String, Value>) -> Res<Pose> {
    Ok(Pose::new(num(o, "x")?, num(o, "y")?, num(o, "theta")?))
}

fn parse_header(o: &Map<String, Value>) -> Res<Header> {
    match o.get("format") {
        Some(Value::String(s)) if s == FORMAT_NAME => {}
        Some(v) => {
            return Err(format!(
                "header: key `format`: expected \"{FORMAT_NAME}\", got {v}"
            ));
        }
        None => return Err("header: missing key `format`".into()),
    }
    match o.get("version") {
        Some(Value::Number(n)) if n.as_u64() == Some(FORMAT_VERSION) => {}
        Some(Value::Number(n)) => {
            return Err(format!(
                "header: unsupported version {n} (this reader reads version {FORMAT_VERSION})"
            ));
        }
        Some(v) => {
            return Err(format!(
                "header: key `version`: expected a number, got {}",
                json_kind(v)
            ));
        }
        None => return Err("header: missing key `version`".into()),
    }
    let (field_name, field) = match get(o, "field").map_err(|e| format!("header: {e}"))? {
        Value::String(name) => match FieldDimensions::preset(name) {
            Some(d) => (name.clone(), d),
            None => {
                return Err(format!(
                    "header: key `field`: unknown preset {name:?} (expected one of {}, or an object with the dimensions)",
                    FieldDimensions::PRESET_NAMES.join(", ")
                ));
            }
        },
        v @ Value::Object(_) => {
            let mut cfg: FieldConfig = serde_json::from_value(v.clone())
                .map_err(|e| format!("header: key `field`: {e}"))?;
            if v.get("preset").is_none() {
                cfg.preset = "custom".to_string();
            }
            let d = cfg.resolve("field").map_err(|e| format!("header: {e}"))?;
            (cfg.preset.clone(), d)
        }
        v => {
            return Err(format!(
                "header: key `field`: expected a preset name or an object, got {}",
                json_kind(v)
            ));
        }
    };
    let initial_pose = match o.get("initial_pose") {
        None | Some(Value::Null) => None,
        Some(Value::Object(p)) => {
            Some(pose_of(p).map_err(|e| format!("header: initial_pose: {e}"))?)
        }
        Some(v) => {
            return Err(format!(
                "header: key `initial_pose`: expected an object, got {}",
                json_kind(v)
            ));
        }
    };
    let description = match o.get("description") {
        None => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(format!(
                "header: key `description`: expected a string, got {}",
                json_kind(v)
            ));
        }
    };
    let ignore_types = match o.get("ignore_types") {
        None => Vec::new(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|t| {
                t.as_str().map(str::to_string).ok_or_else(|| {
                    "header: key `ignore_types`: expected an array of strings".to_string()
                })
            })
            .collect::<Res<Vec<_>>>()?,
        Some(v) => {
            return Err(format!(
                "header: key `ignore_types`: expected an array, got {}",
                json_kind(v)
            ));
        }
    };
    Ok(Header {
        field_name,
        field,
        initial_pose,
        description,
        ignore_types,
    })
}

fn parse_imu(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Imu {
        t: time(o)?,
        gyro: vec3(get(o, "gyro")?, "key `gyro`")?,
        accel: vec3(get(o, "accel")?, "key `accel`")?,
    })
}

fn parse_kinematics(o: &Map<String, Value>) -> Res<Record> {
    let t = time(o)?;
    let feet_v = get(o, "feet")?;
    let arr = feet_v
        .as_array()
        .ok_or_else(|| format!("key `feet`: expected an array, got {}", json_kind(feet_v)))?;
    if arr.len() > MAX_FEET {
        return Err(format!(
            "key `feet`: {} feet, at most {MAX_FEET} supported",
            arr.len()
        ));
    }
    let mut feet = Vec::with_capacity(arr.len());
    for (i, f) in arr.iter().enumerate() {
        let fo = f
            .as_object()
            .ok_or_else(|| format!("feet[{i}]: expected an object, got {}", json_kind(f)))?;
        let id = match get(fo, "id").map_err(|e| format!("feet[{i}]: {e}"))? {
            Value::Number(n) => {
                n.as_u64().filter(|&x| x <= u8::MAX as u64).ok_or_else(|| {
                    format!("feet[{i}]: key `id`: expected an integer 0-255, got {n}")
                })? as u8
            }
            v => {
                return Err(format!(
                    "feet[{i}]: key `id`: expected an integer, got {}",
                    json_kind(v)
                ));
            }
        };
        if feet.iter().any(|x: &FootRecord| x.id == id) {
            return Err(format!("feet[{i}]: duplicate foot id {id}"));
        }
        let contact = match get(fo, "contact").map_err(|e| format!("feet[{i}]: {e}"))? {
            Value::Bool(b) => *b,
            v => {
                return Err(format!(
                    "feet[{i}]: key `contact`: expected a boolean, got {}",
                    json_kind(v)
                ));
            }
        };
        let pos = vec3(
            get(fo, "pos").map_err(|e| format!("feet[{i}]: {e}"))?,
            &format!("feet[{i}]: key `pos`"),
        )?;
        let cov = match fo.get("cov") {
            None | Some(Value::Null) => None,
            Some(v) => {
                let c = vec3(v, &format!("feet[{i}]: key `cov`"))?;
                if c.iter().any(|&x| x < 0.0) {
                    return Err(format!(
                        "feet[{i}]: key `cov`: variances must not be negative"
                    ));
                }
                Some(c)
            }
        };
        feet.push(FootRecord {
            id,
            contact,
            pos,
            cov,
        });
    }
    Ok(Record::Kinematics { t, feet })
}

fn parse_odometry(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Odometry {
        t: time(o)?,
        pose: pose_of(o)?,
    })
}

fn parse_truth(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Truth {
        t: time(o)?,
        pose: pose_of(o)?,
    })
}

fn parse_landmarks(o: &Map<String, Value>) -> Res<Record> {
    let t = time(o)?;
    let v = get(o, "observations")?;
    let arr = v.as_array().ok_or_else(|| {
        format!(
            "key `observations`: expected an array, got {}",
            json_kind(v)
        )
    })?;
    let mut observations = Vec::with_capacity(arr.len());
    for (i, ob) in arr.iter().enumerate() {
        let oo = ob.as_object().ok_or_else(|| {
            format!(
                "observations[{i}]: expected an object, got {}",
                json_kind(ob)
            )
        })?;
        let label = match get(oo, "label").map_err(|e| format!("observations[{i}]: {e}"))? {
            Value::String(s) => Label::from_name(s).ok_or_else(|| {
                format!("observations[{i}]: unknown label {s:?} (expected L, T, X or G)")
            })?,
            v => {
                return Err(format!(
                    "observations[{i}]: key `label`: expected a string, got {}",
                    json_kind(v)
                ));
            }
        };
        let x = num(oo, "x").map_err(|e| format!("observations[{i}]: {e}"))?;
        let y = num(oo, "y").map_err(|e| format!("observations[{i}]: {e}"))?;
        let confidence = match oo.get("confidence") {
            None | Some(Value::Null) => None,
            Some(c) => {
                let c = number(c, &format!("observations[{i}]: key `confidence`"))?;
                if !(0.0..=1.0).contains(&c) {
                    return Err(format!(
                        "observations[{i}]: key `confidence`: {c} is outside [0, 1]"
                    ));
                }
                Some(c)
            }
        };
        observations.push(Observation {
            label,
            x,
            y,
            confidence,
        });
    }
    Ok(Record::Landmarks { t, observations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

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
}

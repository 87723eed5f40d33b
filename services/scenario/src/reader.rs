//! The strict streaming reader. A record line first tries the fast paths
//! (`canonical.rs`: the writer's own imu and kinematics lines; `fast.rs`:
//! any layout of the five record kinds), which answer only for lines this
//! strict path would accept, with the same record; every other line, and
//! every error message, is this path's (`strict.rs` parses each kind).

use crate::fast::parse_hot;
use crate::strict::{
    parse_header, parse_imu, parse_kinematics, parse_landmarks, parse_odometry, parse_reset,
    parse_truth,
};
use crate::{Header, Record};
use rt_config::FieldDimensions;
use serde_json::{Map, Value};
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
                "reset" => parse_reset(&obj),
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

#[cfg(test)]
mod tests;

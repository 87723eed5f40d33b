//! The writer's own layout of the two 500 Hz record kinds (imu and
//! kinematics, four lines in five of a simulated file), read back byte by
//! byte without serde.
//!
//! A line is taken here only when it is exactly what [`crate::ScenarioWriter`]
//! writes: no whitespace, keys in the writer's order, numbers in JSON's
//! grammar. Anything else (another layout, another kind, a value the strict
//! path would reject) answers `None`, and the line goes on to the typed
//! serde path (`fast.rs`) and, failing that, to the strict path, which owns
//! every error message.
//!
//! Numbers: a JSON number token is parsed by `core`'s `f64::from_str`,
//! which rounds correctly, as serde_json does with its `float_roundtrip`
//! feature (on in the workspace): for any decimal text both give the nearest
//! double, ties to even, so both paths hold the same bits (tested against
//! serde_json on random and on exactly-halfway numbers below). A token out of
//! range (`1e999`) is left to the strict path.

use crate::{FootRecord, Record};
use shared_types::MAX_FEET;

/// The record of an imu or kinematics line in the writer's layout, when the
/// strict path would accept it; `None` otherwise.
pub(crate) fn parse(text: &str) -> Option<Record> {
    let mut c = Cursor {
        b: text.as_bytes(),
        i: 0,
    };
    let record = if c.lit(b"{\"type\":\"imu\",\"t\":") {
        let t = c.time()?;
        c.expect(b",\"gyro\":")?;
        let gyro = c.vec3()?;
        c.expect(b",\"accel\":")?;
        let accel = c.vec3()?;
        Record::Imu { t, gyro, accel }
    } else if c.lit(b"{\"type\":\"kinematics\",\"t\":") {
        let t = c.time()?;
        c.expect(b",\"feet\":[")?;
        let mut feet: Vec<FootRecord> = Vec::with_capacity(2);
        if !c.lit(b"]") {
            loop {
                let foot = c.foot()?;
                // strict path: "at most MAX_FEET", "duplicate foot id"
                if feet.len() == MAX_FEET || feet.iter().any(|f| f.id == foot.id) {
                    return None;
                }
                feet.push(foot);
                if c.lit(b"]") {
                    break;
                }
                c.expect(b",")?;
            }
        }
        Record::Kinematics { t, feet }
    } else {
        return None;
    };
    c.expect(b"}")?;
    (c.i == c.b.len()).then_some(record)
}

struct Cursor<'a> {
    b: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    /// Consumes `s` when the text goes on with it.
    fn lit(&mut self, s: &[u8]) -> bool {
        let found = self.b[self.i..].starts_with(s);
        if found {
            self.i += s.len();
        }
        found
    }

    fn expect(&mut self, s: &[u8]) -> Option<()> {
        self.lit(s).then_some(())
    }

    fn digits(&mut self) -> usize {
        let start = self.i;
        while self.b.get(self.i).is_some_and(u8::is_ascii_digit) {
            self.i += 1;
        }
        self.i - start
    }

    /// The text of a JSON number: `-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`.
    fn number_text(&mut self) -> Option<&str> {
        let start = self.i;
        self.lit(b"-");
        match self.b.get(self.i) {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => {
                self.digits();
            }
            _ => return None,
        }
        if self.lit(b".") && self.digits() == 0 {
            return None;
        }
        if matches!(self.b.get(self.i), Some(b'e' | b'E')) {
            self.i += 1;
            if matches!(self.b.get(self.i), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if self.digits() == 0 {
                return None;
            }
        }
        // ASCII by construction
        std::str::from_utf8(&self.b[start..self.i]).ok()
    }

    /// A finite number (`1e999` is the strict path's error to report).
    fn number(&mut self) -> Option<f64> {
        let x: f64 = self.number_text()?.parse().ok()?;
        x.is_finite().then_some(x)
    }

    /// A record time: finite, not negative (strict path: `time`).
    fn time(&mut self) -> Option<f64> {
        self.number().filter(|&t| t >= 0.0)
    }

    fn vec3(&mut self) -> Option<[f64; 3]> {
        self.expect(b"[")?;
        let x = self.number()?;
        self.expect(b",")?;
        let y = self.number()?;
        self.expect(b",")?;
        let z = self.number()?;
        self.expect(b"]")?;
        Some([x, y, z])
    }

    /// `{"id":ID,"contact":BOOL,"pos":[..]}` with an optional `"cov":[..]`
    /// before the `}` (strict path: `parse_kinematics`).
    fn foot(&mut self) -> Option<FootRecord> {
        self.expect(b"{\"id\":")?;
        // a JSON integer 0-255: "0" or no leading zero
        let start = self.i;
        let n = self.digits();
        let text = &self.b[start..self.i];
        if n == 0 || n > 3 || (n > 1 && text[0] == b'0') {
            return None;
        }
        let id = text.iter().fold(0u32, |v, &d| v * 10 + u32::from(d - b'0'));
        let id = u8::try_from(id).ok()?;
        self.expect(b",\"contact\":")?;
        let contact = if self.lit(b"true") {
            true
        } else if self.lit(b"false") {
            false
        } else {
            return None;
        };
        self.expect(b",\"pos\":")?;
        let pos = self.vec3()?;
        let cov = if self.lit(b",\"cov\":") {
            let c = self.vec3()?;
            if c.iter().any(|&x| x < 0.0) {
                return None;
            }
            Some(c)
        } else {
            None
        };
        self.expect(b"}")?;
        Some(FootRecord {
            id,
            contact,
            pos,
            cov,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The canonical number parse against serde_json's (the strict path's).
    fn same_as_serde_json(text: &str) -> Result<(), TestCaseError> {
        let mut c = Cursor {
            b: text.as_bytes(),
            i: 0,
        };
        let ours = c.number().filter(|_| c.i == text.len());
        let theirs = serde_json::from_str::<f64>(text).ok();
        match (ours, theirs) {
            (Some(a), Some(b)) => prop_assert_eq!(a.to_bits(), b.to_bits(), "{}", text),
            // out of range: ours leaves it to the strict path, which rejects it
            (None, None) => {}
            (None, Some(b)) => prop_assert!(false, "{text}: serde_json reads {b:e}, we gave up"),
            (Some(a), None) => prop_assert!(false, "{text}: we read {a:e}, serde_json rejects"),
        }
        Ok(())
    }

    #[test]
    fn writer_lines_read_back() {
        let rec = parse(
            r#"{"type":"kinematics","t":0.002,"feet":[{"id":0,"contact":true,"pos":[-0.0025159619220575303,0.09728928173129131,-0.7572039189409867],"cov":[9e-6,9e-6,9e-6]},{"id":255,"contact":false,"pos":[1,2E+2,-0.0]}]}"#,
        );
        let Some(Record::Kinematics { t, feet }) = rec else {
            panic!("{rec:?}")
        };
        assert_eq!(t, 0.002);
        assert_eq!(feet.len(), 2);
        assert_eq!(feet[0].cov, Some([9e-6; 3]));
        assert_eq!(feet[1].id, 255);
        assert!(!feet[1].contact && feet[1].cov.is_none());
        assert!(feet[1].pos[2].is_sign_negative());
        let rec = parse(r#"{"type":"imu","t":0.0,"gyro":[0.1,-2,3e-300],"accel":[1,2,9.81]}"#);
        assert_eq!(
            rec,
            Some(Record::Imu {
                t: 0.0,
                gyro: [0.1, -2.0, 3e-300],
                accel: [1.0, 2.0, 9.81]
            })
        );
        let rec = parse(r#"{"type":"kinematics","t":1,"feet":[]}"#);
        assert_eq!(
            rec,
            Some(Record::Kinematics {
                t: 1.0,
                feet: vec![]
            })
        );
    }

    #[test]
    fn anything_else_goes_on() {
        for line in [
            // other layouts: whitespace, key order, an extra key, a line end
            r#"{"type": "imu","t":0,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"t":0,"type":"imu","gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":0,"gyro":[0,0,0],"accel":[0,0,0],"x":1}"#,
            "{\"type\":\"imu\",\"t\":0,\"gyro\":[0,0,0],\"accel\":[0,0,0]}\n",
            // other kinds
            r#"{"type":"truth","t":1,"x":0,"y":0,"theta":0}"#,
            // values the strict path rejects or reads otherwise
            r#"{"type":"imu","t":-1,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":01,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1.,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":.5,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":+1,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1e,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0,1e999],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0,inf],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0],"accel":[0,0,0]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":256,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":01,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":1.0,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":-1,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":1,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0],"cov":[0,-1,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},{"id":0,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},{"id":1,"contact":true,"pos":[0,0,0]},{"id":2,"contact":true,"pos":[0,0,0]},{"id":3,"contact":true,"pos":[0,0,0]},{"id":4,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0,0],"accel":[0,0,0]}}"#,
        ] {
            assert_eq!(parse(line), None, "{line}");
        }
    }

    #[test]
    fn halfway_numbers_round_to_even_as_serde_json() {
        // x in [2^40, 2^41): the midpoint to the next double is (2m + 1) 2^-13,
        // exactly (2m + 1) 5^13 / 10^13; also a hair above and below it
        let mut m: u64 = (1 << 52) + 12_345;
        for k in 0..2_000u64 {
            m = (m + k * 2_654_435_761) % (1 << 52) + (1 << 52);
            let n = (2 * m as u128 + 1) * 5u128.pow(13);
            let digits = n.to_string();
            let (int, frac) = digits.split_at(digits.len() - 13);
            for text in [
                format!("{int}.{frac}"),
                format!("{int}.{frac}1"),
                format!("{int}.{frac}e0"),
                format!("{digits}e-13"),
                format!("-{int}.{frac}"),
                format!("{int}.{}", &frac[..12]),
            ] {
                same_as_serde_json(&text).unwrap();
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5000))]
        #[test]
        fn numbers_are_serde_jsons(
            text in "-?(0|[1-9][0-9]{0,30})(\\.[0-9]{1,30})?([eE][+-]?[0-9]{1,3})?"
        ) {
            same_as_serde_json(&text)?;
        }

        #[test]
        fn written_numbers_are_serde_jsons(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            if x.is_finite() {
                same_as_serde_json(&format!("{x:?}"))?;
                same_as_serde_json(&format!("{x:e}"))?;
            }
        }
    }
}

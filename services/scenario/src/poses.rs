//! Poses CSV (the output of an offline run): header `t,x,y,theta[,extra...]`,
//! one row per pose. Columns are found by name; an optional `status` column
//! whose value is `not_localized` marks rows that carry no field pose yet.

use claploc_geometry::Pose;
use std::fmt;
use std::path::Path;

/// One row of a poses CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseRow {
    /// Time, s.
    pub t: f64,
    /// Pose, field frame.
    pub pose: Pose,
    /// False when the row's `status` says `not_localized`.
    pub localized: bool,
}

/// A poses CSV error: `FILE:LINE: what`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PosesError {
    /// File name.
    pub file: String,
    /// 1-based line; 0 for the file as a whole.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for PosesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}:{}: {}", self.file, self.line, self.message)
        }
    }
}

impl std::error::Error for PosesError {}

/// Reads a poses CSV file.
pub fn read_poses(path: &Path) -> Result<Vec<PoseRow>, PosesError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| PosesError {
        file: name.clone(),
        line: 0,
        message: format!("cannot read: {e}"),
    })?;
    read_poses_str(utf8(&bytes, &name)?, &name)
}

/// `bytes` as text, or the line of the first byte that is not UTF-8.
fn utf8<'a>(bytes: &'a [u8], name: &str) -> Result<&'a str, PosesError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let before = &bytes[..e.valid_up_to()];
        let line_start = before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        PosesError {
            file: name.to_string(),
            line: before.iter().filter(|&&b| b == b'\n').count() + 1,
            message: format!(
                "not UTF-8 text (byte {} of the line)",
                e.valid_up_to() - line_start + 1
            ),
        }
    })
}

/// Parses poses CSV text; `name` is used in errors.
pub fn read_poses_str(text: &str, name: &str) -> Result<Vec<PoseRow>, PosesError> {
    let err = |line: usize, message: String| PosesError {
        file: name.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate();
    let (header_index, header) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| {
            err(
                0,
                "empty file: the header line `t,x,y,theta` is missing".into(),
            )
        })?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let find = |n: &str| cols.iter().position(|c| *c == n);
    let (Some(ct), Some(cx), Some(cy), Some(ch)) = (find("t"), find("x"), find("y"), find("theta"))
    else {
        return Err(err(
            header_index + 1,
            format!("header {header:?} lacks one of the columns t, x, y, theta"),
        ));
    };
    let cs = find("status");
    let mut rows = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for (i, line) in lines {
        let no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != cols.len() {
            return Err(err(
                no,
                format!("{} fields, the header has {}", fields.len(), cols.len()),
            ));
        }
        let f = |c: usize, n: &str| -> Result<f64, PosesError> {
            let v: f64 = fields[c]
                .parse()
                .map_err(|_| err(no, format!("column `{n}`: {:?} is not a number", fields[c])))?;
            if !v.is_finite() {
                return Err(err(no, format!("column `{n}`: not a finite number")));
            }
            Ok(v)
        };
        let t = f(ct, "t")?;
        if t < last_t {
            return Err(err(
                no,
                format!("time goes backwards: t = {t} after t = {last_t}"),
            ));
        }
        last_t = t;
        let localized = cs.is_none_or(|c| fields[c] != "not_localized");
        rows.push(PoseRow {
            t,
            pose: Pose::new(f(cx, "x")?, f(cy, "y")?, f(ch, "theta")?),
            localized,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_by_column_name() {
        let rows = read_poses_str(
            "t,theta,y,x,status\n0.0,0.1,2,1,localized\n0.01,0.1,2,1,not_localized\n",
            "p",
        )
        .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].pose.x, 1.0);
        assert_eq!(rows[0].pose.y, 2.0);
        assert!(rows[0].localized && !rows[1].localized);
    }

    #[test]
    fn errors_name_the_line() {
        for (text, msg) in [
            ("", "header line"),
            ("a,b\n", "lacks one of the columns"),
            ("t,x,y,theta\n0,1,2\n", "p:2: 3 fields"),
            ("t,x,y,theta\n0,1,2,zz\n", "p:2: column `theta`"),
            (
                "t,x,y,theta\n1,1,2,0\n0,1,2,0\n",
                "p:3: time goes backwards",
            ),
            ("t,x,y,theta\n0,NaN,2,0\n", "not a finite number"),
            // the header after blank lines: its own line number
            ("\n  \n\na,b\n", "p:4: header"),
            ("\n\nt,x,y,theta\n0,1,2\n", "p:4: 3 fields"),
        ] {
            let e = read_poses_str(text, "p").unwrap_err().to_string();
            assert!(e.contains(msg), "{text:?}: {e}");
        }
    }

    #[test]
    fn invalid_utf8_names_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(&path, b"t,x,y,theta\n0,1,2,0\n0.01,1,\xff2,0\n").unwrap();
        let e = read_poses(&path).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(
            e.to_string()
                .contains(":3: not UTF-8 text (byte 8 of the line)"),
            "{e}"
        );
        // on the first line, and good files still read
        std::fs::write(&path, b"\xc3(t,x,y,theta\n").unwrap();
        assert_eq!(read_poses(&path).unwrap_err().line, 1);
        std::fs::write(&path, "t,x,y,theta\n0,1,2,0\n").unwrap();
        assert_eq!(read_poses(&path).unwrap().len(), 1);
    }
}

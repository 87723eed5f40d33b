//! Reading a scenario file on two threads: the file is cut at a line start
//! near its middle, each part is parsed by its own [`ScenarioReader`], and
//! the parts are joined. The result is the sequential reader's, always: the
//! second part is only kept when both parts read cleanly and the time order
//! holds across the cut; any problem there and the file is read again from
//! the start on one thread, so an error is the sequential reader's first
//! error with its line number. (An error in the first part already is: that
//! part is read exactly as the sequential reader reads it.)

use crate::{Scenario, ScenarioError, ScenarioReader};
use std::fs::File;
use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::Path;

/// Files smaller than this are read on one thread.
pub(crate) const PARALLEL_MIN_BYTES: u64 = 4 << 20;

const BUFFER: usize = 1 << 20;

fn open(path: &Path, name: &str) -> Result<File, ScenarioError> {
    File::open(path).map_err(|e| ScenarioError {
        file: name.to_string(),
        line: 0,
        message: format!("cannot open: {e}"),
    })
}

/// Reads `path` on one thread, or on two when it is large.
pub(crate) fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let name = path.display().to_string();
    let file = open(path, &name)?;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if len < PARALLEL_MIN_BYTES {
        return Scenario::from_reader(BufReader::with_capacity(BUFFER, file), &name);
    }
    load_in_two(path, file, len / 2)
}

/// Reads `path` (open as `file`) in two parts: lines starting before byte
/// `cut` on this thread, the others on a second one.
pub(crate) fn load_in_two(path: &Path, file: File, cut: u64) -> Result<Scenario, ScenarioError> {
    let name = path.display().to_string();
    let mut first = ScenarioReader::new(BufReader::with_capacity(BUFFER, file), &name)?;
    first.stop_at(cut);
    let header = first.header().clone();
    let joined = std::thread::scope(|scope| {
        let second = scope.spawn(|| read_second_part(path, &name, header, cut));
        let mut s = Scenario::new(first.header().clone());
        let first_part = (|| {
            while let Some(rec) = first.next_record()? {
                s.push(rec);
            }
            Ok::<_, ScenarioError>(())
        })();
        // the thread's answer is only looked at when the first part is clean
        let second = second.join();
        first_part?;
        let Ok(Some((mut rest, reader_times))) = second else {
            return Ok(None);
        };
        let (first_t, _) = reader_times;
        if first_t.is_some_and(|t| t < first.times().1) {
            return Ok(None);
        }
        s.append(&mut rest);
        Ok(Some(s))
    })?;
    match joined {
        Some(s) => Ok(s),
        // the second part has a problem: the sequential reader names it
        None => Scenario::from_reader(BufReader::with_capacity(BUFFER, open(path, &name)?), &name),
    }
}

/// The records of the lines starting at or after byte `cut` (the line
/// holding byte `cut - 1` belongs to the first part), and the reader's first
/// and last checked times; `None` on any error.
fn read_second_part(
    path: &Path,
    name: &str,
    header: crate::Header,
    cut: u64,
) -> Option<(Scenario, (Option<f64>, f64))> {
    let mut file = File::open(path).ok()?;
    file.seek(SeekFrom::Start(cut.checked_sub(1)?)).ok()?;
    let mut input = BufReader::with_capacity(BUFFER, file);
    // the rest of the line holding byte cut - 1, its '\n' included
    input.skip_until(b'\n').ok()?;
    let mut r = ScenarioReader::continuing(input, name, header.clone());
    let mut s = Scenario::new(header);
    while let Some(rec) = r.next_record().ok()? {
        s.push(rec);
    }
    Some((s, r.times()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    const GOOD: &[&str] = &[
        r#"{"type":"header","format":"claploc-scenario","version":1,"field":"spl","ignore_types":["ball"]}"#,
        r#"{"type":"imu","t":0,"gyro":[0,0,0.01],"accel":[0.02,0,9.81]}"#,
        r#"{"type":"kinematics","t":0,"feet":[{"id":0,"contact":true,"pos":[0.02,0.1,-0.85]}]}"#,
        "",
        r#"{"type":"ball","t":0.001}"#,
        r#"{"type":"odometry","t":0.002,"x":0.31,"y":-0.02,"theta":0.05}"#,
        "{\"type\":\"imu\",\"t\":0.002,\"gyro\":[0,0,0],\"accel\":[0,0,9.8]}\r",
        r#"{"type":"landmarks","t":0.002,"observations":[{"label":"L","x":2.1,"y":0.8}]}"#,
        r#"{"type":"ball"}"#,
        r#"{"type":"truth","t":0.004,"x":0,"y":0,"theta":0}"#,
        "   ",
        r#"{"type":"imu","t":0.004,"gyro":[0,0,0],"accel":[0,0,9.8]}"#,
        r#"{"type":"odometry","t":0.006,"x":0.32,"y":-0.02,"theta":0.05}"#,
        r#"{"type":"landmarks","t":0.006,"observations":[]}"#,
        r#"{"type":"truth","t":0.006,"x":0.01,"y":0,"theta":0}"#,
    ];

    fn file_of(text: &[u8]) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text).unwrap();
        f.flush().unwrap();
        f
    }

    fn sequential(f: &tempfile::NamedTempFile, text: &[u8]) -> Result<Scenario, ScenarioError> {
        Scenario::from_reader(text, &f.path().display().to_string())
    }

    /// Every cut, from inside the header to past the end, gives the
    /// sequential reader's answer.
    fn every_cut_is_sequential(text: &[u8]) {
        let f = file_of(text);
        let expected = sequential(&f, text);
        for cut in 1..=text.len() as u64 + 2 {
            let got = load_in_two(f.path(), File::open(f.path()).unwrap(), cut);
            assert_eq!(
                got,
                expected,
                "cut {cut} of {:?}",
                String::from_utf8_lossy(text)
            );
        }
    }

    fn lines(lines: &[&str]) -> Vec<u8> {
        let mut text = lines.join("\n").into_bytes();
        text.push(b'\n');
        text
    }

    #[test]
    fn a_good_file_reads_the_same_at_every_cut() {
        let text = lines(GOOD);
        every_cut_is_sequential(&text);
        // without the last line end, and with blank lines before the header
        every_cut_is_sequential(&text[..text.len() - 1]);
        let mut blank_first = b"\n \n".to_vec();
        blank_first.extend_from_slice(&text);
        every_cut_is_sequential(&blank_first);
    }

    #[test]
    fn a_bad_line_is_the_sequential_first_error_at_every_cut() {
        let bad: &[(usize, &str)] = &[
            (5, "{not json"),
            (
                12,
                r#"{"type":"imu","t":0.004,"gyro":[0,0],"accel":[0,0,9.8]}"#,
            ),
            // time backwards, right after and long after the line before
            (6, r#"{"type":"truth","t":0.001,"x":0,"y":0,"theta":0}"#),
            (14, r#"{"type":"truth","t":0.0,"x":0,"y":0,"theta":0}"#),
            // an ignored record's time counts for the order too
            (9, r#"{"type":"ball","t":-1}"#),
            (
                3,
                r#"{"type":"header","format":"claploc-scenario","version":1,"field":"spl"}"#,
            ),
            (10, r#"{"type":"unknown","t":1}"#),
        ];
        for &(at, line) in bad {
            let mut l = GOOD.to_vec();
            l.insert(at, line);
            let text = lines(&l);
            every_cut_is_sequential(&text);
            // and a second bad line later: still the first one is reported
            l.push(r#"{"t":1}"#);
            every_cut_is_sequential(&lines(&l));
        }
        let mut text = lines(GOOD);
        let p = text.len() - 20;
        text[p] = 0xff;
        every_cut_is_sequential(&text);
    }

    #[test]
    fn a_large_file_reads_on_two_threads_as_on_one() {
        let mut text = lines(&GOOD[..1]);
        let mut k = 0u64;
        while (text.len() as u64) < PARALLEL_MIN_BYTES + 1000 {
            let t = k as f64 * 0.002;
            text.extend_from_slice(
                format!(
                    "{{\"type\":\"imu\",\"t\":{t:?},\"gyro\":[{:?},0,0],\"accel\":[0,0,9.81]}}\n",
                    (k as f64).sin()
                )
                .as_bytes(),
            );
            k += 1;
        }
        let f = file_of(&text);
        let s = load(f.path()).unwrap();
        assert_eq!(s.imu.len() as u64, k);
        assert_eq!(Ok(s), sequential(&f, &text));
        // a bad line near the end: its line number, from the sequential reader
        let mut bad = text.clone();
        bad.extend_from_slice(b"{\"type\":\"imu\",\"t\":0,\"gyro\":[0,0,0],\"accel\":[0,0,0]}\n");
        let f = file_of(&bad);
        let e = load(f.path()).unwrap_err();
        assert_eq!(e.line as u64, k + 2, "{e}");
        assert!(e.message.contains("time goes backwards"), "{e}");
    }

    #[test]
    fn a_missing_file_is_an_error() {
        let e = Scenario::load(Path::new("/nonexistent/s.jsonl")).unwrap_err();
        assert_eq!(e.line, 0);
        assert!(
            e.to_string()
                .starts_with("/nonexistent/s.jsonl: cannot open"),
            "{e}"
        );
    }
}

//! Any bytes into the strict scenario reader: no panic; an error names a
//! line of the input.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match scenario::Scenario::from_reader(data, "fuzz.jsonl") {
        Ok(s) => {
            let _ = s.duration();
        }
        Err(e) => {
            let lines = data.split(|b| *b == b'\n').count();
            assert!(e.line <= lines + 1, "line {} of {lines}: {e}", e.line);
        }
    }
});

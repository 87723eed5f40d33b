//! A recording cut anywhere (its recorder killed): the input is 4 bytes of
//! a cut position, then a file (the MCAP magic prepended, as in
//! `trace_reader`). No panic, ever; an error names an offset within the
//! bytes. When the whole file reads complete, the file cut at the position
//! reads as a prefix of its records, with the cut named at or before the
//! end, or (cut before its channels) as an error at or before the cut.
#![no_main]

use claploc_trace::Trace;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let at = u32::from_le_bytes([data[0], data[1], data[2], data[3]]) as usize;
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    bytes.extend_from_slice(&data[4..]);
    let whole = match Trace::from_bytes(&bytes) {
        Ok(t) => t,
        Err(e) => {
            assert!(e.offset as usize <= bytes.len(), "{e}");
            return;
        }
    };
    let len = at % (bytes.len() + 1);
    match Trace::from_bytes(&bytes[..len]) {
        Ok(part) => {
            if len < bytes.len() || whole.cut.is_some() {
                let cut = part.cut.as_ref().expect("a cut file says so");
                assert!(cut.offset as usize <= len, "{cut}");
            }
            assert!(part.records.len() <= whole.records.len());
            assert_eq!(part.records[..], whole.records[..part.records.len()]);
            assert_eq!(part.services[..], whole.services[..part.services.len()]);
        }
        Err(e) => assert!(e.offset as usize <= len, "{e}"),
    }
});

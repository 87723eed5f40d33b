//! Any bytes into the trace reader: no panic; a trace it accepts writes
//! back to bytes it reads again as the same trace.
#![no_main]

use claploc_trace::Trace;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // the MCAP magic prepended: the fuzzer works on what follows it
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    bytes.extend_from_slice(data);
    if let Ok(t) = Trace::from_bytes(&bytes) {
        let written = t.to_bytes().expect("a trace read writes");
        let again = Trace::from_bytes(&written).expect("a written trace reads back");
        assert_eq!(again, t);
    }
});

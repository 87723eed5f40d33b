//! Any bytes into the binary datagram decoder (through `decode`, with the
//! magic prepended so the binary path is taken): no panic; an accepted
//! frame re-encodes to the same bytes when no label was dropped.
#![no_main]

use intake::udp::{DatagramDecoder, MAGIC, decode_binary, encode_binary};
use libfuzzer_sys::fuzz_target;
use rt_config::IntakeConfig;

fuzz_target!(|data: &[u8]| {
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(data);
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    let a = decoder.decode(&bytes);
    assert_eq!(a, decode_binary(&bytes));
    if let Ok(d) = a {
        for l in d.frame.landmarks() {
            assert!(l.x.is_finite() && l.y.is_finite());
            assert!((0.0..=1.0).contains(&l.confidence));
        }
        if d.dropped.iter().all(|n| *n == 0) {
            let t = d.frame.header.stamp_ns as f64 * 1e-9;
            let again = decode_binary(&encode_binary(t, d.frame.landmarks())).unwrap();
            assert_eq!(again.frame.landmarks(), d.frame.landmarks());
        }
    }
});

//! Any bytes into the JSON datagram decoder: no panic; an accepted frame
//! holds at most the capacity, finite values and confidences in [0, 1].
#![no_main]

use intake::udp::DatagramDecoder;
use libfuzzer_sys::fuzz_target;
use rt_config::IntakeConfig;

fuzz_target!(|data: &[u8]| {
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    if let Ok(d) = decoder.decode_json(data) {
        assert!(d.frame.count as usize <= shared_types::MAX_LANDMARKS);
        for l in d.frame.landmarks() {
            assert!(l.x.is_finite() && l.y.is_finite());
            assert!((0.0..=1.0).contains(&l.confidence));
        }
    }
});

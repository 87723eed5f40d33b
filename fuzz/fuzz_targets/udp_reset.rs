//! Any bytes into the datagram decoder of every form (frames and resets,
//! JSON and binary; here with the reset magic in front too): no panic; an
//! accepted reset has a known kind, at most 4 finite poses (some only for
//! set_pose) and a finite, non-negative spread.
#![no_main]

use intake::udp::{DatagramDecoder, Message, RESET_MAGIC};
use libfuzzer_sys::fuzz_target;
use rt_config::IntakeConfig;
use shared_types::{MAX_RESET_POSES, reset_kind};

fn check(m: &Message) {
    if let Message::Reset(r) = m {
        assert!(reset_kind::name(r.kind).is_some());
        assert!(r.count as usize <= MAX_RESET_POSES);
        assert_eq!(r.kind == reset_kind::SET_POSE, r.count > 0);
        for p in r.poses() {
            assert!(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite());
        }
        assert!(r.spread.iter().all(|s| s.is_finite() && *s >= 0.0));
    }
}

fuzz_target!(|data: &[u8]| {
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    if let Ok(m) = decoder.decode_message(data) {
        check(&m);
    }
    let mut b = RESET_MAGIC.to_vec();
    b.extend_from_slice(data);
    if let Ok(m) = decoder.decode_message(&b) {
        check(&m);
    }
});

//! Any bytes into the datagram decoder (here with the IMU and the
//! kinematics magic in front too): no panic; an accepted IMU sample is
//! finite, accepted kinematics have at most 4 feet with 0/1 flags, finite
//! values, no negative variance and distinct ids.
#![no_main]

use intake::udp::{DatagramDecoder, IMU_MAGIC, KINEMATICS_MAGIC, Message};
use libfuzzer_sys::fuzz_target;
use rt_config::IntakeConfig;
use shared_types::MAX_FEET;

fn check(m: &Message) {
    match m {
        Message::Imu(s) => assert!(s.gyro.iter().chain(&s.accel).all(|x| x.is_finite())),
        Message::Kinematics(k) => {
            assert!(k.count as usize <= MAX_FEET);
            for (i, f) in k.feet().iter().enumerate() {
                assert!(f.contact <= 1 && f.has_cov <= 1);
                assert!(f.pos.iter().chain(&f.cov).all(|x| x.is_finite()));
                assert!(f.cov.iter().all(|c| *c >= 0.0));
                assert!(k.feet()[..i].iter().all(|g| g.id != f.id));
            }
        }
        _ => {}
    }
}

fuzz_target!(|data: &[u8]| {
    let decoder = DatagramDecoder::new(&IntakeConfig::default());
    if let Ok(m) = decoder.decode_message(data) {
        check(&m);
    }
    for magic in [IMU_MAGIC, KINEMATICS_MAGIC] {
        let mut b = magic.to_vec();
        b.extend_from_slice(data);
        if let Ok(m) = decoder.decode_message(&b) {
            check(&m);
        }
    }
});

//! Readout.

use super::*;

#[test]
fn planar_covariance_at_the_origin_is_the_position_and_yaw_blocks() {
    let f = filter();
    let c = f.planar_covariance();
    let p = f.covariance();
    assert!((c[0] - p[(6, 6)]).abs() < 1e-18);
    assert!((c[4] - p[(7, 7)]).abs() < 1e-18);
    assert!((c[8] - p[(2, 2)]).abs() < 1e-18);
    let o = f.odometry();
    assert_eq!(o.orientation, [1.0, 0.0, 0.0, 0.0]);
    assert!(!o.fallen);
    let mut msg = shared_types::Odometry::default();
    o.fill_message(&mut msg);
    assert_eq!(msg.status, shared_types::odometry_status::VALID);
}

#[test]
fn fall_flag_follows_the_tilt() {
    let mut f = filter();
    f.rotation = exp(&Vector3::new(0.7, 0.0, 0.0));
    assert!(!f.fallen());
    f.rotation = exp(&Vector3::new(0.9, 0.0, 0.0));
    assert!(f.fallen());
    assert!((f.tilt() - 0.9).abs() < 1e-12);
}

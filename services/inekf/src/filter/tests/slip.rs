//! The slip detector and the consider update of a slipping foot.

use super::*;

const DT: f64 = 0.002;

/// The detector on a hard floor's contact model (`contact_noise` 0.002): a
/// foot that holds there wanders 1.5 mm over a stance, so a 2 cm slide
/// stands out. (Under the turf default the contact point takes such a
/// slide itself.)
fn filter() -> Inekf {
    Inekf::new(
        &Valid::new(InekfConfig {
            contact_noise: 0.002,
            ..InekfConfig::default()
        })
        .unwrap(),
        ImuHold::Previous,
    )
}

/// Standing level, both feet down 0.2 m apart; foot 0 slides sideways by
/// `slide` m (linearly over 0.3 s from t = 1 s, once the filter has learnt
/// where the feet are), foot 1 holds. The
/// measurements carry a deterministic +-1 mm wobble, within their noise.
fn stand(f: &mut Inekf, slide: f64, steps: usize) {
    for k in 0..steps {
        let t = k as f64 * DT;
        f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        let u = ((t - 1.0) / 0.3).clamp(0.0, 1.0);
        let wobble = 0.001 * (k as f64 * 1.7).sin();
        let feet = [
            foot(0, true, [wobble, 0.1 + slide * u, -0.6]),
            foot(1, true, [-wobble, -0.1, -0.6 + wobble]),
        ];
        f.kinematics(t, &feet).unwrap();
    }
}

#[test]
fn a_foot_sliding_in_stance_is_found_slipping_and_a_holding_one_is_not() {
    let mut f = filter();
    stand(&mut f, 0.02, 700);
    assert_eq!(f.slipping(0), Some(true), "{:?}", f.slip_statistic(0));
    assert_eq!(f.slipping(1), Some(false));
    let gate = InekfConfig::default().slip_gate;
    assert!(
        f.slip_statistic(1).unwrap() < gate,
        "{:?}",
        f.slip_statistic(1)
    );

    let mut still = filter();
    stand(&mut still, 0.0, 700);
    assert_eq!(
        still.slipping(0),
        Some(false),
        "{:?}",
        still.slip_statistic(0)
    );
    assert_eq!(still.slipping(1), Some(false));
    // A lift-off and a new touchdown start the foot as holding again.
    let t = 700.0 * DT;
    f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    f.kinematics(
        t,
        &[
            foot(0, false, [0.0, 0.1, -0.6]),
            foot(1, true, [0.0, -0.1, -0.6]),
        ],
    )
    .unwrap();
    f.imu(t + DT, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    f.kinematics(
        t + DT,
        &[
            foot(0, true, [0.0, 0.1, -0.6]),
            foot(1, true, [0.0, -0.1, -0.6]),
        ],
    )
    .unwrap();
    assert_eq!(f.slipping(0), Some(false));
}

#[test]
fn a_slipping_foot_leaves_the_yaw_and_the_vertical_gyro_bias_to_the_gyro() {
    let mut f = filter();
    stand(&mut f, 0.02, 650);
    assert_eq!(f.slipping(0), Some(true));
    // One more sliding measurement.
    let t = 650.0 * DT;
    f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
    let before = f.clone();
    let feet = [
        foot(0, true, [0.0, 0.125, -0.6]),
        foot(1, true, [0.0, -0.1, -0.6]),
    ];
    f.kinematics(t, &feet).unwrap();
    assert!(f.check_covariance().is_ok());
    assert!(
        (f.yaw() - before.yaw()).abs() < 1e-9,
        "yaw moved by {}",
        f.yaw() - before.yaw()
    );
    let u = before.rotation.row(2).transpose();
    let db = f.gyro_bias - before.gyro_bias;
    assert!(
        u.dot(&db).abs() < 1e-15,
        "vertical bias moved by {}",
        u.dot(&db)
    );
    // The measurement corrected the rest of the state.
    assert!((f.position - before.position).norm() > 1e-5);
    // Joseph form of the consider gain: the variance of the world yaw stays.
    let (p0, p1) = (before.covariance()[(2, 2)], f.covariance()[(2, 2)]);
    assert!((p1 - p0).abs() <= 1e-12 * p0, "{p0} -> {p1}");

    // The same measurement of a holding foot informs the yaw.
    let mut holding = before.clone();
    holding.slipping = [false; CAPACITY];
    holding.kinematics(t, &feet).unwrap();
    let p_holding = holding.covariance()[(2, 2)];
    assert!(p_holding < p0 * (1.0 - 1e-9), "{p0} -> {p_holding}");
}

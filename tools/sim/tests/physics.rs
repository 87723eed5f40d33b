//! Physical consistency: the noiseless IMU integrates back onto the truth,
//! stance feet stay put, unfelt jumps are unfelt.

use claploc_sim::so3::{self, Mat3, Vec3};
use claploc_sim::{GRAVITY, SimOptions, Simulator, TrajectoryKind};
use scenario::{Record, Scenario};

const DT: f64 = 0.002;

fn noiseless(kind: TrajectoryKind) -> SimOptions {
    SimOptions {
        trajectory: kind,
        laps: 1,
        ..SimOptions::default()
    }
    .noiseless()
}

/// `sum_n [phi]x^n / (n + m)!`, summed term by term (independent of the
/// simulator's closed forms).
fn gamma_series(phi: &Vec3, m: u32) -> Mat3 {
    let k = [
        [0.0, -phi[2], phi[1]],
        [phi[2], 0.0, -phi[0]],
        [-phi[1], phi[0], 0.0],
    ];
    let mut fact: f64 = (1..=m).map(f64::from).product();
    let mut term = so3::IDENTITY;
    let mut sum = term.map(|row| row.map(|x| x / fact));
    for n in 1..20u32 {
        term = so3::mul(&term, &k);
        fact *= f64::from(n + m);
        for i in 0..3 {
            for j in 0..3 {
                sum[i][j] += term[i][j] / fact;
            }
        }
    }
    sum
}

/// Integrates the IMU exactly under zero-order hold (each sample constant
/// until the next) from the header's initial pose at rest and returns the
/// largest planar position and heading error against the truth records,
/// plus the integrated state at the end.
fn integrate(s: &Scenario, body_height: f64) -> (f64, f64, Vec3, Mat3) {
    let p0 = s.header.initial_pose.expect("initial pose");
    let mut r = so3::rot_z(p0.theta);
    let mut p = [p0.x, p0.y, body_height];
    let mut v = [0.0; 3];
    let mut truth = s.truth.iter().peekable();
    let (mut max_pos, mut max_yaw) = (0.0f64, 0.0f64);
    for imu in &s.imu {
        while let Some(tr) = truth.peek() {
            if tr.t > imu.t + 1e-9 {
                break;
            }
            assert!((tr.t - imu.t).abs() < 1e-9, "truth off the imu grid");
            max_pos = max_pos.max((p[0] - tr.pose.x).hypot(p[1] - tr.pose.y));
            let yaw = claploc_geometry::angle_diff(so3::yaw_of(&r), tr.pose.theta).abs();
            max_yaw = max_yaw.max(yaw);
            truth.next();
        }
        let phi = imu.gyro.map(|w| w * DT);
        let dv = so3::mul_vec(&r, &so3::mul_vec(&gamma_series(&phi, 1), &imu.accel));
        let dp = so3::mul_vec(&r, &so3::mul_vec(&gamma_series(&phi, 2), &imu.accel));
        p = std::array::from_fn(|i| p[i] + v[i] * DT + (dp[i] + 0.5 * GRAVITY[i]) * DT * DT);
        v = std::array::from_fn(|i| v[i] + (dv[i] + GRAVITY[i]) * DT);
        r = so3::mul(&r, &so3::exp(&phi));
    }
    (max_pos, max_yaw, p, r)
}

#[test]
fn noiseless_imu_integrates_onto_the_truth() {
    for kind in [
        TrajectoryKind::Box,
        TrajectoryKind::C,
        TrajectoryKind::X,
        TrajectoryKind::Zigzag,
        TrajectoryKind::Tour,
        TrajectoryKind::Spin,
    ] {
        let opts = noiseless(kind);
        let s = claploc_sim::generate(&opts).unwrap();
        assert_eq!(s.imu.len(), s.kinematics.len());
        assert!(s.truth.len() * 5 >= s.imu.len() - 5);
        let (pos, yaw, _, _) = integrate(&s, opts.body_height);
        assert!(pos < 1e-6, "{kind:?}: position error {pos} m");
        assert!(yaw < 1e-8, "{kind:?}: heading error {yaw} rad");
    }
}

#[test]
fn a_swaying_torso_integrates_onto_the_truth_too() {
    for kind in [TrajectoryKind::C, TrajectoryKind::Tour] {
        let opts = SimOptions {
            sway_roll: 3f64.to_radians(),
            sway_pitch: 2f64.to_radians(),
            ..noiseless(kind)
        };
        let s = claploc_sim::generate(&opts).unwrap();
        let (pos, yaw, _, _) = integrate(&s, opts.body_height);
        assert!(pos < 1e-6, "{kind:?}: position error {pos} m");
        assert!(yaw < 1e-8, "{kind:?}: heading error {yaw} rad");
        // the gyro sees the sway: roll rate while walking
        let roll_rate = s.imu.iter().map(|i| i.gyro[0].abs()).fold(0.0, f64::max);
        assert!(roll_rate > 0.1, "{kind:?}: no roll rate ({roll_rate})");
    }
}

#[test]
fn a_yawing_torso_integrates_onto_the_truth_and_swings_its_heading() {
    // the torso yaws +-2 degrees once per two steps on top of the path's
    // heading: the IMU still integrates exactly onto the truth, whose
    // heading swings while the robot walks straight
    let yaw_amp = 2f64.to_radians();
    let opts = SimOptions {
        sway_roll: 2f64.to_radians(),
        sway_yaw: yaw_amp,
        ..noiseless(TrajectoryKind::Tour)
    };
    let s = claploc_sim::generate(&opts).unwrap();
    let (pos, yaw, _, _) = integrate(&s, opts.body_height);
    assert!(pos < 1e-6, "position error {pos} m");
    assert!(yaw < 1e-8, "heading error {yaw} rad");
    // the tour's first leg is straight: the heading swings by the amplitude
    // about its mean there (after the start ramp)
    let straight: Vec<f64> = s
        .truth
        .iter()
        .filter(|p| p.t > 4.0 && p.t < 10.0)
        .map(|p| p.pose.theta)
        .collect();
    let mean = straight.iter().sum::<f64>() / straight.len() as f64;
    let swing = straight
        .iter()
        .map(|t| (t - mean).abs())
        .fold(0.0, f64::max);
    assert!(
        (swing - yaw_amp).abs() < 0.15 * yaw_amp,
        "swing {} deg",
        swing.to_degrees()
    );
    let still = SimOptions {
        sway_yaw: 0.0,
        ..opts
    };
    let s = claploc_sim::generate(&still).unwrap();
    let swing = s
        .truth
        .iter()
        .filter(|p| p.t > 4.0 && p.t < 10.0)
        .map(|p| (p.pose.theta - mean).abs())
        .fold(0.0, f64::max);
    assert!(swing < 0.1 * yaw_amp, "no yaw sway: {swing} rad");
}

#[test]
fn an_omnidirectional_walk_integrates_onto_the_truth_and_steps_sideways() {
    // the torso faces up to 80 degrees off the direction of walking: the
    // IMU still integrates exactly onto the truth, and the legs' motion in
    // the body frame has a sideways part as large as the forward one
    let opts = SimOptions {
        walk_yaw: 80f64.to_radians(),
        walk_yaw_period: 12.0,
        ..noiseless(TrajectoryKind::Tour)
    };
    let s = claploc_sim::generate(&opts).unwrap();
    let (pos, yaw, _, _) = integrate(&s, opts.body_height);
    assert!(pos < 1e-6, "position error {pos} m");
    assert!(yaw < 1e-8, "heading error {yaw} rad");
    // the walking direction against the torso's heading, from the truth
    let off = s
        .truth
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (&w[0].pose, &w[1].pose);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            (dx.hypot(dy) > 1e-4)
                .then(|| claploc_geometry::wrap_angle(dy.atan2(dx) - b.theta).abs())
        })
        .fold(0.0, f64::max);
    assert!(
        off > 70f64.to_radians(),
        "largest offset {} deg",
        off.to_degrees()
    );
}

#[test]
fn a_fall_without_slip_integrates_too_and_tilts_beyond_60_degrees() {
    let opts = SimOptions {
        fall_at: Some(15.0),
        ..noiseless(TrajectoryKind::Box)
    };
    let s = claploc_sim::generate(&opts).unwrap();
    let (pos, yaw, _, _) = integrate(&s, opts.body_height);
    assert!(pos < 1e-6 && yaw < 1e-8, "{pos} {yaw}");
    // lying: gravity seen along the body x axis (tilt > 60 degrees)
    let lying = s.imu.iter().filter(|i| {
        let n = (i.accel[0].powi(2) + i.accel[1].powi(2) + i.accel[2].powi(2)).sqrt();
        (i.accel[2] / n).acos() > 60f64.to_radians()
    });
    assert!(
        lying.count() as f64 * DT > 1.5,
        "not lying for the lie duration"
    );
    // nothing seen while down
    let down: Vec<_> = s
        .landmarks
        .iter()
        .filter(|f| f.t > 16.5 && f.t < 18.0)
        .collect();
    assert!(!down.is_empty() && down.iter().all(|f| f.observations.is_empty()));
}

#[test]
fn slip_and_kidnap_are_in_the_truth_only() {
    let slip = 0.6;
    let opts = SimOptions {
        fall_at: Some(15.0),
        fall_heading_change: slip,
        ..noiseless(TrajectoryKind::Box)
    };
    let s = claploc_sim::generate(&opts).unwrap();
    let (_, _, _, r) = integrate(&s, opts.body_height);
    let last = s.truth.last().unwrap().pose.theta;
    // the IMU did not feel the slip: its heading is off by exactly the slip
    let off = claploc_geometry::angle_diff(last, so3::yaw_of(&r));
    assert!((off - slip).abs() < 1e-8, "{off}");
    // neither did the odometry
    let o = s.odometry.last().unwrap().pose.theta;
    let first = s.header.initial_pose.unwrap().theta;
    assert!((claploc_geometry::angle_diff(last, o + first) - slip).abs() < 1e-8);

    let opts = noiseless(TrajectoryKind::Kidnap);
    let s = claploc_sim::generate(&opts).unwrap();
    let jumps: Vec<_> = s
        .truth
        .windows(2)
        .filter(|w| w[0].pose.distance(&w[1].pose) > 0.5)
        .collect();
    assert_eq!(jumps.len(), 1, "one kidnap");
    assert!(jumps[0][1].pose.x < 0.0, "put down in the other half");
    let odom_steps = s
        .odometry
        .windows(2)
        .map(|w| w[0].pose.distance(&w[1].pose))
        .fold(0.0, f64::max);
    assert!(odom_steps < 0.01, "odometry jumped {odom_steps} m");

    let opts = SimOptions {
        kidnap_target: claploc_sim::KidnapTarget::SameHalf,
        kidnap_at: Some(30.0),
        duration: Some(80.0),
        ..noiseless(TrajectoryKind::Kidnap)
    };
    let s = claploc_sim::generate(&opts).unwrap();
    let jump = s
        .truth
        .windows(2)
        .find(|w| w[0].pose.distance(&w[1].pose) > 0.5)
        .expect("a kidnap");
    assert!(
        jump[0].t < 30.0 && jump[1].t >= 30.0 && jump[1].t < 30.0 + 0.011,
        "kidnapped at {}",
        jump[1].t
    );
    assert!(
        jump[1].pose.x > 0.0 && jump[1].pose.x < 4.0,
        "{:?}",
        jump[1].pose
    );
}

#[test]
fn a_kidnapped_robot_stands_on_its_own_feet() {
    // picked up and put down elsewhere, a kidnap and the game's placements
    // (penalty, half time): the feet go with the body, so no foot is ever
    // farther from it than a leg reaches (it was 4.6 m after a placement,
    // a contact the InEKF had to take)
    for opts in [
        noiseless(TrajectoryKind::Kidnap),
        SimOptions {
            trajectory: TrajectoryKind::Game,
            duration: Some(120.0),
            ..SimOptions::default()
        },
    ] {
        let s = claploc_sim::generate(&opts).unwrap();
        let reach = opts.body_height + 0.3;
        for k in &s.kinematics {
            for f in &k.feet {
                let d = f.pos.iter().map(|x| x * x).sum::<f64>().sqrt();
                assert!(
                    d < reach,
                    "{:?} at {} s: foot {} at {d:.2} m (contact {})",
                    opts.trajectory,
                    k.t,
                    f.id,
                    f.contact
                );
            }
        }
    }
}

#[test]
fn noiseless_stance_feet_stay_fixed_in_the_world() {
    for kind in [
        TrajectoryKind::Box,
        TrajectoryKind::Spin,
        TrajectoryKind::Zigzag,
    ] {
        let mut sim = Simulator::new(noiseless(kind)).unwrap();
        let mut anchored: [Option<Vec3>; 2] = [None, None];
        let mut stance_ticks = [0u64; 2];
        let mut swings = [0u64; 2];
        while !sim.finished() {
            let state = sim.true_state();
            let mut feet = None;
            sim.advance_to(state.t, &mut |r| {
                if let Record::Kinematics { feet: f, .. } = r {
                    feet = Some(f.clone());
                }
            });
            for f in feet.expect("kinematics every tick") {
                let i = usize::from(f.id);
                if !f.contact {
                    if anchored[i].take().is_some() {
                        swings[i] += 1;
                    }
                    continue;
                }
                let rp = so3::mul_vec(&state.r, &f.pos);
                let world: Vec3 = std::array::from_fn(|j| rp[j] + state.p[j]);
                assert!(
                    world[2].abs() < 1e-9,
                    "{kind:?}: stance foot off the ground"
                );
                match anchored[i] {
                    Some(d) => {
                        let e = (0..3).map(|j| (d[j] - world[j]).abs()).fold(0.0, f64::max);
                        assert!(e < 1e-9, "{kind:?} foot {i} slid {e} m at t {}", state.t);
                    }
                    None => anchored[i] = Some(world),
                }
                stance_ticks[i] += 1;
            }
        }
        assert!(
            swings[0] > 10 && swings[1] > 10,
            "{kind:?}: feet did not walk {swings:?}"
        );
        assert!(stance_ticks.iter().all(|&n| n > 1000));
    }
}

#[test]
fn double_support_and_alternating_stance() {
    let s = claploc_sim::generate(&noiseless(TrajectoryKind::Box)).unwrap();
    let mut both = 0;
    for k in &s.kinematics {
        let contacts = k.feet.iter().filter(|f| f.contact).count();
        assert!(
            contacts >= 1,
            "no foot on the ground at {} while upright",
            k.t
        );
        if contacts == 2 {
            both += 1;
        }
    }
    assert!(both > 0 && both < s.kinematics.len());
}

use super::*;
use claploc_geometry::wrap_angle;

fn timeline(opts: &SimOptions) -> Timeline {
    Timeline::build(opts, &opts.field_dimensions().unwrap()).unwrap()
}

#[test]
fn velocity_is_the_derivative_of_position() {
    for kind in TrajectoryKind::ALL.map(|(k, _)| k) {
        let opts = SimOptions {
            trajectory: kind,
            laps: 1,
            fall_at: Some(12.0),
            fall_heading_change: 0.5,
            ..SimOptions::default()
        };
        let tl = timeline(&opts);
        let h = 1e-5;
        let mut t = 0.013;
        while t < tl.route_end() {
            if tl.jump_between(t - h, t + h).is_none() {
                let a = tl.eval(t - h);
                let b = tl.eval(t + h);
                let m = tl.eval(t);
                for i in 0..3 {
                    let fd = (b.p[i] - a.p[i]) / (2.0 * h);
                    assert!(
                        (fd - m.v[i]).abs() < 1e-4,
                        "{kind:?} t {t} axis {i}: {fd} vs {}",
                        m.v[i]
                    );
                }
            }
            t += 0.0731;
        }
    }
}

#[test]
fn fall_tilts_beyond_60_degrees_and_slip_turns_the_truth() {
    let opts = SimOptions {
        fall_at: Some(10.0),
        fall_heading_change: 0.7,
        ..SimOptions::default()
    };
    let tl = timeline(&opts);
    let (t_slip, j) = tl.jumps[0];
    let before = tl.eval(t_slip - opts.lie_duration / 2.0 - FALL_TIME - 1e-9);
    assert!(before.upright);
    assert!((j.theta - 0.7).abs() < 1e-12);
    let down = tl.eval(t_slip - 0.1);
    assert!(!down.upright && so3::tilt_of(&down.r) > 60f64.to_radians());
    // after getting up and turning back, heading as before the fall
    let mut t = t_slip;
    while !tl.eval(t).upright {
        t += 0.01;
    }
    let up = tl.eval(t);
    assert!((wrap_angle(so3::yaw_of(&up.r) - before.ground.theta) - 0.7).abs() < 1e-4);
    // the turn back (2 * 0.7 / turn_rate s) ends at the heading of the fall
    let back = tl.eval(t + 1.4 / opts.turn_rate);
    assert!(wrap_angle(so3::yaw_of(&back.r) - before.ground.theta).abs() < 1e-3);
}

#[test]
fn omnidirectional_walking_turns_the_torso_off_the_walk_and_back_at_its_ends() {
    let walk_yaw = 1.0;
    for kind in TrajectoryKind::ALL.map(|(k, _)| k) {
        let opts = SimOptions {
            trajectory: kind,
            laps: 1,
            walk_yaw,
            walk_yaw_period: 10.0,
            ..SimOptions::default()
        };
        let tl = timeline(&opts);
        let plain = timeline(&SimOptions {
            walk_yaw: 0.0,
            ..opts.clone()
        });
        let (mut largest, mut t) = (0.0f64, 0.0);
        while t < tl.route_end() {
            let (m, p) = (tl.eval(t), plain.eval(t));
            // the same ground track, the torso (and the feet's heading) turned
            assert!((m.p[0] - p.p[0]).abs() < 1e-12 && (m.p[1] - p.p[1]).abs() < 1e-12);
            let off = wrap_angle(so3::yaw_of(&m.r) - so3::yaw_of(&p.r));
            assert!((wrap_angle(m.ground.theta - p.ground.theta) - off).abs() < 1e-9);
            assert!(off.abs() <= walk_yaw + 1e-9, "{kind:?} t {t}: {off}");
            // standing and turning in place: along the route
            let speed = m.v[0].hypot(m.v[1]);
            if speed < 1e-9 {
                assert!(off.abs() < 1e-9, "{kind:?} t {t}: {off} at rest");
            }
            largest = largest.max(off.abs());
            t += 0.05;
        }
        assert!(largest > 0.5, "{kind:?}: {largest}");
    }
}

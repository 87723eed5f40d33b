//! `claploc inekf`: the contact-aided InEKF over a scenario's imu and
//! kinematics records, one CSV row of 3-D state per IMU record.

use claploc_inekf::{ImuHold, Inekf, run_scenario};
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// Which IMU sample integrates each interval.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HoldArg {
    /// The sample at the interval's start (zero-order hold, the reference
    /// implementation's choice).
    Previous,
    /// The sample at the interval's end.
    Current,
}

/// Arguments of `claploc inekf`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (JSON Lines, format v1) with imu (and kinematics) records.
    #[arg(long)]
    scenario: PathBuf,
    /// States CSV to write:
    /// t,qw,qx,qy,qz,vx,vy,vz,px,py,pz,bgx,bgy,bgz,bax,bay,baz.
    #[arg(long, short = 'o', visible_alias = "out", value_name = "FILE")]
    output: PathBuf,
    /// Which IMU sample integrates each interval.
    #[arg(long, value_enum, default_value = "previous")]
    imu_hold: HoldArg,
    /// Config file (TOML); built-in defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// The CSV header line.
pub const HEADER: &str = "t,qw,qx,qy,qz,vx,vy,vz,px,py,pz,bgx,bgy,bgz,bax,bay,baz";

fn write_row(w: &mut impl Write, t: f64, f: &Inekf) -> std::io::Result<()> {
    let q = f.quaternion();
    let (v, p, bg, ba) = (f.velocity(), f.position(), f.gyro_bias(), f.accel_bias());
    writeln!(
        w,
        "{t},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        q[0], q[1], q[2], q[3], v.x, v.y, v.z, p.x, p.y, p.z, bg.x, bg.y, bg.z, ba.x, ba.y, ba.z
    )
}

/// Runs the command.
pub fn run(a: Args) -> Result<(), String> {
    let config =
        rt_config::Config::load_or_default(a.config.as_deref()).map_err(|e| e.to_string())?;
    let s = scenario::Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    if s.imu.is_empty() {
        return Err(format!("{}: no imu records", a.scenario.display()));
    }
    let hold = match a.imu_hold {
        HoldArg::Previous => ImuHold::Previous,
        HoldArg::Current => ImuHold::Current,
    };
    let file =
        std::fs::File::create(&a.output).map_err(|e| format!("{}: {e}", a.output.display()))?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let mut io_result = writeln!(w, "{HEADER}");
    let summary = run_scenario(
        &s,
        &config.inekf,
        hold,
        s.header.initial_pose.as_ref(),
        |t, f| {
            if io_result.is_ok() {
                io_result = write_row(&mut w, t, f);
            }
        },
    )
    .map_err(|e| e.to_string())?;
    io_result
        .and_then(|()| w.flush())
        .map_err(|e| format!("{}: {e}", a.output.display()))?;
    if summary.rejected.total() > 0 {
        eprintln!(
            "claploc inekf: {} imu and {} kinematics records; rejected: {}",
            summary.imu_records, summary.kinematics_records, summary.rejected
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use claploc_geometry::Pose;
    use scenario::{FootRecord, Header, Record, ScenarioWriter};

    fn standing_scenario(path: &std::path::Path) {
        let header =
            Header::for_preset("adult-size", Some(Pose::new(-3.0, 1.0, 0.5)), "standing").unwrap();
        let mut w = ScenarioWriter::new(std::fs::File::create(path).unwrap(), &header).unwrap();
        for k in 0..100 {
            let t = k as f64 * 0.002;
            let recs = [
                Record::Imu {
                    t,
                    gyro: [0.0; 3],
                    accel: [0.0, 0.0, 9.81],
                },
                Record::Kinematics {
                    t,
                    feet: vec![FootRecord {
                        id: 0,
                        contact: true,
                        pos: [0.0, 0.1, -0.7],
                        cov: None,
                    }],
                },
            ];
            for r in recs {
                w.write(&r).unwrap();
            }
        }
        w.finish().unwrap();
    }

    #[test]
    fn writes_one_row_per_imu_record_from_the_initial_pose() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("s.jsonl");
        let output = dir.path().join("states.csv");
        standing_scenario(&scenario);
        run(Args {
            scenario,
            output: output.clone(),
            imu_hold: HoldArg::Previous,
            config: None,
        })
        .unwrap();
        let text = std::fs::read_to_string(&output).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 100);
        let last = rows.last().unwrap();
        assert_eq!(last.len(), 17);
        assert!((last[0] - 0.198).abs() < 1e-12);
        // qw, qz of a 0.5 rad yaw; position at the header's pose.
        assert!((last[1] - 0.25f64.cos()).abs() < 1e-9 && (last[4] - 0.25f64.sin()).abs() < 1e-9);
        assert!((last[8] + 3.0).abs() < 1e-9 && (last[9] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_scenario_without_imu_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let scenario = dir.path().join("s.jsonl");
        let header = Header::for_preset("adult-size", None, "empty").unwrap();
        ScenarioWriter::new(std::fs::File::create(&scenario).unwrap(), &header)
            .unwrap()
            .finish()
            .unwrap();
        let e = run(Args {
            scenario,
            output: dir.path().join("o.csv"),
            imu_hold: HoldArg::Current,
            config: None,
        })
        .err()
        .unwrap();
        assert!(e.contains("no imu records"), "{e}");
    }
}

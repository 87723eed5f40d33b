//! The robot: the simulator, or a scenario file played back.

use super::Args;
use claploc_geometry::Pose;
use claploc_sim::{SimOptions, Simulator};
use rt_config::{Config, FieldDimensions};
use scenario::{Record, Scenario};

/// Where the robot's data comes from.
pub(super) enum Robot {
    Sim(Box<Simulator>),
    File { records: Vec<Record>, next: usize },
}

impl Robot {
    pub(super) fn advance_to(&mut self, t: f64, out: &mut impl FnMut(&Record)) {
        match self {
            Robot::Sim(sim) => sim.advance_to(t, out),
            Robot::File { records, next } => {
                while *next < records.len() && records[*next].t() <= t {
                    out(&records[*next]);
                    *next += 1;
                }
            }
        }
    }

    pub(super) fn finished(&self) -> bool {
        match self {
            Robot::Sim(sim) => sim.finished(),
            Robot::File { records, next } => *next >= records.len(),
        }
    }
}

pub(super) struct RobotSource {
    pub(super) robot: Robot,
    pub(super) field: FieldDimensions,
    pub(super) initial_pose: Option<Pose>,
    pub(super) length_s: f64,
    pub(super) description: String,
}

pub(super) fn robot_source(a: &Args, config: &Config) -> Result<RobotSource, String> {
    if let Some(path) = &a.scenario {
        let s = Scenario::load(path).map_err(|e| e.to_string())?;
        let length_s = s.duration();
        return Ok(RobotSource {
            field: s.header.field,
            initial_pose: s.header.initial_pose,
            description: format!("scenario {}", path.display()),
            length_s,
            robot: Robot::File {
                records: s.records(),
                next: 0,
            },
        });
    }
    let field = config.field_dimensions().map_err(|e| e.to_string())?;
    let preset = config.field.preset.clone();
    if FieldDimensions::preset(&preset) != Some(field) {
        return Err(format!(
            "the simulator knows the preset fields only ({}); the config's field is custom: pass --scenario",
            FieldDimensions::PRESET_NAMES.join(", ")
        ));
    }
    let opts = SimOptions {
        seed: a.seed,
        field: preset,
        duration: Some(a.duration * a.speed + 0.5),
        vision: config.vision.clone(),
        // the range-dependent error of the config's vision model, the one the
        // services assume (the simulator's default is the paper's uniform
        // +-0.5 m simulation, which needs config/sim-uniform.toml)
        noise: claploc_sim::VisionNoise::PaperReal,
        ..SimOptions::default()
    };
    let description = format!(
        "simulated robot ({} walk at {} m/s on the {} field, camera {} Hz, paper-real noise, seed {})",
        opts.trajectory.name(),
        opts.speed,
        opts.field,
        opts.vision_hz,
        opts.seed
    );
    let sim = Simulator::new(opts).map_err(|e| e.to_string())?;
    let header = sim.header();
    Ok(RobotSource {
        field: header.field,
        initial_pose: header.initial_pose,
        description,
        length_s: sim.duration(),
        robot: Robot::Sim(Box::new(sim)),
    })
}

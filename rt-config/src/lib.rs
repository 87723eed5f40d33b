//! claploc's one typed configuration.
//!
//! A TOML file, every section and key optional with a documented default
//! (see `config/default.toml`), unknown keys rejected. [`Config::load`] parses
//! and validates; its errors name the file, the key and what is wrong.
//! Algorithms take their section by reference and never read files or the
//! environment themselves.
#![warn(missing_docs)]

mod baselines;
mod calibration;
mod clap;
mod error;
mod field;
mod fusion;
mod gamecontroller;
mod inekf;
mod intake;
mod localize;
mod ros2;
mod runtime;
mod valid;
mod view;
mod vision;

use serde::{Deserialize, Serialize};
use std::path::Path;

pub use crate::clap::{ClapConfig, MergeConfig, VerifierConfig};
pub use baselines::{AmclConfig, IlmConfig};
pub use calibration::{CalibrationConfig, CalibrationFile};
pub use error::{ConfigError, Validator};
pub use field::{FieldConfig, FieldDimensions, LandmarkMap, MapLandmark};
pub use fusion::FusionConfig;
pub use gamecontroller::{GameControllerConfig, GameControllerProtocol};
pub use inekf::InekfConfig;
pub use intake::{CameraMount, Cidr, IntakeConfig, KeepOrder};
pub use localize::{LocalizeConfig, StartPrior};
pub use ros2::{Ros2Config, Ros2ServiceMapping, Ros2Stamps};
pub use runtime::{MAX_PREFIX_LEN, RuntimeConfig, ServiceSettings};
pub use valid::{Section, Valid};
pub use view::ViewConfig;
pub use vision::VisionConfig;

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[field]`: field preset or dimensions.
    pub field: FieldConfig,
    /// `[vision]`: vision error model and observation limits.
    pub vision: VisionConfig,
    /// `[localize]`: start prior and output rate.
    pub localize: LocalizeConfig,
    /// `[clap]`: pair hypotheses and the local cluster.
    pub clap: ClapConfig,
    /// `[verifier]`: the global K-means verifier.
    pub verifier: VerifierConfig,
    /// `[merge]`: the reset policy.
    pub merge: MergeConfig,
    /// `[inekf]`: the invariant EKF.
    pub inekf: InekfConfig,
    /// `[fusion]`: the particle filter.
    pub fusion: FusionConfig,
    /// `[amcl]`: the augmented MCL baseline.
    pub amcl: AmclConfig,
    /// `[ilm]`: the Iterative Landmark Matching baseline (with and without RANSAC).
    pub ilm: IlmConfig,
    /// `[intake]`: validation and pacing of landmark frames.
    pub intake: IntakeConfig,
    /// `[runtime]`: the real-time service processes (prefix, health, pinning).
    pub runtime: RuntimeConfig,
    /// `[gamecontroller]`: the GameController listener.
    pub gamecontroller: GameControllerConfig,
    /// `[ros2]`: the ROS 2 bridge.
    pub ros2: Ros2Config,
    /// `[view]`: the live Foxglove view.
    pub view: ViewConfig,
    /// `[calibration]`: the camera's online calibration.
    pub calibration: CalibrationConfig,
}

impl Config {
    /// Parses TOML text and validates it. `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: Option<&Path>) -> Result<Config, ConfigError> {
        let with_file = |e: ConfigError| match origin {
            Some(p) => e.in_file(p),
            None => e,
        };
        let config: Config = toml::from_str(text).map_err(|e| {
            let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
            let msg = e.message().to_string();
            let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_default();
            with_file(ConfigError::key(
                key,
                if line > 0 {
                    format!("{msg} (line {line}, column {col})")
                } else {
                    msg
                },
            ))
        })?;
        config.validate().map_err(with_file)?;
        Ok(config)
    }

    /// Loads and validates a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::key("", format!("cannot read config: {e}")).in_file(path))?;
        Self::from_toml_str(&text, Some(path))
    }

    /// Loads `path` when given, the defaults otherwise.
    pub fn load_or_default(path: Option<&Path>) -> Result<Config, ConfigError> {
        match path {
            Some(p) => Self::load(p),
            None => Ok(Config::default()),
        }
    }

    /// Checks every section; the first error wins.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.field.resolve("field")?;
        let mut v = Validator::new();
        self.vision.validate(&mut v);
        self.localize.validate(&mut v);
        self.clap.validate(&mut v);
        self.verifier.validate(&mut v);
        self.merge.validate(&mut v);
        self.inekf.validate(&mut v);
        self.fusion.validate(&mut v);
        self.amcl.validate(&mut v);
        self.ilm.validate(&mut v);
        self.intake.validate(&mut v);
        self.runtime.validate(&mut v);
        self.gamecontroller.validate(&mut v);
        self.ros2.validate(&mut v);
        self.view.validate(&mut v);
        self.calibration.validate(&mut v);
        v.check(
            self.merge.delta_c <= 4.0 * self.clap.delta_t,
            "merge.delta_c",
            "must not exceed 4 x clap.delta_t (a disagreement larger than the local window cannot be measured)",
        );
        v.finish()
    }

    /// The field dimensions (validated at load, so this cannot fail afterwards
    /// for a loaded config; a hand-built one may still be invalid).
    pub fn field_dimensions(&self) -> Result<FieldDimensions, ConfigError> {
        self.field.resolve("field")
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}

/// Best effort dotted key of the line an error points at (`[section]` + key).
fn key_at(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let mut section = String::new();
    for line in before.lines() {
        let t = line.trim();
        if t.starts_with('[') && t.ends_with(']') {
            section = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
    }
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line = text[line_start..].lines().next().unwrap_or("");
    let key = line.split('=').next().unwrap_or("").trim();
    let key = if key.starts_with('[') { "" } else { key };
    match (section.is_empty(), key.is_empty()) {
        (true, _) => key.to_string(),
        (false, true) => section,
        (false, false) => format!("{section}.{key}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        Config::from_toml_str(text, Some(Path::new("robot.toml")))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(Config::from_toml_str("", None).unwrap(), Config::default());
    }

    #[test]
    fn errors_name_file_key_and_problem() {
        let cases: &[(&str, &[&str])] = &[
            (
                "[clap]\ndelta_tt = 1.0\n",
                &["robot.toml", "clap", "unknown field"],
            ),
            (
                "[clap]\ndelta_t = -1.0\n",
                &["robot.toml", "clap.delta_t", "positive"],
            ),
            ("[clap]\ndelta_t = nan\n", &["clap.delta_t", "finite"]),
            (
                "[gamecontroller]\nenabled = true\n",
                &["gamecontroller.enabled", "gamecontroller.team"],
            ),
            ("[clap]\ndelta_t = \"big\"\n", &["clap.delta_t", "line 2"]),
            (
                "[verifier]\nrate_hz = 0.0\n",
                &["verifier.rate_hz", "positive"],
            ),
            (
                "[view]\naddress = \"localhost\"\n",
                &["view.address", "IP:PORT"],
            ),
            ("[view]\nclient_backlog = 0\n", &["view.client_backlog"]),
            (
                "[verifier]\ntrim_share = 0.95\n",
                &["verifier.trim_share", "within"],
            ),
            (
                "[field]\npreset = \"mini\"\n",
                &["field.preset", "unknown preset"],
            ),
            (
                "[field]\npreset = \"custom\"\nlength = 10.0\n",
                &["field.width", "missing"],
            ),
            ("[field]\nwidth = inf\n", &["field.width", "finite"]),
            (
                "[field]\ngoal_area_width = 7.0\n",
                &["field.goal_area_width"],
            ),
            ("[merge]\ndelta_c = 100.0\n", &["merge.delta_c", "exceed"]),
            (
                "[clap]\nmax_landmarks = 1\n",
                &["clap.max_landmarks", "within"],
            ),
            (
                "[clap]\nmax_hypotheses = 100000\n",
                &["clap.max_hypotheses"],
            ),
            (
                "[vision]\nerror_bands = [[4.0, 0.03], [2.0, 0.01]]\n",
                &["vision.error_bands[1]", "ascending"],
            ),
            ("[vision]\nmax_range = 0\n", &["vision.max_range"]),
            (
                "[localize]\nstart_prior = \"left\"\n",
                &["localize.start_prior"],
            ),
            (
                "[localize]\noutput_hz = 50.0\n",
                &["localize.output_hz", "100"],
            ),
            ("[inekf]\nmax_feet = 9\n", &["inekf.max_feet"]),
            ("[fusion]\nparticles = 0\n", &["fusion.particles"]),
            ("[nonsense]\n", &["unknown field"]),
            ("clap = 3\n", &["clap"]),
        ];
        for (text, needles) in cases {
            let e = err(text);
            for n in *needles {
                assert!(e.contains(n), "config {text:?}: error {e:?} lacks {n:?}");
            }
        }
    }

    #[test]
    fn missing_file_is_a_clear_error() {
        let e = Config::load(Path::new("/nonexistent/claploc.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nonexistent/claploc.toml") && e.contains("cannot read"),
            "{e}"
        );
    }

    #[test]
    fn every_shipped_config_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") && !path.ends_with("iceoryx2.toml") {
                Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 1, "no config files found in {}", dir.display());
    }

    #[test]
    fn default_toml_equals_the_built_in_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/default.toml");
        assert_eq!(Config::load(&path).unwrap(), Config::default());
    }
}

//! The localization methods by name: one place that turns a method, a config
//! and a scenario header into a ready [`Localizer`], shared by
//! `claploc localize` and `claploc experiment`.

use claploc_offline::{Calibrated, ClapLocalizer, DeadReckoning, Localizer, config_for};
use rt_config::Config;
use scenario::Header;

/// Localization methods.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, clap::ValueEnum)]
pub enum Method {
    /// Dead reckoning from the header's initial pose.
    Odometry,
    /// Baseline: augmented Monte Carlo localization (Probabilistic Robotics table 8.3), `[amcl]`.
    Amcl,
    /// Baseline: Iterative Landmark Matching (an ICP variant), `[ilm]`.
    Ilm,
    /// Baseline: ILM after RANSAC over the associations, `[ilm]`.
    IlmRansac,
    /// CLAP: pair hypotheses, local cluster, global verifier, merge (the paper).
    Clap,
}

impl Method {
    /// Every method, in the order tables list them (CLAP last, as the paper's comparison).
    pub const ALL: [Method; 5] = [
        Method::Odometry,
        Method::Amcl,
        Method::Ilm,
        Method::IlmRansac,
        Method::Clap,
    ];

    /// The command-line name (`--method NAME`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Odometry => "odometry",
            Method::Amcl => "amcl",
            Method::Ilm => "ilm",
            Method::IlmRansac => "ilm-ransac",
            Method::Clap => "clap",
        }
    }
}

/// A localizer of `method` for a scenario with `header`, configured by
/// `config` (its field replaced by the header's, see [`config_for`]),
/// started from the header's initial pose when there is one. A baseline
/// (AMCL, ILM) gets its frames corrected with the calibration file at
/// `calibration.path` when the calibration is on and the file exists
/// ([`Calibrated`]); CLAP reads that file itself as its starting point.
pub fn build(
    method: Method,
    config: &Config,
    header: &Header,
) -> Result<Box<dyn Localizer>, String> {
    let config = config_for(config, header);
    let initial = header.initial_pose;
    let map = || header.field.landmark_map();
    let e = |e: &dyn std::fmt::Display| format!("{}: {e}", method.name());
    let baseline: Box<dyn Localizer> = match method {
        Method::Odometry => Box::new(DeadReckoning::new(initial)),
        Method::Amcl => {
            Box::new(claploc_baselines::Amcl::new(&config, &map(), initial).map_err(|x| e(&x))?)
        }
        Method::Ilm | Method::IlmRansac => {
            let variant = if method == Method::Ilm {
                claploc_baselines::IlmVariant::Plain
            } else {
                claploc_baselines::IlmVariant::Ransac
            };
            Box::new(
                claploc_baselines::Ilm::new(&config, &map(), initial, variant)
                    .map_err(|x| e(&x))?,
            )
        }
        Method::Clap => {
            return Ok(Box::new(
                ClapLocalizer::new(&config, initial).map_err(|x| e(&x))?,
            ));
        }
    };
    calibrated(method, &config, baseline)
}

/// `baseline` with its frames corrected by the calibration file, when the
/// calibration is on, a path is set and the file is there (a missing file:
/// nothing learned yet, the frames as they are; a broken one: an error
/// naming the file and key, as at CLAP's start).
fn calibrated(
    method: Method,
    config: &Config,
    baseline: Box<dyn Localizer>,
) -> Result<Box<dyn Localizer>, String> {
    let c = &config.calibration;
    if method == Method::Odometry || !c.enabled || c.path.is_empty() {
        return Ok(baseline);
    }
    let file = rt_config::CalibrationFile::load(std::path::Path::new(&c.path))
        .map_err(|x| format!("{}: {x}", method.name()))?;
    Ok(match file {
        Some(f) => Box::new(Calibrated::new(baseline, &f, c)),
        None => baseline,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;
    use rt_config::FieldConfig;

    #[test]
    fn names_are_the_command_line_names() {
        for m in Method::ALL {
            let v = m.to_possible_value().expect("every method is listed");
            assert_eq!(v.get_name(), m.name());
        }
    }

    #[test]
    fn a_baseline_takes_the_calibration_file_and_a_broken_one_is_an_error() {
        let header = Header::for_preset("adult-size", None, "").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("calibration.toml");
        let mut config = Config::default();
        config.calibration.path = path.display().to_string();
        // no file yet: the frames as they are
        let summary = |m, config: &Config| build(m, config, &header).unwrap().summary();
        assert_eq!(summary(Method::Amcl, &config), None);
        let file = rt_config::CalibrationFile::from_values([
            [1.03, 0.001],
            [0.0175, 0.002],
            [0.045, 0.003],
            [0.0, 1.0],
        ]);
        std::fs::write(&path, file.to_toml()).unwrap();
        for m in [Method::Amcl, Method::Ilm, Method::IlmRansac] {
            let s = summary(m, &config).unwrap_or_default();
            assert!(
                s.contains("range scale 1.0300") && s.contains("45 ms"),
                "{}: {s}",
                m.name()
            );
        }
        // dead reckoning has no frames; CLAP reads the file itself
        assert_eq!(summary(Method::Odometry, &config), None);
        assert!(
            !summary(Method::Clap, &config)
                .unwrap_or_default()
                .contains("calibration file")
        );
        // the calibration off: the file is not read
        config.calibration.enabled = false;
        assert_eq!(summary(Method::Amcl, &config), None);
        config.calibration.enabled = true;
        std::fs::write(&path, "range_scale = \"far\"\n").unwrap();
        let err = build(Method::Amcl, &config, &header).err().unwrap();
        assert!(
            err.starts_with("amcl: ") && err.contains("calibration.toml"),
            "{err}"
        );
    }

    #[test]
    fn every_method_builds_for_a_preset_field() {
        let header = Header::for_preset(
            "adult-size",
            Some(claploc_geometry::Pose::new(3.0, -1.0, 0.5)),
            "",
        )
        .unwrap();
        let config = Config {
            field: FieldConfig::from_dimensions(
                &rt_config::FieldDimensions::preset("kid-size").unwrap(),
            ),
            ..Config::default()
        };
        // the header's field wins over the config's
        let used = config_for(&config, &header).field;
        assert_eq!(used, FieldConfig::from_dimensions(&header.field));
        assert_ne!(used, config.field);
        for m in Method::ALL {
            let loc = build(m, &config, &header).unwrap();
            let p = loc.output().pose;
            assert!(p.is_finite(), "{}: {p:?}", m.name());
        }
    }
}

//! `[calibration]`: the online estimator of the camera's range scale,
//! bearing (yaw) offset and frame latency (docs/calibration.md).

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// `[calibration]`: how the camera's errors are learned and applied.
///
/// The three quantities, each with a prior (the identity, or the persisted
/// file's values), bounds, and the data's own estimate:
/// * **range scale** `k`: a detection at true body-frame point `b` reads
///   `k R(beta) b`; from the distances between the frame's matched
///   detections against the map's distances;
/// * **bearing offset** `beta`, rad: from the direction the fixes move in
///   against the direction the odometry moves in, over `bearing_baseline_s`;
/// * **frame latency** `L`, s (a frame's stamp minus its exposure): from
///   the fixes' heading against the odometry's, regressed on the yaw rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Learn and apply the calibration. When false the detections enter
    /// CLAP as they are (the persisted file is neither read nor written).
    /// Default true: every real camera has these errors; on data without
    /// them the estimator stays at about the identity (docs/calibration.md).
    pub enabled: bool,
    /// File the learned calibration is written to on clean shutdown of
    /// `claploc-clap-local` and read from at its start (TOML). Empty: not
    /// persisted. Default "".
    pub path: String,
    /// Time constant of the estimator's memory, s: older evidence fades
    /// with `exp(-age / memory_s)`, so a calibration that drifts during a
    /// match is followed. Default 600.
    pub memory_s: f64,
    /// Evidence is averaged in batches of this length, s; the batches count
    /// as independent samples for the estimates' standard deviations (the
    /// detection noise is correlated over a few frames). Default 0.5.
    pub batch_s: f64,
    /// Time after the pose was last reset, not localized, fallen or
    /// undecided before frames teach the estimator again, s. Default 3.
    pub settle_s: f64,
    /// Apply the learned bearing offset. Its evidence is the direction the
    /// fixes move in against the odometry's, and an odometry that crabs
    /// (walks a little sideways of where it says) shows the same way: on an
    /// exact camera such a crab is learned as a bearing and costs heading
    /// (docs/calibration.md, "Limits"). false keeps the bearing at its
    /// prior (the identity, or the persisted file's) while the range scale
    /// and the latency are still learned; the estimate is still published.
    /// Default false: on walks with a real humanoid's odometry and an exact
    /// camera, learning it cost up to 0.4 deg of heading; turn it on where
    /// the odometry's walking direction is known to be true and the camera's
    /// yaw is not.
    pub learn_bearing: bool,
    /// Time between the two fixes whose displacement gives the bearing
    /// offset, s (the odometry must hold its direction over it; longer averages the fixes' noise better). Default 6.
    pub bearing_baseline_s: f64,
    /// Learn and apply the tilt the detector leaves in its ground
    /// projection: a monocular detector that puts each pixel's ray on the
    /// ground as if the camera were level reads a point at range `r` under
    /// a torso tilt `t` towards it at `r / (1 - kappa r t)`, `kappa` the
    /// inverse of the camera height it assumes; the body's attitude at the
    /// exposure (the odometry's orientation) takes it out. A stereo camera,
    /// or a detector that projects with the attitude, leaves none, and the
    /// estimate stays at about 0. Default true.
    pub learn_tilt: bool,
    /// Prior standard deviation of the tilt coefficient `kappa`, 1/m.
    /// Default 1.
    pub tilt_prior_std: f64,
    /// Largest tilt coefficient applied, 1/m (a camera height of at least
    /// its inverse). Default 4.
    pub tilt_limit: f64,
    /// Shortest displacement over the baseline that counts, m. Default 0.3.
    pub min_baseline_m: f64,
    /// High-pass time constant of the latency regression, s: the heading
    /// difference between fixes and odometry drifts slowly (the odometry's
    /// heading drift); only its changes with the yaw rate tell the latency.
    /// Default 2.
    pub latency_highpass_s: f64,
    /// Prior standard deviations of range scale, bearing offset (rad) and
    /// latency (s) around the prior values: how far the data may pull before
    /// it has said much. Default [0.05, 0.035, 0.05].
    pub prior_std: [f64; 3],
    /// Largest correction applied: |k - 1|, |beta| (rad), and latency in
    /// [0, this] s. Default [0.15, 0.1, 0.2].
    pub limits: [f64; 3],
    /// Fewest batches before an estimate is trusted at all (until then the
    /// prior is applied). Default 6.
    pub min_batches: u32,
    /// How far, in its own standard deviations, the data's estimate must
    /// lie from the prior before it is applied: `[from, full]`. Below
    /// `from` the prior stays applied, above `full` the inverse-variance
    /// blend is, in between a linear share of it; so noise on an exact
    /// camera moves the calibration little. Default [1, 2].
    pub significance: [f64; 2],
    /// Adapt the vision model's sigma to the measured residual spread of
    /// the matched detections (bounded to [0.7, 2] times the model). Default
    /// true.
    pub adapt_sigma: bool,
    /// The calibration message is published at most this often, s. Default 1.
    pub publish_every_s: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            path: String::new(),
            memory_s: 600.0,
            batch_s: 0.5,
            settle_s: 3.0,
            learn_bearing: false,
            bearing_baseline_s: 6.0,
            learn_tilt: true,
            tilt_prior_std: 1.0,
            tilt_limit: 4.0,
            min_baseline_m: 0.3,
            latency_highpass_s: 2.0,
            prior_std: [0.05, 0.035, 0.05],
            limits: [0.15, 0.1, 0.2],
            min_batches: 6,
            significance: [1.0, 2.0],
            adapt_sigma: true,
            publish_every_s: 1.0,
        }
    }
}

impl CalibrationConfig {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.positive("calibration.memory_s", self.memory_s);
        v.positive("calibration.batch_s", self.batch_s);
        v.non_negative("calibration.settle_s", self.settle_s);
        v.in_range(
            "calibration.bearing_baseline_s",
            self.bearing_baseline_s,
            0.1,
            10.0,
        );
        v.positive("calibration.min_baseline_m", self.min_baseline_m);
        v.positive("calibration.tilt_prior_std", self.tilt_prior_std);
        v.in_range("calibration.tilt_limit", self.tilt_limit, 0.0, 10.0);
        v.positive("calibration.latency_highpass_s", self.latency_highpass_s);
        for (i, s) in self.prior_std.iter().enumerate() {
            v.positive(&format!("calibration.prior_std[{i}]"), *s);
        }
        v.in_range("calibration.limits[0]", self.limits[0], 0.0, 0.5);
        v.in_range("calibration.limits[1]", self.limits[1], 0.0, 0.5);
        v.in_range("calibration.limits[2]", self.limits[2], 0.0, 0.5);
        v.check(
            self.min_batches >= 3,
            "calibration.min_batches",
            "must be at least 3 (a spread needs samples)",
        );
        v.non_negative("calibration.significance[0]", self.significance[0]);
        v.check(
            self.significance[1].is_finite() && self.significance[1] > self.significance[0],
            "calibration.significance",
            "must be [from, full] with full above from",
        );
        v.positive("calibration.publish_every_s", self.publish_every_s);
    }
}

/// The persisted calibration (`calibration.path`, TOML): each learned value
/// with its standard deviation. Written by `claploc-clap-local` on clean
/// shutdown and by `claploc calibrate --output`, read at the next start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Detected range over true range (1 = exact).
    pub range_scale: f64,
    /// Standard deviation of `range_scale`.
    pub range_scale_std: f64,
    /// Detected minus true bearing, rad.
    pub bearing_offset_rad: f64,
    /// Standard deviation of `bearing_offset_rad`.
    pub bearing_offset_std_rad: f64,
    /// Frame stamp minus exposure, s.
    pub latency_s: f64,
    /// Standard deviation of `latency_s`.
    pub latency_std_s: f64,
    /// Tilt left in the ground projection, 1/m (the inverse of the camera
    /// height a monocular detector assumes; 0 for none). Files written
    /// before it was learned lack it: 0.
    #[serde(default)]
    pub tilt_per_m: f64,
    /// Standard deviation of `tilt_per_m`; a file without it: the config's
    /// prior (`calibration.tilt_prior_std`).
    #[serde(default)]
    pub tilt_std_per_m: Option<f64>,
}

impl CalibrationFile {
    /// The values as `[value, std]` of range scale, bearing offset,
    /// latency and tilt (`tilt_prior_std` where the file has no tilt std).
    pub fn values(&self, tilt_prior_std: f64) -> [[f64; 2]; 4] {
        [
            [self.range_scale, self.range_scale_std],
            [self.bearing_offset_rad, self.bearing_offset_std_rad],
            [self.latency_s, self.latency_std_s],
            [
                self.tilt_per_m,
                self.tilt_std_per_m.unwrap_or(tilt_prior_std),
            ],
        ]
    }

    /// From `[value, std]` of range scale, bearing offset, latency, tilt.
    pub fn from_values(v: [[f64; 2]; 4]) -> Self {
        Self {
            range_scale: v[0][0],
            range_scale_std: v[0][1],
            bearing_offset_rad: v[1][0],
            bearing_offset_std_rad: v[1][1],
            latency_s: v[2][0],
            latency_std_s: v[2][1],
            tilt_per_m: v[3][0],
            tilt_std_per_m: Some(v[3][1]),
        }
    }

    /// Parses and checks the text of a calibration file; errors name the
    /// key and, with `origin`, the file.
    pub fn from_toml_str(
        text: &str,
        origin: Option<&std::path::Path>,
    ) -> Result<Self, crate::ConfigError> {
        let in_file = |e: crate::ConfigError| match origin {
            Some(p) => e.in_file(p),
            None => e,
        };
        let f: Self = toml::from_str(text)
            .map_err(|e| in_file(crate::ConfigError::key("", e.message().to_string())))?;
        let mut v = Validator::new();
        v.in_range("range_scale", f.range_scale, 0.5, 1.5);
        v.in_range("bearing_offset_rad", f.bearing_offset_rad, -0.5, 0.5);
        v.in_range("latency_s", f.latency_s, 0.0, 0.5);
        v.positive("range_scale_std", f.range_scale_std);
        v.positive("bearing_offset_std_rad", f.bearing_offset_std_rad);
        v.positive("latency_std_s", f.latency_std_s);
        v.in_range("tilt_per_m", f.tilt_per_m, 0.0, 10.0);
        if let Some(s) = f.tilt_std_per_m {
            v.positive("tilt_std_per_m", s);
        }
        v.finish().map_err(in_file)?;
        Ok(f)
    }

    /// Reads `path`; `Ok(None)` when it does not exist (nothing learned yet).
    pub fn load(path: &std::path::Path) -> Result<Option<Self>, crate::ConfigError> {
        match std::fs::read_to_string(path) {
            Ok(text) => Self::from_toml_str(&text, Some(path)).map(Some),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(
                crate::ConfigError::key("", format!("cannot read calibration: {e}")).in_file(path),
            ),
        }
    }

    /// The file's text.
    pub fn to_toml(&self) -> String {
        format!(
            "# claploc camera calibration (docs/calibration.md)\n{}",
            toml::to_string(self).unwrap_or_default()
        )
    }

    /// Writes `path` atomically (a temporary file beside it, renamed).
    pub fn save(&self, path: &std::path::Path) -> std::io::Result<()> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        std::fs::write(&tmp, self.to_toml())?;
        std::fs::rename(&tmp, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_round_trips_and_bad_ones_name_the_key() {
        let f = CalibrationFile::from_values([
            [1.03, 0.001],
            [0.0175, 0.002],
            [0.04, 0.003],
            [0.8, 0.05],
        ]);
        let back = CalibrationFile::from_toml_str(&f.to_toml(), None).unwrap();
        assert_eq!(back, f);
        let bad = f.to_toml().replace("latency_s = 0.04", "latency_s = -1.0");
        let e = CalibrationFile::from_toml_str(&bad, None).unwrap_err();
        assert_eq!(e.key, "latency_s");
        let e = CalibrationFile::from_toml_str("range_scale = 1.0\n", None).unwrap_err();
        assert!(e.message.contains("missing field"), "{e}");
        let dir = std::env::temp_dir().join(format!("claploc-cal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cal.toml");
        assert_eq!(CalibrationFile::load(&path).unwrap(), None);
        f.save(&path).unwrap();
        assert_eq!(CalibrationFile::load(&path).unwrap(), Some(f));
        std::fs::write(&path, "range_scale = \"x\"").unwrap();
        let e = CalibrationFile::load(&path).unwrap_err();
        assert!(e.to_string().contains("cal.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

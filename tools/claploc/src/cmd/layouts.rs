//! `claploc layouts`: the layouts of every message of this build (type
//! name, size, alignment, every field's offset, size and type, and those of
//! the nested types; `claploc_trace::layouts`, the same the trace schemas
//! carry) and the constants a foreign mirror needs, as JSON on stdout. The
//! C header (`tools/c/claploc.h`) and the Python mirror
//! (`tools/python/claploc_messages.py`) are checked against it.

use crate::error::CliError;
use shared_types::{calibration_status, odometry_status, pose_status, reset_kind};

/// Arguments of `claploc layouts`.
#[derive(clap::Args)]
pub struct Args {}

/// The constants of the messages: capacities, status bits, reset kinds.
pub fn constants() -> serde_json::Value {
    serde_json::json!({
        "MAX_LANDMARKS": shared_types::MAX_LANDMARKS,
        "MAX_HYPOTHESES": shared_types::MAX_HYPOTHESES,
        "MAX_FEET": shared_types::MAX_FEET,
        "MAX_REJECT_REASONS": shared_types::MAX_REJECT_REASONS,
        "SERVICE_NAME_LEN": shared_types::SERVICE_NAME_LEN,
        "MAX_RESET_POSES": shared_types::MAX_RESET_POSES,
        "MAX_COUNTED": shared_types::MAX_COUNTED,
        "MAX_PARTICLE_SAMPLES": shared_types::MAX_PARTICLE_SAMPLES,
        "ODOMETRY_VALID": odometry_status::VALID,
        "ODOMETRY_FALLEN": odometry_status::FALLEN,
        "ODOMETRY_REINITIALISED": odometry_status::REINITIALISED,
        "POSE_LOCALIZED": pose_status::LOCALIZED,
        "POSE_ODOMETRY_ONLY": pose_status::ODOMETRY_ONLY,
        "POSE_RESET": pose_status::RESET,
        "POSE_NOT_LOCALIZED": pose_status::NOT_LOCALIZED,
        "POSE_FALLEN": pose_status::FALLEN,
        "POSE_CANDIDATES": pose_status::CANDIDATES,
        "RESET_SET_POSE": reset_kind::SET_POSE,
        "RESET_OWN_HALF": reset_kind::OWN_HALF,
        "RESET_GLOBAL": reset_kind::GLOBAL,
        "RESET_FALLEN": reset_kind::FALLEN,
        "CALIBRATION_ENABLED": calibration_status::ENABLED,
        "CALIBRATION_FROZEN": calibration_status::FROZEN,
        "CALIBRATION_SCALE_LEARNED": calibration_status::SCALE_LEARNED,
        "CALIBRATION_BEARING_LEARNED": calibration_status::BEARING_LEARNED,
        "CALIBRATION_LATENCY_LEARNED": calibration_status::LATENCY_LEARNED,
        "CALIBRATION_TILT_LEARNED": calibration_status::TILT_LEARNED,
    })
}

/// The JSON `claploc layouts` prints.
pub fn document() -> serde_json::Value {
    let mut v = claploc_trace::layouts();
    v["constants"] = constants();
    v
}

/// Prints the layouts.
pub fn run(_: Args) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(&document()).map_err(|e| e.to_string())?;
    println!("{text}");
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_document_has_layouts_and_constants() {
        let v = super::document();
        assert_eq!(v["constants"]["MAX_RESET_POSES"], 4);
        assert_eq!(v["constants"]["POSE_CANDIDATES"], 32);
        assert!(v["messages"].as_array().unwrap().len() >= 12);
    }
}

//! The JSON form (see the module doc of [`super`]) and the decoder of
//! either form.

use super::{
    CameraProjection, DecodeError, Decoded, IMU_MAGIC, KINEMATICS_MAGIC, MAGIC, Message,
    RESET_MAGIC, bad, camera_t, confidence_ok, decode_binary, decode_imu_binary, decode_imu_json,
    decode_kinematics_binary, decode_kinematics_json, decode_reset_binary, decode_reset_json,
    malformed,
};
use crate::Reason;
use rt_config::IntakeConfig;
use scenario::json_kind;
use serde_json::{Map, Value};
use shared_types::{Label, Landmark, LandmarkFrame, MAX_LANDMARKS};

/// Decodes datagrams of either form into frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatagramDecoder {
    projection: CameraProjection,
}

type Obj = Map<String, Value>;

fn json_object(bytes: &[u8]) -> Result<Obj, DecodeError> {
    let value: Value =
        serde_json::from_slice(bytes).map_err(|e| malformed(format!("not JSON: {e}")))?;
    match value {
        Value::Object(o) => Ok(o),
        v => Err(malformed(format!(
            "expected a JSON object, got {}",
            json_kind(&v)
        ))),
    }
}

fn number(o: &Obj, key: &str, at: &str) -> Result<Option<f64>, DecodeError> {
    match o.get(key) {
        None => Ok(None),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(DecodeError::new(
                Reason::NonFinite,
                format!("{at}`{key}`: not a finite number"),
            )),
        },
        Some(v) => Err(bad(format!(
            "{at}`{key}`: expected a number, got {}",
            json_kind(v)
        ))),
    }
}

fn required(o: &Obj, key: &str, at: &str) -> Result<f64, DecodeError> {
    number(o, key, at)?.ok_or_else(|| bad(format!("{at}missing key `{key}`")))
}

fn angle(o: &Obj, key: &str) -> Result<f64, DecodeError> {
    let a = number(o, key, "")?.unwrap_or(0.0);
    if !(-std::f64::consts::PI..=std::f64::consts::PI).contains(&a) {
        return Err(bad(format!("`{key}` = {a} outside [-pi, pi]")));
    }
    Ok(a)
}

impl DatagramDecoder {
    /// A decoder projecting camera points with `config.camera`.
    pub fn new(config: &IntakeConfig) -> Self {
        Self {
            projection: CameraProjection::new(&config.camera),
        }
    }

    /// Decodes one frame datagram: the binary form when it starts with
    /// [`MAGIC`], JSON otherwise.
    pub fn decode(&self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        if bytes.starts_with(&MAGIC) {
            decode_binary(bytes)
        } else {
            self.decode_json(bytes)
        }
    }

    /// Decodes one datagram of any form: a frame, a reset, an IMU sample
    /// or leg kinematics (the binary forms by their magic, [`MAGIC`],
    /// [`RESET_MAGIC`], [`IMU_MAGIC`], [`KINEMATICS_MAGIC`]; JSON by its
    /// `type`: `"reset"`, `"imu"`, `"kinematics"`, else a frame).
    pub fn decode_message(&self, bytes: &[u8]) -> Result<Message, DecodeError> {
        if bytes.starts_with(&MAGIC) {
            return decode_binary(bytes).map(Message::Frame);
        }
        if bytes.starts_with(&RESET_MAGIC) {
            return decode_reset_binary(bytes).map(Message::Reset);
        }
        if bytes.starts_with(&IMU_MAGIC) {
            return decode_imu_binary(bytes).map(Message::Imu);
        }
        if bytes.starts_with(&KINEMATICS_MAGIC) {
            return decode_kinematics_binary(bytes).map(Message::Kinematics);
        }
        let o = json_object(bytes)?;
        match o.get("type") {
            Some(Value::String(s)) if s == "reset" => decode_reset_json(&o).map(Message::Reset),
            Some(Value::String(s)) if s == "imu" => decode_imu_json(&o).map(Message::Imu),
            Some(Value::String(s)) if s == "kinematics" => {
                decode_kinematics_json(&o).map(Message::Kinematics)
            }
            _ => self.decode_json_object(&o).map(Message::Frame),
        }
    }

    /// Decodes the JSON form.
    pub fn decode_json(&self, bytes: &[u8]) -> Result<Decoded, DecodeError> {
        self.decode_json_object(&json_object(bytes)?)
    }

    fn decode_json_object(&self, o: &Obj) -> Result<Decoded, DecodeError> {
        match o.get("type") {
            None => {}
            Some(Value::String(s)) if s == "landmarks" => {}
            Some(v) => {
                return Err(bad(format!(
                    "`type`: expected \"landmarks\", \"reset\", \"imu\" or \"kinematics\", got {v}"
                )));
            }
        }
        number(o, "t", "")?;
        let stamp_ns = camera_t(required(o, "camera_t", "")?)?;
        let head_yaw = angle(o, "head_yaw")?;
        let head_pitch = angle(o, "head_pitch")?;
        let list = match o.get("observations") {
            None => return Err(bad("missing key `observations`")),
            Some(Value::Array(a)) => a,
            Some(v) => {
                return Err(bad(format!(
                    "`observations`: expected an array, got {}",
                    json_kind(v)
                )));
            }
        };
        if list.len() > MAX_LANDMARKS {
            return Err(DecodeError::new(
                Reason::CountOverCapacity,
                format!("{} observations, at most {MAX_LANDMARKS}", list.len()),
            ));
        }
        let mut out = Decoded {
            frame: LandmarkFrame::default(),
            dropped: [0; Reason::COUNT],
        };
        out.frame.header.stamp_ns = stamp_ns;
        for (i, v) in list.iter().enumerate() {
            let at = format!("observations[{i}]: ");
            let Value::Object(ob) = v else {
                return Err(bad(format!("{at}expected an object, got {}", json_kind(v))));
            };
            let label = match ob.get("label") {
                None => return Err(bad(format!("{at}missing key `label`"))),
                Some(Value::String(s)) => Label::from_name(s),
                Some(v) => {
                    return Err(bad(format!(
                        "{at}`label`: expected a string, got {}",
                        json_kind(v)
                    )));
                }
            };
            let confidence = number(ob, "confidence", &at)?.unwrap_or(1.0);
            confidence_ok(confidence, &at)?;
            let (x, y) = match ob.get("p") {
                Some(p) => {
                    if ob.contains_key("x") || ob.contains_key("y") {
                        return Err(bad(format!("{at}give either `x`, `y` or `p`, not both")));
                    }
                    let p = self.point(p, &at)?;
                    let b = self.projection.to_body(p, head_yaw, head_pitch);
                    (b[0], b[1])
                }
                None => (required(ob, "x", &at)?, required(ob, "y", &at)?),
            };
            let Some(label) = label else {
                out.dropped[Reason::UnknownLabel.code()] += 1;
                continue;
            };
            out.frame.push(Landmark {
                label: label as u8,
                _pad: [0; 3],
                confidence: confidence as f32,
                x,
                y,
            });
        }
        Ok(out)
    }

    fn point(&self, p: &Value, at: &str) -> Result<[f64; 3], DecodeError> {
        let Value::Array(a) = p else {
            return Err(bad(format!(
                "{at}`p`: expected an array of 3 numbers, got {}",
                json_kind(p)
            )));
        };
        if a.len() != 3 {
            return Err(bad(format!("{at}`p`: expected 3 numbers, got {}", a.len())));
        }
        let mut out = [0.0; 3];
        for (k, v) in a.iter().enumerate() {
            out[k] = match v {
                Value::Number(n) => n.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                    DecodeError::new(Reason::NonFinite, format!("{at}`p[{k}]` not finite"))
                })?,
                v => {
                    return Err(bad(format!(
                        "{at}`p[{k}]`: expected a number, got {}",
                        json_kind(v)
                    )));
                }
            };
        }
        if out[2] <= 0.0 {
            return Err(bad(format!(
                "{at}`p` = {out:?} is not in front of the camera (z <= 0)"
            )));
        }
        Ok(out)
    }
}

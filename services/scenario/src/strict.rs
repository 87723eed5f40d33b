//! The strict path of the reader: one record kind's JSON object into a
//! [`Record`](crate::Record), with every error message naming the key and
//! what is wrong with it (`reader.rs` adds the file and line).

use crate::{FORMAT_NAME, FORMAT_VERSION, FootRecord, Header, Observation, Record};
use claploc_geometry::Pose;
use rt_config::{FieldConfig, FieldDimensions};
use serde_json::{Map, Value};
use shared_types::{Label, MAX_FEET, MAX_RESET_POSES, Pose2d, ResetRequest, reset_kind};

type Res<T> = Result<T, String>;

/// A JSON value's kind as error messages name it ("a string", "null").
pub fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn get<'a>(o: &'a Map<String, Value>, key: &str) -> Res<&'a Value> {
    o.get(key).ok_or_else(|| format!("missing key `{key}`"))
}

fn number(v: &Value, what: &str) -> Res<f64> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what}: not a finite number")),
        other => Err(format!(
            "{what}: expected a number, got {}",
            json_kind(other)
        )),
    }
}

fn num(o: &Map<String, Value>, key: &str) -> Res<f64> {
    number(get(o, key)?, &format!("key `{key}`"))
}

fn time(o: &Map<String, Value>) -> Res<f64> {
    let t = num(o, "t")?;
    if t < 0.0 {
        return Err(format!("key `t`: negative time {t}"));
    }
    Ok(t)
}

fn vec3(v: &Value, what: &str) -> Res<[f64; 3]> {
    let a = v.as_array().ok_or_else(|| {
        format!(
            "{what}: expected an array of 3 numbers, got {}",
            json_kind(v)
        )
    })?;
    if a.len() != 3 {
        return Err(format!("{what}: expected 3 numbers, got {}", a.len()));
    }
    Ok([
        number(&a[0], what)?,
        number(&a[1], what)?,
        number(&a[2], what)?,
    ])
}

fn pose_of(o: &Map<String, Value>) -> Res<Pose> {
    Ok(Pose::new(num(o, "x")?, num(o, "y")?, num(o, "theta")?))
}

pub(crate) fn parse_header(o: &Map<String, Value>) -> Res<Header> {
    match o.get("format") {
        Some(Value::String(s)) if s == FORMAT_NAME => {}
        Some(v) => {
            return Err(format!(
                "header: key `format`: expected \"{FORMAT_NAME}\", got {v}"
            ));
        }
        None => return Err("header: missing key `format`".into()),
    }
    match o.get("version") {
        Some(Value::Number(n)) if n.as_u64() == Some(FORMAT_VERSION) => {}
        Some(Value::Number(n)) => {
            return Err(format!(
                "header: unsupported version {n} (this reader reads version {FORMAT_VERSION})"
            ));
        }
        Some(v) => {
            return Err(format!(
                "header: key `version`: expected a number, got {}",
                json_kind(v)
            ));
        }
        None => return Err("header: missing key `version`".into()),
    }
    let (field_name, field) = match get(o, "field").map_err(|e| format!("header: {e}"))? {
        Value::String(name) => match FieldDimensions::preset(name) {
            Some(d) => (name.clone(), d),
            None => {
                return Err(format!(
                    "header: key `field`: unknown preset {name:?} (expected one of {}, or an object with the dimensions)",
                    FieldDimensions::PRESET_NAMES.join(", ")
                ));
            }
        },
        v @ Value::Object(_) => {
            let mut cfg: FieldConfig = serde_json::from_value(v.clone())
                .map_err(|e| format!("header: key `field`: {e}"))?;
            if v.get("preset").is_none() {
                cfg.preset = "custom".to_string();
            }
            let d = cfg.resolve("field").map_err(|e| format!("header: {e}"))?;
            (cfg.preset.clone(), d)
        }
        v => {
            return Err(format!(
                "header: key `field`: expected a preset name or an object, got {}",
                json_kind(v)
            ));
        }
    };
    let initial_pose = match o.get("initial_pose") {
        None | Some(Value::Null) => None,
        Some(Value::Object(p)) => {
            Some(pose_of(p).map_err(|e| format!("header: initial_pose: {e}"))?)
        }
        Some(v) => {
            return Err(format!(
                "header: key `initial_pose`: expected an object, got {}",
                json_kind(v)
            ));
        }
    };
    let description = match o.get("description") {
        None => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => {
            return Err(format!(
                "header: key `description`: expected a string, got {}",
                json_kind(v)
            ));
        }
    };
    let ignore_types = match o.get("ignore_types") {
        None => Vec::new(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|t| {
                t.as_str().map(str::to_string).ok_or_else(|| {
                    "header: key `ignore_types`: expected an array of strings".to_string()
                })
            })
            .collect::<Res<Vec<_>>>()?,
        Some(v) => {
            return Err(format!(
                "header: key `ignore_types`: expected an array, got {}",
                json_kind(v)
            ));
        }
    };
    Ok(Header {
        field_name,
        field,
        initial_pose,
        description,
        ignore_types,
    })
}

/// An `imu` record's object (its `type` not checked) as a [`Record::Imu`];
/// the error names the key and what is wrong (the reader adds file and
/// line; the intake's UDP form uses it as it is).
pub fn parse_imu(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Imu {
        t: time(o)?,
        gyro: vec3(get(o, "gyro")?, "key `gyro`")?,
        accel: vec3(get(o, "accel")?, "key `accel`")?,
    })
}

/// A `kinematics` record's object (its `type` not checked) as a
/// [`Record::Kinematics`]: at most [`MAX_FEET`] feet, distinct ids, no
/// negative variance; errors as [`parse_imu`]'s.
pub fn parse_kinematics(o: &Map<String, Value>) -> Res<Record> {
    let t = time(o)?;
    let feet_v = get(o, "feet")?;
    let arr = feet_v
        .as_array()
        .ok_or_else(|| format!("key `feet`: expected an array, got {}", json_kind(feet_v)))?;
    if arr.len() > MAX_FEET {
        return Err(format!(
            "key `feet`: {} feet, at most {MAX_FEET} supported",
            arr.len()
        ));
    }
    let mut feet = Vec::with_capacity(arr.len());
    for (i, f) in arr.iter().enumerate() {
        let fo = f
            .as_object()
            .ok_or_else(|| format!("feet[{i}]: expected an object, got {}", json_kind(f)))?;
        let id = match get(fo, "id").map_err(|e| format!("feet[{i}]: {e}"))? {
            Value::Number(n) => {
                n.as_u64().filter(|&x| x <= u8::MAX as u64).ok_or_else(|| {
                    format!("feet[{i}]: key `id`: expected an integer 0-255, got {n}")
                })? as u8
            }
            v => {
                return Err(format!(
                    "feet[{i}]: key `id`: expected an integer, got {}",
                    json_kind(v)
                ));
            }
        };
        if feet.iter().any(|x: &FootRecord| x.id == id) {
            return Err(format!("feet[{i}]: duplicate foot id {id}"));
        }
        let contact = match get(fo, "contact").map_err(|e| format!("feet[{i}]: {e}"))? {
            Value::Bool(b) => *b,
            v => {
                return Err(format!(
                    "feet[{i}]: key `contact`: expected a boolean, got {}",
                    json_kind(v)
                ));
            }
        };
        let pos = vec3(
            get(fo, "pos").map_err(|e| format!("feet[{i}]: {e}"))?,
            &format!("feet[{i}]: key `pos`"),
        )?;
        let cov = match fo.get("cov") {
            None | Some(Value::Null) => None,
            Some(v) => {
                let c = vec3(v, &format!("feet[{i}]: key `cov`"))?;
                if c.iter().any(|&x| x < 0.0) {
                    return Err(format!(
                        "feet[{i}]: key `cov`: variances must not be negative"
                    ));
                }
                Some(c)
            }
        };
        feet.push(FootRecord {
            id,
            contact,
            pos,
            cov,
        });
    }
    Ok(Record::Kinematics { t, feet })
}

pub(crate) fn parse_odometry(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Odometry {
        t: time(o)?,
        pose: pose_of(o)?,
    })
}

pub(crate) fn parse_truth(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Truth {
        t: time(o)?,
        pose: pose_of(o)?,
    })
}

pub(crate) fn parse_landmarks(o: &Map<String, Value>) -> Res<Record> {
    let t = time(o)?;
    let v = get(o, "observations")?;
    let arr = v.as_array().ok_or_else(|| {
        format!(
            "key `observations`: expected an array, got {}",
            json_kind(v)
        )
    })?;
    let mut observations = Vec::with_capacity(arr.len());
    for (i, ob) in arr.iter().enumerate() {
        let oo = ob.as_object().ok_or_else(|| {
            format!(
                "observations[{i}]: expected an object, got {}",
                json_kind(ob)
            )
        })?;
        let label = match get(oo, "label").map_err(|e| format!("observations[{i}]: {e}"))? {
            Value::String(s) => Label::from_name(s).ok_or_else(|| {
                format!("observations[{i}]: unknown label {s:?} (expected L, T, X or G)")
            })?,
            v => {
                return Err(format!(
                    "observations[{i}]: key `label`: expected a string, got {}",
                    json_kind(v)
                ));
            }
        };
        let x = num(oo, "x").map_err(|e| format!("observations[{i}]: {e}"))?;
        let y = num(oo, "y").map_err(|e| format!("observations[{i}]: {e}"))?;
        let confidence = match oo.get("confidence") {
            None | Some(Value::Null) => None,
            Some(c) => {
                let c = number(c, &format!("observations[{i}]: key `confidence`"))?;
                if !(0.0..=1.0).contains(&c) {
                    return Err(format!(
                        "observations[{i}]: key `confidence`: {c} is outside [0, 1]"
                    ));
                }
                Some(c)
            }
        };
        observations.push(Observation {
            label,
            x,
            y,
            confidence,
        });
    }
    Ok(Record::Landmarks { t, observations })
}

/// `[x, y, z]` of three finite numbers; errors name `at` (`` `poses[0]` ``)
/// and the element (`` `poses[0]`[2] ``).
fn triple(v: &Value, at: &str) -> Res<[f64; 3]> {
    let Value::Array(a) = v else {
        return Err(format!(
            "{at}: expected an array of 3 numbers, got {}",
            json_kind(v)
        ));
    };
    if a.len() != 3 {
        return Err(format!("{at}: expected 3 numbers, got {}", a.len()));
    }
    let mut out = [0.0; 3];
    for (k, v) in a.iter().enumerate() {
        out[k] = number(v, &format!("{at}[{k}]"))?;
    }
    Ok(out)
}

/// The fields of a reset (`kind`, `poses`, `spread`; its `type` and `t`
/// not read) as a [`ResetRequest`] (header zero), checked as the fusion
/// takes it: `kind` one of `set_pose` (1 to [`MAX_RESET_POSES`] `poses`,
/// each `[x, y, theta]`, field frame; an optional `spread` of three
/// finite, non-negative standard deviations, default zeros: the configured
/// spread), `own_half`, `global`, `fallen` (neither `poses` nor `spread`).
/// The scenario's `reset` record and the intake's JSON reset datagram.
pub fn parse_reset_request(o: &Map<String, Value>) -> Res<ResetRequest> {
    let kind = match o.get("kind") {
        None => return Err("missing key `kind`".into()),
        Some(Value::String(s)) => match s.as_str() {
            "set_pose" => reset_kind::SET_POSE,
            "own_half" => reset_kind::OWN_HALF,
            "global" => reset_kind::GLOBAL,
            "fallen" => reset_kind::FALLEN,
            other => {
                return Err(format!(
                    "`kind`: {other:?} is not one of set_pose, own_half, global, fallen"
                ));
            }
        },
        Some(v) => return Err(format!("`kind`: expected a string, got {}", json_kind(v))),
    };
    let mut r = ResetRequest::of_kind(kind);
    if let Some(s) = o.get("spread") {
        r.spread = triple(s, "`spread`")?;
    }
    match o.get("poses") {
        None => {}
        Some(Value::Array(a)) => {
            if a.len() > MAX_RESET_POSES {
                return Err(format!("{} poses, at most {MAX_RESET_POSES}", a.len()));
            }
            for (i, p) in a.iter().enumerate() {
                let [x, y, theta] = triple(p, &format!("`poses[{i}]`"))?;
                r.poses[i] = Pose2d { x, y, theta };
            }
            r.count = a.len() as u32;
        }
        Some(v) => return Err(format!("`poses`: expected an array, got {}", json_kind(v))),
    }
    if kind != reset_kind::SET_POSE && o.contains_key("spread") {
        return Err(format!(
            "{} takes no poses and no spread",
            reset_kind::name(kind).unwrap_or("?")
        ));
    }
    check_reset(&r)?;
    Ok(r)
}

/// The rules of a reset request the reader and the writer share: a known
/// kind; 1 to [`MAX_RESET_POSES`] finite poses for `set_pose`, none (and no
/// spread) for the others; a finite, non-negative spread.
pub(crate) fn check_reset(r: &ResetRequest) -> Res<()> {
    let Some(name) = reset_kind::name(r.kind) else {
        return Err(format!("unknown kind {}", r.kind));
    };
    if r.kind == reset_kind::SET_POSE {
        if r.count == 0 {
            return Err("set_pose without a pose (`poses`: 1 to 4 of [x, y, theta])".into());
        }
        if r.count as usize > MAX_RESET_POSES {
            return Err(format!("{} poses, at most {MAX_RESET_POSES}", r.count));
        }
    } else if r.count != 0 || r.spread != [0.0; 3] {
        return Err(format!("{name} takes no poses and no spread"));
    }
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !r.poses().iter().all(|p| finite(&[p.x, p.y, p.theta])) || !finite(&r.spread) {
        return Err("a pose or the spread is not finite".into());
    }
    if r.spread.iter().any(|s| *s < 0.0) {
        return Err("`spread`: a standard deviation is negative".into());
    }
    Ok(())
}

pub(crate) fn parse_reset(o: &Map<String, Value>) -> Res<Record> {
    Ok(Record::Reset {
        t: time(o)?,
        request: parse_reset_request(o)?,
    })
}

//! The reader's typed fast path for the record kinds of every line of a long
//! file (imu, kinematics, odometry, landmarks, truth).
//!
//! [`parse_hot`] deserializes a line straight into a [`Record`] with serde:
//! no `serde_json::Value` tree, no key strings, no message strings. It answers
//! only when the strict path (`reader.rs`, `strict.rs`) would accept the line
//! and build the very same record. On anything else (bad JSON, a missing key, a wrong
//! type, a value out of range, a duplicate key, a record type other than the
//! five above) it answers `None` and the reader parses the line again on the
//! strict path, which owns every error message: the fast path can make a
//! good line cheaper, never a bad line good.
//!
//! Why the records are the same bits: numbers go through the same
//! serde_json number parser on both paths (`deserialize_f64` and
//! `deserialize_any` share it), and the checks below are the strict path's
//! checks. Unknown keys are skipped with [`Strict`], which parses their values
//! as fully as `Value` does (number range, string escapes, nesting depth);
//! serde's `IgnoredAny` would not, and a line the strict path rejects would
//! pass.

use crate::{FootRecord, Observation, Record};
use claploc_geometry::Pose;
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use shared_types::{Label, MAX_FEET};
use std::fmt;

/// The record of `text` (one line, without its line end) when the strict path
/// would accept it and it is of a hot kind; `None` otherwise.
pub(crate) fn parse_hot(text: &str) -> Option<Record> {
    crate::canonical::parse(text)
        .or_else(|| serde_json::from_str::<HotLine>(text).ok()?.into_record())
}

/// The record kinds the fast path builds.
#[derive(Clone, Copy)]
enum Kind {
    Imu,
    Kinematics,
    Odometry,
    Landmarks,
    Truth,
}

/// The keys of a record line the fast path reads; everything else is skipped.
enum Key {
    Type,
    T,
    Gyro,
    Accel,
    X,
    Y,
    Theta,
    Feet,
    Observations,
    Other,
}

/// The keys of a foot object.
enum FootKey {
    Id,
    Contact,
    Pos,
    Cov,
    Other,
}

/// The keys of an observation object.
enum ObservationKey {
    Label,
    X,
    Y,
    Confidence,
    Other,
}

/// The values of a line's keys, before the strict path's checks.
#[derive(Default)]
struct HotLine {
    kind: Option<Kind>,
    t: Option<f64>,
    gyro: Option<[f64; 3]>,
    accel: Option<[f64; 3]>,
    x: Option<f64>,
    y: Option<f64>,
    theta: Option<f64>,
    feet: Option<Feet>,
    observations: Option<Observations>,
}

/// A kinematics record's feet, at most [`MAX_FEET`], distinct ids.
struct Feet(Vec<FootRecord>);

/// A landmarks record's observations.
struct Observations(Vec<Observation>);

/// Any JSON value, parsed as strictly as `serde_json::Value` parses it, and
/// dropped.
struct Strict;

/// The reason handed to serde when the fast path gives up; never shown (the
/// strict path reparses the line and reports its own message).
fn give_up<E: de::Error>() -> E {
    E::custom("not for the fast path")
}

/// Reads the next value into an empty slot; a second value for the same key
/// gives up (the strict path keeps the last one; the fast path does not guess).
fn fill<'de, A: MapAccess<'de>, T: Deserialize<'de>>(
    map: &mut A,
    slot: &mut Option<T>,
) -> Result<(), A::Error> {
    if slot.is_some() {
        return Err(give_up());
    }
    *slot = Some(map.next_value()?);
    Ok(())
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn finite3(v: [f64; 3]) -> Option<[f64; 3]> {
    v.iter().all(|x| x.is_finite()).then_some(v)
}

impl HotLine {
    /// The strict path's checks (strict.rs `parse_imu` .. `parse_truth`,
    /// `time`, `vec3`, `number`), as an answer: the record or `None`.
    fn into_record(self) -> Option<Record> {
        let t = finite(self.t?)?;
        if t < 0.0 {
            return None;
        }
        let pose = |l: &HotLine| Some(Pose::new(finite(l.x?)?, finite(l.y?)?, finite(l.theta?)?));
        Some(match self.kind? {
            Kind::Imu => Record::Imu {
                t,
                gyro: finite3(self.gyro?)?,
                accel: finite3(self.accel?)?,
            },
            Kind::Odometry => Record::Odometry {
                t,
                pose: pose(&self)?,
            },
            Kind::Truth => Record::Truth {
                t,
                pose: pose(&self)?,
            },
            Kind::Kinematics => Record::Kinematics {
                t,
                feet: self.feet?.0,
            },
            Kind::Landmarks => Record::Landmarks {
                t,
                observations: self.observations?.0,
            },
        })
    }
}

impl<'de> Deserialize<'de> for Kind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Kind;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a hot record type")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<Kind, E> {
                Ok(match s {
                    "imu" => Kind::Imu,
                    "kinematics" => Kind::Kinematics,
                    "odometry" => Kind::Odometry,
                    "landmarks" => Kind::Landmarks,
                    "truth" => Kind::Truth,
                    // header, ignored and unknown types: the strict path
                    _ => return Err(give_up()),
                })
            }
        }
        d.deserialize_str(V)
    }
}

/// Key enums read with `visit_str`, so an escaped key (`"\u0074"`) is the key
/// it spells, as on the strict path.
macro_rules! key_enum {
    ($ty:ident { $($name:literal => $variant:ident),* $(,)? }) => {
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl Visitor<'_> for V {
                    type Value = $ty;
                    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                        f.write_str("a key")
                    }
                    fn visit_str<E: de::Error>(self, s: &str) -> Result<$ty, E> {
                        Ok(match s {
                            $($name => $ty::$variant,)*
                            _ => $ty::Other,
                        })
                    }
                }
                d.deserialize_identifier(V)
            }
        }
    };
}

key_enum!(Key {
    "type" => Type,
    "t" => T,
    "gyro" => Gyro,
    "accel" => Accel,
    "x" => X,
    "y" => Y,
    "theta" => Theta,
    "feet" => Feet,
    "observations" => Observations,
});

key_enum!(FootKey {
    "id" => Id,
    "contact" => Contact,
    "pos" => Pos,
    "cov" => Cov,
});

key_enum!(ObservationKey {
    "label" => Label,
    "x" => X,
    "y" => Y,
    "confidence" => Confidence,
});

impl<'de> Deserialize<'de> for HotLine {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = HotLine;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a record object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<HotLine, A::Error> {
                let mut l = HotLine::default();
                while let Some(key) = map.next_key::<Key>()? {
                    match key {
                        Key::Type => fill(&mut map, &mut l.kind)?,
                        Key::T => fill(&mut map, &mut l.t)?,
                        Key::Gyro => fill(&mut map, &mut l.gyro)?,
                        Key::Accel => fill(&mut map, &mut l.accel)?,
                        Key::X => fill(&mut map, &mut l.x)?,
                        Key::Y => fill(&mut map, &mut l.y)?,
                        Key::Theta => fill(&mut map, &mut l.theta)?,
                        Key::Feet => fill(&mut map, &mut l.feet)?,
                        Key::Observations => fill(&mut map, &mut l.observations)?,
                        Key::Other => {
                            map.next_value::<Strict>()?;
                        }
                    }
                }
                Ok(l)
            }
        }
        d.deserialize_map(V)
    }
}

impl<'de> Deserialize<'de> for Feet {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Feet;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of feet")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Feet, A::Error> {
                let mut feet: Vec<FootRecord> = Vec::with_capacity(2);
                while let Some(foot) = seq.next_element::<FootRecord>()? {
                    // strict path: "at most MAX_FEET", "duplicate foot id"
                    if feet.len() == MAX_FEET || feet.iter().any(|f| f.id == foot.id) {
                        return Err(give_up());
                    }
                    feet.push(foot);
                }
                Ok(Feet(feet))
            }
        }
        d.deserialize_seq(V)
    }
}

/// One foot with the strict path's checks (`parse_kinematics`).
impl<'de> Deserialize<'de> for FootRecord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = FootRecord;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a foot object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<FootRecord, A::Error> {
                // `u8` takes exactly the integers 0-255 (not 1.0, not -1),
                // as the strict path's `as_u64` and range check
                let mut id: Option<u8> = None;
                let mut contact: Option<bool> = None;
                let mut pos: Option<[f64; 3]> = None;
                // `null` and a missing key are both "no cov"
                let mut cov: Option<Option<[f64; 3]>> = None;
                while let Some(key) = map.next_key::<FootKey>()? {
                    match key {
                        FootKey::Id => fill(&mut map, &mut id)?,
                        FootKey::Contact => fill(&mut map, &mut contact)?,
                        FootKey::Pos => fill(&mut map, &mut pos)?,
                        FootKey::Cov => fill(&mut map, &mut cov)?,
                        FootKey::Other => {
                            map.next_value::<Strict>()?;
                        }
                    }
                }
                let cov = match cov.flatten() {
                    None => None,
                    Some(c) => {
                        let c = finite3(c).ok_or_else(give_up)?;
                        if c.iter().any(|&x| x < 0.0) {
                            return Err(give_up());
                        }
                        Some(c)
                    }
                };
                Ok(FootRecord {
                    id: id.ok_or_else(give_up)?,
                    contact: contact.ok_or_else(give_up)?,
                    pos: pos.and_then(finite3).ok_or_else(give_up)?,
                    cov,
                })
            }
        }
        d.deserialize_map(V)
    }
}

impl<'de> Deserialize<'de> for Observations {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Observations;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of observations")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Observations, A::Error> {
                let mut out = Vec::with_capacity(8);
                while let Some(o) = seq.next_element::<Observation>()? {
                    out.push(o);
                }
                Ok(Observations(out))
            }
        }
        d.deserialize_seq(V)
    }
}

/// A label by its one-letter name, as `Label::from_name` on the strict path.
struct LabelName(Label);

impl<'de> Deserialize<'de> for LabelName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = LabelName;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a label")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<LabelName, E> {
                Label::from_name(s).map(LabelName).ok_or_else(give_up)
            }
        }
        d.deserialize_str(V)
    }
}

/// One observation with the strict path's checks (`parse_landmarks`).
impl<'de> Deserialize<'de> for Observation {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Observation;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an observation object")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Observation, A::Error> {
                let mut label: Option<LabelName> = None;
                let mut x: Option<f64> = None;
                let mut y: Option<f64> = None;
                let mut confidence: Option<Option<f64>> = None;
                while let Some(key) = map.next_key::<ObservationKey>()? {
                    match key {
                        ObservationKey::Label => fill(&mut map, &mut label)?,
                        ObservationKey::X => fill(&mut map, &mut x)?,
                        ObservationKey::Y => fill(&mut map, &mut y)?,
                        ObservationKey::Confidence => fill(&mut map, &mut confidence)?,
                        ObservationKey::Other => {
                            map.next_value::<Strict>()?;
                        }
                    }
                }
                let confidence = match confidence.flatten() {
                    None => None,
                    Some(c) if c.is_finite() && (0.0..=1.0).contains(&c) => Some(c),
                    Some(_) => return Err(give_up()),
                };
                Ok(Observation {
                    label: label.ok_or_else(give_up)?.0,
                    x: x.and_then(finite).ok_or_else(give_up)?,
                    y: y.and_then(finite).ok_or_else(give_up)?,
                    confidence,
                })
            }
        }
        d.deserialize_map(V)
    }
}

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Strict;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_bool<E>(self, _: bool) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_i64<E>(self, _: i64) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_u64<E>(self, _: u64) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_f64<E>(self, _: f64) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_str<E>(self, _: &str) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_unit<E>(self) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_none<E>(self) -> Result<Strict, E> {
                Ok(Strict)
            }
            fn visit_some<D2: Deserializer<'de>>(self, d: D2) -> Result<Strict, D2::Error> {
                Strict::deserialize(d)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Strict, A::Error> {
                while seq.next_element::<Strict>()?.is_some() {}
                Ok(Strict)
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Strict, A::Error> {
                while map.next_key::<Strict>()?.is_some() {
                    map.next_value::<Strict>()?;
                }
                Ok(Strict)
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hot_lines_give_their_record() {
        let r = parse_hot(r#"{"type":"imu","t":0.5,"gyro":[0,-1,2e-3],"accel":[1,2,3]}"#);
        assert_eq!(
            r,
            Some(Record::Imu {
                t: 0.5,
                gyro: [0.0, -1.0, 2e-3],
                accel: [1.0, 2.0, 3.0]
            })
        );
        // key order is free, unknown keys (of any shape) are skipped
        let r = parse_hot(
            r#"{"x":1,"extra":{"a":[1,{"b":null}]},"theta":7,"y":-2,"t":3,"type":"truth"}"#,
        );
        assert_eq!(
            r,
            Some(Record::Truth {
                t: 3.0,
                pose: Pose::new(1.0, -2.0, 7.0)
            })
        );
        // an escaped key is the key it spells
        let r = parse_hot(r#"{"type":"odometry","\u0074":1,"x":0,"y":0,"theta":0}"#);
        assert_eq!(r.map(|r| r.t()), Some(1.0));
    }

    #[test]
    fn lines_for_the_strict_path_give_none() {
        for line in [
            // other types
            r#"{"type":"header","format":"claploc-scenario","version":1,"field":"spl"}"#,
            r#"{"type":"ball","t":1}"#,
            // duplicate keys (the strict path keeps the last)
            r#"{"type":"imu","t":1,"t":2,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"id":1,"contact":true,"pos":[0,0,0]}]}"#,
            // values the strict path rejects
            r#"{"type":"imu","t":-1,"gyro":[0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0],"accel":[0,0,0]}"#,
            r#"{"type":"imu","t":1,"gyro":[0,0,0,0],"accel":[0,0,0]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":256,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":1.0,"contact":true,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0]},{"id":0,"contact":false,"pos":[0,0,0]}]}"#,
            r#"{"type":"kinematics","t":1,"feet":[{"id":0,"contact":true,"pos":[0,0,0],"cov":[0,-1,0]}]}"#,
            r#"{"type":"landmarks","t":1,"observations":[{"label":"Y","x":1,"y":1}]}"#,
            r#"{"type":"landmarks","t":1,"observations":[{"label":"L","x":1,"y":1,"confidence":-0.1}]}"#,
            // unknown keys are parsed as strictly as serde_json::Value does
            r#"{"type":"truth","t":1,"x":0,"y":0,"theta":0,"extra":1e999}"#,
            r#"{"type":"truth","t":1,"x":0,"y":0,"theta":0,"extra":"\ud800"}"#,
        ] {
            assert_eq!(parse_hot(line), None, "{line}");
        }
        let deep = format!(
            r#"{{"type":"truth","t":1,"x":0,"y":0,"theta":0,"extra":{}{}}}"#,
            "[".repeat(200),
            "]".repeat(200)
        );
        assert_eq!(parse_hot(&deep), None);
    }
}

//! Messages as bytes and back, and the description of their layouts that
//! a trace file carries as each channel's schema.

use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use shared_types::{
    Calibration, Foot, FusedPose, GlobalEstimate, Header, Health, Hypotheses, Hypothesis,
    ImuSample, Landmark, LandmarkFrame, LegKinematics, LocalEstimate, Odometry, Particles, Pose2d,
    Progress, ResetRequest, Stamped, TruthPose, layout_of,
};

mod sealed {
    pub trait Sealed {}
}

/// One field of a message's layout: where it is and what it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The field's name in the Rust struct.
    pub name: &'static str,
    /// Byte offset from the start of the message.
    pub offset: usize,
    /// Bytes.
    pub size: usize,
    /// `u8`, `u32`, `u64`, `f32`, `f64`, a nested type's name
    /// (`claploc::HeaderV1`), or an array of one of those (`f64[3]`,
    /// `claploc::FootV1[4]`).
    pub ty: &'static str,
}

/// A pipeline message a trace can hold.
///
/// Sealed: implemented only for the `shared_types` messages, which are
/// `#[repr(C)]`, made of integers and floats with explicit padding fields
/// (checked by that crate's layout assertions), so every byte pattern of
/// their size is a valid value and their bytes have no uninitialised
/// padding.
pub trait Payload: ZeroCopySend + Copy + Stamped + sealed::Sealed + 'static {
    /// The message's fields, in order, covering all its bytes.
    fn fields() -> Vec<Field>;
}

fn size_of_field<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// `Field`s of `$t`, each checked by the compiler to exist; offsets and
/// sizes from the compiler, the type strings checked by the tests.
macro_rules! fields {
    ($t:ty { $($f:ident : $ty:expr),* $(,)? }) => {
        vec![$(Field {
            name: stringify!($f),
            offset: core::mem::offset_of!($t, $f),
            size: size_of_field::<$t, _>(|m| &m.$f),
            ty: $ty,
        }),*]
    };
}

macro_rules! payload {
    ($($t:ty { $($f:ident : $ty:expr),* $(,)? })*) => {
        $(
            impl sealed::Sealed for $t {}
            impl Payload for $t {
                fn fields() -> Vec<Field> {
                    fields!($t { $($f: $ty),* })
                }
            }
        )*
        /// Every payload type: its layout and fields.
        fn known() -> Vec<(shared_types::Layout, Vec<Field>)> {
            vec![$((layout_of::<$t>(), <$t as Payload>::fields())),*]
        }
    };
}

const HEADER: &str = "claploc::HeaderV1";
const POSE2D: &str = "claploc::Pose2dV1";

payload! {
    ImuSample { header: HEADER, gyro: "f64[3]", accel: "f64[3]" }
    LegKinematics { header: HEADER, count: "u32", _pad: "u32", feet: "claploc::FootV1[4]" }
    LandmarkFrame { header: HEADER, count: "u32", _pad: "u32", landmarks: "claploc::LandmarkV1[32]" }
    Odometry {
        header: HEADER, orientation: "f64[4]", velocity: "f64[3]", position: "f64[3]",
        planar: POSE2D, planar_cov: "f64[9]", status: "u32", _pad: "u32",
    }
    Hypotheses {
        header: HEADER, frame_seq: "u64", odometry_at_frame: POSE2D, count: "u32",
        truncated: "u32", poses: "claploc::HypothesisV1[4096]",
    }
    LocalEstimate {
        header: HEADER, frame_seq: "u64", pose: POSE2D, cov: "f64[9]", prior: POSE2D,
        support: "u32", total: "u32", valid: "u8", observations: "u8", fitting: "u8",
        _pad: "u8[5]",
    }
    GlobalEstimate {
        header: HEADER, centroids: "claploc::Pose2dV1[2]", support: "u32[2]", chosen: "u32",
        pooled: "u32", valid: "u8", _pad: "u8[3]", prior_support: "u32",
    }
    FusedPose { header: HEADER, pose: POSE2D, cov: "f64[9]", status: "u32", resets: "u32" }
    Particles {
        header: HEADER, total: "u32", count: "u32", modes: "u32", _pad: "u32",
        samples: "claploc::HypothesisV1[128]",
    }
    ResetRequest { header: HEADER, kind: "u32", count: "u32", poses: "claploc::Pose2dV1[4]", spread: "f64[3]" }
    Health {
        header: HEADER, service: "u8[24]", cycles: "u64", deadline_misses: "u64",
        worst_cycle_ns: "u64", recent_worst_cycle_ns: "u64", period_ns: "u64", drops: "u64",
        rejected: "u64[16]", rss_bytes: "u64", cpu_ns: "u64",
    }
    TruthPose { header: HEADER, pose: POSE2D }
    Calibration {
        header: HEADER, applied: "f64[4]", applied_std: "f64[4]", estimate: "f64[4]",
        estimate_std: "f64[4]", sigma_factor: "f64", frames_used: "u64", batches: "u32[4]",
        status: "u32", _pad: "u32",
    }
    Progress {
        header: HEADER, service: "u8[24]", reads: "u32", writes: "u32", received: "u64[16]",
        published: "u64[16]",
    }
}

/// The nested types the messages' fields name: their layouts and fields.
fn nested() -> Vec<(shared_types::Layout, Vec<Field>)> {
    vec![
        (
            layout_of::<Header>(),
            fields!(Header {
                seq: "u64",
                stamp_ns: "u64",
                origin_ns: "u64",
                publish_ns: "u64"
            }),
        ),
        (
            layout_of::<Pose2d>(),
            fields!(Pose2d {
                x: "f64",
                y: "f64",
                theta: "f64"
            }),
        ),
        (
            layout_of::<Foot>(),
            fields!(Foot {
                id: "u8",
                contact: "u8",
                has_cov: "u8",
                _pad: "u8[5]",
                pos: "f64[3]",
                cov: "f64[3]",
            }),
        ),
        (
            layout_of::<Landmark>(),
            fields!(Landmark {
                label: "u8",
                _pad: "u8[3]",
                confidence: "f32",
                x: "f64",
                y: "f64"
            }),
        ),
        (
            layout_of::<Hypothesis>(),
            fields!(Hypothesis {
                pose: POSE2D,
                weight: "f64"
            }),
        ),
    ]
}

/// The byte order of this build's messages (and so of a trace it writes).
pub const BYTE_ORDER: &str = if cfg!(target_endian = "big") {
    "big"
} else {
    "little"
};

fn fields_json(fields: &[Field]) -> serde_json::Value {
    fields
        .iter()
        .map(|f| {
            serde_json::json!({"name": f.name, "offset": f.offset, "size": f.size, "type": f.ty})
        })
        .collect()
}

/// The schema data of a channel carrying `entry`'s messages (JSON): the
/// type name, size, alignment and byte order, and, when this build knows
/// the type with that layout, its fields and those of the types they nest.
pub(crate) fn schema_data(entry: &crate::ServiceEntry) -> Vec<u8> {
    let mut v = serde_json::json!({
        "type_name": entry.type_name,
        "size": entry.size,
        "align": entry.align,
        "byte_order": BYTE_ORDER,
        "repr": "C",
    });
    if let Some((_, fields)) = known().into_iter().find(|(l, _)| {
        l.type_name == entry.type_name
            && l.size == entry.size as usize
            && l.align == entry.align as usize
    }) {
        let types: serde_json::Map<String, serde_json::Value> = nested()
            .iter()
            .filter(|(l, _)| fields.iter().any(|f| f.ty.starts_with(l.type_name)))
            .map(|(l, f)| {
                (
                    l.type_name.to_string(),
                    serde_json::json!({"size": l.size, "align": l.align, "fields": fields_json(f)}),
                )
            })
            .collect();
        v["fields"] = fields_json(&fields);
        v["types"] = types.into();
    }
    serde_json::to_vec_pretty(&v).expect("a JSON value serialises")
}

/// The layouts of every message of this build and of the types their
/// fields nest (JSON), the ones the channels' schemas carry:
/// `{"byte_order", "repr": "C", "messages": [{"type_name", "size",
/// "align", "fields": [{"name", "offset", "size", "type"}]}],
/// "types": {"claploc::HeaderV1": {"size", "align", "fields"}}}`. What
/// `claploc layouts` prints, and what the C header (`tools/c/claploc.h`)
/// and the Python mirror (`tools/python`) are checked against.
pub fn layouts() -> serde_json::Value {
    let messages: Vec<serde_json::Value> = known()
        .iter()
        .map(|(l, f)| {
            serde_json::json!({
                "type_name": l.type_name, "size": l.size, "align": l.align, "fields": fields_json(f),
            })
        })
        .collect();
    let types: serde_json::Map<String, serde_json::Value> = nested()
        .iter()
        .map(|(l, f)| {
            (
                l.type_name.to_string(),
                serde_json::json!({"size": l.size, "align": l.align, "fields": fields_json(f)}),
            )
        })
        .collect();
    serde_json::json!({
        "byte_order": BYTE_ORDER, "repr": "C", "messages": messages, "types": types,
    })
}

/// The message's bytes, as they are in shared memory.
pub fn encode<T: Payload>(m: &T) -> Vec<u8> {
    // SAFETY: `T` is one of the sealed plain-data messages (no implicit
    // padding, see `Payload`), so all `size_of::<T>()` bytes are initialised.
    let bytes =
        unsafe { core::slice::from_raw_parts((m as *const T).cast::<u8>(), size_of::<T>()) };
    bytes.to_vec()
}

/// The message of `entry`'s service from its bytes; an error when the
/// service carries another type or layout, or the size is wrong.
pub fn decode<T: Payload>(entry: &crate::ServiceEntry, bytes: &[u8]) -> Result<T, String> {
    let l = shared_types::layout_of::<T>();
    if !entry.carries::<T>() {
        return Err(format!(
            "service {} carries {} ({} bytes, align {}), not {} ({} bytes, align {})",
            entry.name, entry.type_name, entry.size, entry.align, l.type_name, l.size, l.align
        ));
    }
    if bytes.len() != l.size {
        return Err(format!(
            "service {}: payload of {} bytes, {} expected",
            entry.name,
            bytes.len(),
            l.size
        ));
    }
    // SAFETY: the length is `size_of::<T>()` (checked), `T` accepts every
    // byte pattern (see `Payload`), and the read is unaligned-safe.
    Ok(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn primitive(ty: &str) -> Option<usize> {
        Some(match ty {
            "u8" => 1,
            "u32" | "f32" => 4,
            "u64" | "f64" => 8,
            _ => return None,
        })
    }

    /// The size a type string says.
    fn size_of_ty(ty: &str, nested: &[(shared_types::Layout, Vec<Field>)]) -> usize {
        let (base, n) = match ty.split_once('[') {
            Some((b, rest)) => (b, rest.trim_end_matches(']').parse::<usize>().unwrap()),
            None => (ty, 1),
        };
        let one = primitive(base).unwrap_or_else(|| {
            nested
                .iter()
                .find(|(l, _)| l.type_name == base)
                .unwrap_or_else(|| panic!("unknown type {base}"))
                .0
                .size
        });
        one * n
    }

    /// Each description tiles its type: fields in order, no gap, no
    /// overlap, to the end; each field's type string says its size.
    #[test]
    fn the_field_lists_tile_their_types_and_name_the_right_types() {
        let nested = nested();
        for (l, fields) in known().iter().chain(nested.iter()) {
            let mut at = 0;
            for f in fields {
                assert_eq!(f.offset, at, "{}.{}: offset", l.type_name, f.name);
                assert_eq!(
                    size_of_ty(f.ty, &nested),
                    f.size,
                    "{}.{}: {} is not {} bytes",
                    l.type_name,
                    f.name,
                    f.ty,
                    f.size
                );
                at += f.size;
            }
            assert_eq!(
                at, l.size,
                "{}: the fields do not reach the end",
                l.type_name
            );
        }
    }

    #[test]
    fn the_layouts_list_every_message_and_nested_type_once() {
        let v = layouts();
        let names: Vec<&str> = v["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["type_name"].as_str().unwrap())
            .collect();
        assert_eq!(names.len(), known().len());
        assert!(names.contains(&"claploc::ResetRequestV2"), "{names:?}");
        let m = &v["messages"][names
            .iter()
            .position(|n| *n == "claploc::FusedPoseV1")
            .unwrap()];
        assert_eq!(
            (m["size"].as_u64(), m["fields"][3]["name"].as_str()),
            (Some(136), Some("status"))
        );
        assert_eq!(v["types"].as_object().unwrap().len(), nested().len());
        assert_eq!(v["types"]["claploc::LandmarkV1"]["fields"][2]["offset"], 4);
    }

    #[test]
    fn the_schema_of_a_known_type_has_its_fields_and_nested_types() {
        let e = crate::ServiceEntry::of::<LegKinematics>("claploc/kinematics");
        let v: serde_json::Value = serde_json::from_slice(&schema_data(&e)).unwrap();
        assert_eq!(v["type_name"], "claploc::LegKinematicsV1");
        assert_eq!(v["size"], 264);
        assert_eq!(v["fields"][3]["type"], "claploc::FootV1[4]");
        assert_eq!(v["types"]["claploc::FootV1"]["fields"][4]["offset"], 8);
        assert!(v["types"].get("claploc::Pose2dV1").is_none());
        // an unknown layout: size and alignment only
        let mut old = e.clone();
        old.type_name = "claploc::LegKinematicsV0".into();
        let v: serde_json::Value = serde_json::from_slice(&schema_data(&old)).unwrap();
        assert_eq!((v["size"].as_u64(), v.get("fields")), (Some(264), None));
    }
}

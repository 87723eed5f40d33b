//! `tools/c/claploc.h` against the Rust layouts: a C program, generated
//! here from `claploc layouts` (the layouts the trace schemas carry, no
//! second table), is compiled with the system C compiler and prints the
//! size, alignment and type name of every message and nested type, the
//! offset, size and kind of every field and every constant; each must
//! equal the Rust side's. The same program fills the header's UDP structs
//! and prints their bytes, which must equal the intake's own encoding of
//! the same values (and decode). Skipped, saying so, only when no C
//! compiler is found.

use intake::udp::{
    BINARY_HEADER_LEN, BINARY_LANDMARK_LEN, DatagramDecoder, IMU_LEN, KINEMATICS_FOOT_LEN,
    KINEMATICS_HEADER_LEN, Message, RESET_HEADER_LEN, RESET_POSE_LEN, encode_binary,
    encode_imu_binary, encode_kinematics_binary, encode_reset_binary,
};
use serde_json::Value;
use shared_types::{Foot, Landmark, LegKinematics, Pose2d, ResetRequest};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn header_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../c/claploc.h")
}

fn layouts() -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_claploc"))
        .arg("layouts")
        .output()
        .expect("run claploc layouts");
    assert!(out.status.success(), "{out:?}");
    serde_json::from_slice(&out.stdout).expect("claploc layouts prints JSON")
}

/// `claploc::LegKinematicsV1` -> `leg_kinematics` (the header's naming).
fn c_name(type_name: &str) -> String {
    let base = type_name.trim_start_matches("claploc::");
    let base = base.trim_end_matches(|c: char| c.is_ascii_digit());
    let base = base.strip_suffix('V').unwrap_or(base);
    let mut out = String::new();
    for (i, c) in base.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// A field's kind as the C program's `_Generic` names it: the primitive of
/// its (element) type, or `struct`.
fn kind(ty: &str) -> (&str, bool) {
    let (base, array) = match ty.split_once('[') {
        Some((b, _)) => (b, true),
        None => (ty, false),
    };
    let k = match base {
        "u8" | "u32" | "u64" | "f32" | "f64" => base,
        _ => "struct",
    };
    (k, array)
}

/// Every type of the layouts: (type name, size, align, fields).
fn types(v: &Value) -> Vec<(String, u64, u64, Vec<Value>)> {
    let mut out = Vec::new();
    for m in v["messages"].as_array().unwrap() {
        out.push((
            m["type_name"].as_str().unwrap().to_string(),
            m["size"].as_u64().unwrap(),
            m["align"].as_u64().unwrap(),
            m["fields"].as_array().unwrap().clone(),
        ));
    }
    for (name, t) in v["types"].as_object().unwrap() {
        out.push((
            name.clone(),
            t["size"].as_u64().unwrap(),
            t["align"].as_u64().unwrap(),
            t["fields"].as_array().unwrap().clone(),
        ));
    }
    out
}

const UDP_PART: &str = r#"
static void bytes(const char *name, const void *p, size_t n) {
    printf("bytes %s ", name);
    for (size_t i = 0; i < n; i++) printf("%02x", ((const unsigned char *)p)[i]);
    printf("\n");
}

static void udp(void) {
    unsigned char buf[512];
    size_t n;
    printf("udpsize frame %zu landmark %zu reset %zu pose %zu imu %zu kinematics %zu foot %zu\n",
           sizeof(claploc_udp_frame), sizeof(claploc_udp_landmark), sizeof(claploc_udp_reset),
           sizeof(claploc_pose2d), sizeof(claploc_udp_imu), sizeof(claploc_udp_kinematics),
           sizeof(claploc_udp_foot));

    claploc_udp_imu imu;
    memset(&imu, 0, sizeof imu);
    memcpy(imu.magic, CLAPLOC_UDP_IMU_MAGIC, 4);
    imu.version = CLAPLOC_UDP_IMU_VERSION;
    imu.t = 1.5;
    imu.gyro[0] = 0.25; imu.gyro[1] = -0.5; imu.gyro[2] = 0.125;
    imu.accel[0] = 0.1; imu.accel[1] = 0.2; imu.accel[2] = 9.81;
    bytes("imu", &imu, sizeof imu);

    claploc_udp_kinematics k;
    memset(&k, 0, sizeof k);
    memcpy(k.magic, CLAPLOC_UDP_KINEMATICS_MAGIC, 4);
    k.version = CLAPLOC_UDP_KINEMATICS_VERSION;
    k.count = 2;
    k.t = 2.5;
    claploc_udp_foot feet[2];
    memset(feet, 0, sizeof feet);
    feet[0].id = 0; feet[0].contact = 1;
    feet[0].pos[0] = 0.01; feet[0].pos[1] = 0.1; feet[0].pos[2] = -0.7;
    feet[1].id = 1; feet[1].contact = 0; feet[1].has_cov = 1;
    feet[1].pos[1] = -0.1; feet[1].pos[2] = -0.65;
    feet[1].cov[0] = 1e-4; feet[1].cov[1] = 2e-4; feet[1].cov[2] = 3e-4;
    n = 0;
    memcpy(buf + n, &k, sizeof k); n += sizeof k;
    memcpy(buf + n, feet, sizeof feet); n += sizeof feet;
    bytes("kinematics", buf, n);

    claploc_udp_frame f;
    memset(&f, 0, sizeof f);
    memcpy(f.magic, CLAPLOC_UDP_FRAME_MAGIC, 4);
    f.version = CLAPLOC_UDP_FRAME_VERSION;
    f.count = 2;
    f.camera_t = 3.25;
    claploc_udp_landmark l[2];
    l[0].label = CLAPLOC_LABEL_T; l[0].confidence = 0.5f; l[0].x = 2.5; l[0].y = -1.0;
    l[1].label = CLAPLOC_LABEL_G; l[1].confidence = 1.0f; l[1].x = 4.0; l[1].y = 0.5;
    n = 0;
    memcpy(buf + n, &f, sizeof f); n += sizeof f;
    memcpy(buf + n, l, sizeof l); n += sizeof l;
    bytes("frame", buf, n);

    claploc_udp_reset r;
    memset(&r, 0, sizeof r);
    memcpy(r.magic, CLAPLOC_UDP_RESET_MAGIC, 4);
    r.version = CLAPLOC_UDP_RESET_VERSION;
    r.kind = CLAPLOC_RESET_SET_POSE;
    r.count = 2;
    r.spread[0] = 0.2; r.spread[1] = 0.2; r.spread[2] = 0.15;
    claploc_pose2d p[2] = {{-3.0, 3.0, -1.5}, {-3.0, -3.0, 1.5}};
    n = 0;
    memcpy(buf + n, &r, sizeof r); n += sizeof r;
    memcpy(buf + n, p, sizeof p); n += sizeof p;
    bytes("reset", buf, n);
}
"#;

/// The C program: the layouts' checks, then the UDP forms.
fn program(v: &Value, header: &Path) -> String {
    let mut c = format!(
        "#include <stddef.h>\n#include <stdio.h>\n#include <string.h>\n#include \"{}\"\n\n\
         #define KIND(x) _Generic((x), uint8_t: \"u8\", uint32_t: \"u32\", uint64_t: \"u64\", \
         float: \"f32\", double: \"f64\", default: \"struct\")\n{UDP_PART}\nint main(void) {{\n",
        header.display()
    );
    for (name, _, _, fields) in types(v) {
        let s = format!("claploc_{}", c_name(&name));
        let macro_name = format!("CLAPLOC_{}_TYPE_NAME", c_name(&name).to_uppercase());
        c += &format!(
            "    printf(\"type %s %zu %zu %s\\n\", \"{name}\", sizeof({s}), _Alignof({s}), {macro_name});\n"
        );
        for f in fields {
            let field = f["name"].as_str().unwrap();
            let (_, array) = kind(f["type"].as_str().unwrap());
            let elem = if array {
                format!("v.{field}[0]")
            } else {
                format!("v.{field}")
            };
            c += &format!(
                "    {{ static {s} v; printf(\"field %s %s %zu %zu %s\\n\", \"{name}\", \"{field}\", \
                 offsetof({s}, {field}), sizeof(v.{field}), KIND({elem})); }}\n"
            );
        }
    }
    for (k, _) in v["constants"].as_object().unwrap() {
        c += &format!(
            "    printf(\"const %s %llu\\n\", \"{k}\", (unsigned long long)(CLAPLOC_{k}));\n"
        );
    }
    c += "    udp();\n    return 0;\n}\n";
    c
}

fn compiler() -> Option<String> {
    ["cc", "gcc", "clang"]
        .into_iter()
        .map(String::from)
        .find(|cc| {
            Command::new(cc)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn the_c_header_has_the_rust_layouts_and_the_udp_forms() {
    let Some(cc) = compiler() else {
        eprintln!("SKIPPED: no C compiler (cc, gcc or clang) found: tools/c/claploc.h not checked");
        return;
    };
    let v = layouts();
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("layouts.c");
    let exe = dir.path().join("layouts");
    std::fs::write(&src, program(&v, &header_path())).unwrap();
    let built = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o"])
        .arg(&exe)
        .arg(&src)
        .output()
        .expect("run the C compiler");
    assert!(
        built.status.success(),
        "{cc} failed on the header:\n{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let out = Command::new(&exe).output().expect("run the C program");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for line in text.lines() {
        let (tag, rest) = line.split_once(' ').unwrap();
        lines
            .entry(tag.to_string())
            .or_default()
            .push(rest.to_string());
    }

    // every type: size, alignment, type name; every field: offset, size, kind
    let mut checked = 0;
    for (name, size, align, fields) in types(&v) {
        let want = format!("{name} {size} {align} {name}");
        assert!(
            lines["type"].contains(&want),
            "C: {:?}, Rust: {want}",
            lines["type"].iter().find(|l| l.starts_with(&name))
        );
        for f in fields {
            let (k, _) = kind(f["type"].as_str().unwrap());
            let want = format!(
                "{name} {} {} {} {k}",
                f["name"].as_str().unwrap(),
                f["offset"],
                f["size"]
            );
            assert!(
                lines["field"].contains(&want),
                "C: {:?}, Rust: {want}",
                lines["field"]
                    .iter()
                    .find(|l| l.starts_with(&format!("{name} {} ", f["name"].as_str().unwrap())))
            );
            checked += 1;
        }
    }
    assert!(checked > 80, "{checked} fields");
    for (k, value) in v["constants"].as_object().unwrap() {
        let want = format!("{k} {value}");
        assert!(
            lines["const"].contains(&want),
            "C lacks {want}: {:?}",
            lines["const"]
        );
    }

    // the UDP forms: sizes, and the bytes of the same values
    assert_eq!(
        lines["udpsize"],
        [format!(
            "frame {BINARY_HEADER_LEN} landmark {BINARY_LANDMARK_LEN} reset {RESET_HEADER_LEN} \
             pose {RESET_POSE_LEN} imu {IMU_LEN} kinematics {KINEMATICS_HEADER_LEN} foot {KINEMATICS_FOOT_LEN}"
        )]
    );
    let k = LegKinematics::new(
        2_500_000_000,
        [
            Foot::new(0, true, [0.01, 0.1, -0.7], None),
            Foot::new(1, false, [0.0, -0.1, -0.65], Some([1e-4, 2e-4, 3e-4])),
        ],
    );
    let lm = |label, confidence, x, y| Landmark {
        label,
        _pad: [0; 3],
        confidence,
        x,
        y,
    };
    let pose = |x, y, theta| Pose2d { x, y, theta };
    let rust = [
        (
            "imu",
            encode_imu_binary(1.5, &[0.25, -0.5, 0.125], &[0.1, 0.2, 9.81]),
        ),
        ("kinematics", encode_kinematics_binary(&k)),
        (
            "frame",
            encode_binary(3.25, &[lm(1, 0.5, 2.5, -1.0), lm(3, 1.0, 4.0, 0.5)]),
        ),
        (
            "reset",
            encode_reset_binary(&ResetRequest::candidates(
                &[pose(-3.0, 3.0, -1.5), pose(-3.0, -3.0, 1.5)],
                [0.2, 0.2, 0.15],
            )),
        ),
    ];
    let decoder = DatagramDecoder::new(&rt_config::IntakeConfig::default());
    for (name, bytes) in rust {
        let want = format!("{name} {}", hex(&bytes));
        assert!(
            lines["bytes"].contains(&want),
            "C: {:?}\nRust: {want}",
            lines["bytes"]
        );
        let decoded = decoder.decode_message(&bytes).unwrap();
        let kind_ok = matches!(
            (name, &decoded),
            ("imu", Message::Imu(_))
                | ("kinematics", Message::Kinematics(_))
                | ("frame", Message::Frame(_))
                | ("reset", Message::Reset(_))
        );
        assert!(kind_ok, "{name}: {decoded:?}");
    }
}

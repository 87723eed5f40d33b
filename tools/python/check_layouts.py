#!/usr/bin/env python3
"""Checks the ctypes mirror (claploc_messages.py) against the Rust layouts
that `claploc layouts` prints: every message and nested type by its type
name (size, alignment, each field's name, offset, size and type, in order)
and every constant. Exit 0 when all match, 1 with a line per mismatch.

    claploc layouts | python3 check_layouts.py
    python3 check_layouts.py --claploc target/debug/claploc

Needs only the standard library (not iceoryx2).
"""

import argparse
import ctypes
import json
import subprocess
import sys

import claploc_messages as m

PRIMITIVES = {
    ctypes.c_uint8: "u8",
    ctypes.c_uint32: "u32",
    ctypes.c_uint64: "u64",
    ctypes.c_float: "f32",
    ctypes.c_double: "f64",
}


def type_string(t) -> str:
    """A ctypes field type as the Rust layouts write it (u32, f64[3],
    claploc::Pose2dV1[4])."""
    if t in PRIMITIVES:
        return PRIMITIVES[t]
    if issubclass(t, ctypes.Array):
        return f"{type_string(t._type_)}[{t._length_}]"
    if issubclass(t, ctypes.Structure):
        return t.TYPE_NAME
    return repr(t)


def check_type(cls, want, errors):
    name = cls.TYPE_NAME
    if ctypes.sizeof(cls) != want["size"] or ctypes.alignment(cls) != want["align"]:
        errors.append(
            f"{name}: size {ctypes.sizeof(cls)}, align {ctypes.alignment(cls)}; "
            f"Rust: size {want['size']}, align {want['align']}"
        )
    ours = [(f[0], f[1]) for f in cls._fields_]
    theirs = want["fields"]
    if [f for f, _ in ours] != [f["name"] for f in theirs]:
        errors.append(f"{name}: fields {[f for f, _ in ours]}; Rust: {[f['name'] for f in theirs]}")
        return
    for (field, t), w in zip(ours, theirs):
        d = getattr(cls, field)
        got = (d.offset, d.size, type_string(t))
        if got != (w["offset"], w["size"], w["type"]):
            errors.append(f"{name}.{field}: offset, size, type {got}; Rust: {(w['offset'], w['size'], w['type'])}")


def check(layouts, errors):
    rust = {x["type_name"]: x for x in layouts["messages"]}
    rust_types = layouts["types"]
    mine = {c.TYPE_NAME: c for c in m.MESSAGES}
    mine_types = {c.TYPE_NAME: c for c in m.TYPES}
    for name in sorted(set(rust) | set(mine)):
        if name not in mine:
            errors.append(f"{name}: a message of the Rust side the mirror lacks")
        elif name not in rust:
            errors.append(f"{name}: in the mirror, not a message of the Rust side (an old version?)")
        else:
            check_type(mine[name], rust[name], errors)
            if mine[name].type_name() != name:
                errors.append(f"{name}: type_name() says {mine[name].type_name()}")
    for name in sorted(set(rust_types) | set(mine_types)):
        if name not in mine_types:
            errors.append(f"{name}: a nested type of the Rust side the mirror lacks")
        elif name not in rust_types:
            errors.append(f"{name}: in the mirror, not a nested type of the Rust side")
        else:
            check_type(mine_types[name], rust_types[name], errors)
    for name, value in layouts["constants"].items():
        if m.CONSTANTS.get(name) != value:
            errors.append(f"constant {name}: {m.CONSTANTS.get(name)}; Rust: {value}")
    for name in m.CONSTANTS:
        if name not in layouts["constants"]:
            errors.append(f"constant {name}: not a constant of the Rust side")
    if layouts["byte_order"] != sys.byteorder:
        errors.append(f"byte order: this machine {sys.byteorder}, the layouts {layouts['byte_order']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--claploc", help="run this claploc binary's `layouts` (default: read the JSON on stdin)")
    args = ap.parse_args()
    if args.claploc:
        text = subprocess.run([args.claploc, "layouts"], check=True, capture_output=True, text=True).stdout
    else:
        text = sys.stdin.read()
    layouts = json.loads(text)
    errors = []
    check(layouts, errors)
    for e in errors:
        print(f"check_layouts: {e}", file=sys.stderr)
    n = len(layouts["messages"]) + len(layouts["types"])
    if errors:
        print(f"check_layouts: FAILED: {len(errors)} mismatches", file=sys.stderr)
        return 1
    print(f"check_layouts: ok: {n} types and {len(layouts['constants'])} constants match the Rust layouts")
    return 0


if __name__ == "__main__":
    sys.exit(main())

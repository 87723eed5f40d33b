//! The Python mirror (`tools/python/claploc_messages.py`) against the Rust
//! layouts: `check_layouts.py` (standard library only) compares every
//! message's and nested type's size, alignment, field names, offsets,
//! sizes and types and every constant with `claploc layouts`. CI runs the
//! same check in its own virtual environment (`tools/python/ci_check.sh`);
//! here it is skipped, saying so, only when no `python3` is found.

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_mirror_has_the_rust_layouts() {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python");
    let found = Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!("SKIPPED: no python3 found: tools/python/claploc_messages.py not checked");
        return;
    }
    let out = Command::new("python3")
        .arg(python.join("check_layouts.py"))
        .args(["--claploc", env!("CARGO_BIN_EXE_claploc")])
        .env("PYTHONPATH", &python)
        .output()
        .expect("run check_layouts.py");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("check_layouts: ok"));
}

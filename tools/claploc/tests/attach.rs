//! Every command that attaches to running services refuses a prefix where
//! nothing runs: at once, exit code 2, a message naming the prefix and how
//! to start the stack, no output file written, nothing left under the
//! prefix.

use std::process::{Command, Output};

fn claploc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_claploc"))
        .args(args)
        .output()
        .expect("run claploc")
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Files of `/dev/shm` and iceoryx2's temp dir under `prefix`.
fn left_under(prefix: &str) -> Vec<std::path::PathBuf> {
    ["/dev/shm", "/tmp/iceoryx2"]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().flatten())
        .filter(|e| e.file_name().to_string_lossy().contains(prefix))
        .map(|e| e.path())
        .collect()
}

#[test]
fn attaching_commands_refuse_a_prefix_where_nothing_runs() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    ok(&claploc(&[
        "sim",
        "--out",
        &p("s.jsonl"),
        "--duration",
        "1",
        "--field",
        "kid-size",
    ]));
    ok(&claploc(&[
        "trace",
        "import",
        "--scenario",
        &p("s.jsonl"),
        "-o",
        &p("s.mcap"),
    ]));
    let prefix = format!("claploc_attach_none_{}_", std::process::id());
    let recorded = p("recorded.mcap");
    let trace = p("s.mcap");
    let cases: [(&str, Vec<&str>); 5] = [
        (
            "claploc trace record",
            vec![
                "trace",
                "record",
                "--output",
                &recorded,
                "--duration",
                "30",
                "--prefix",
                &prefix,
            ],
        ),
        (
            "claploc trace replay",
            vec!["trace", "replay", "--trace", &trace, "--prefix", &prefix],
        ),
        (
            "claploc soak --attach",
            vec![
                "soak",
                "--attach",
                "--trace",
                &trace,
                "--duration",
                "30",
                "--prefix",
                &prefix,
            ],
        ),
        (
            "claploc probe",
            vec!["probe", "--duration", "30", "--prefix", &prefix],
        ),
        (
            "claploc reset",
            vec![
                "reset",
                "--own-half",
                "--timeout",
                "30",
                "--prefix",
                &prefix,
            ],
        ),
    ];
    for (command, args) in &cases {
        let out = claploc(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{command}: {stderr}");
        assert!(
            stderr.contains(&format!("{command}: nothing runs under prefix {prefix:?}")),
            "{command}: {stderr}"
        );
        assert!(
            stderr.contains(&format!("claploc run --config FILE --prefix {prefix}")),
            "{command}: {stderr}"
        );
    }
    assert!(
        !std::path::Path::new(&recorded).exists(),
        "trace record wrote a trace of nothing"
    );
    assert!(left_under(&prefix).is_empty(), "{:?}", left_under(&prefix));
}

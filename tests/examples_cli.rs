//! Every example's command line: `--help` prints a usage text and exits 0, `--version` prints
//! the crate's version, and an unknown flag or a bad value is refused in one line on stderr
//! with exit status 2. The examples are built once (`cargo build --examples` with this test's
//! features) and run from where cargo put them; none of them runs its study.

#![cfg(feature = "sim")]

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// Every example of the crate.
const EXAMPLES: [&str; 11] = [
    "commission",
    "faults",
    "monte_carlo",
    "motor_step",
    "replay",
    "sand_cement",
    "skid_steer",
    "skid_study",
    "sweep",
    "terrain_study",
    "tune_observer",
];

/// The features this test was built with, so the examples are built against the same
/// library build.
fn features() -> String {
    [
        ("std", cfg!(feature = "std")),
        ("sim", cfg!(feature = "sim")),
        ("serde", cfg!(feature = "serde")),
        ("fma", cfg!(feature = "fma")),
        ("count-allocations", cfg!(feature = "count-allocations")),
    ]
    .iter()
    .filter(|(_, on)| *on)
    .map(|(name, _)| *name)
    .collect::<Vec<_>>()
    .join(",")
}

/// The path of every example's executable, built once.
fn executables() -> &'static HashMap<String, PathBuf> {
    static BUILT: OnceLock<HashMap<String, PathBuf>> = OnceLock::new();
    BUILT.get_or_init(|| {
        let mut build = Command::new(env!("CARGO"));
        build
            .args(["build", "--examples", "--no-default-features", "--features"])
            .arg(features())
            .args(["--message-format", "json"])
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        if !cfg!(debug_assertions) {
            build.arg("--release");
        }
        let out = build.output().expect("cargo runs");
        assert!(
            out.status.success(),
            "cargo build --examples failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut found = HashMap::new();
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let Ok(msg) = serde_json::from_str::<serde_json::Value>(line) else {
                continue;
            };
            let is_example = msg["target"]["kind"]
                .as_array()
                .is_some_and(|k| k.iter().any(|k| k == "example"));
            if let (true, Some(name), Some(exe)) = (
                is_example,
                msg["target"]["name"].as_str(),
                msg["executable"].as_str(),
            ) {
                found.insert(name.to_string(), PathBuf::from(exe));
            }
        }
        found
    })
}

/// Runs example `name` with `args`.
fn run(name: &str, args: &[&str]) -> Output {
    let exe = executables()
        .get(name)
        .unwrap_or_else(|| panic!("cargo built no example {name}"));
    Command::new(exe)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{name} does not start: {e}"))
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn every_example_prints_its_usage_on_help_and_exits_0() {
    for name in EXAMPLES {
        let out = run(name, &["--help"]);
        let stdout = text(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{name} --help: {stdout}");
        assert!(
            stdout.contains(&format!("Usage: {name}")),
            "{name} --help prints no usage: {stdout}"
        );
        assert!(stdout.contains("--version"), "{name} --help: {stdout}");
    }
}

#[test]
fn every_example_prints_its_version() {
    for name in EXAMPLES {
        let out = run(name, &["--version"]);
        assert_eq!(out.status.code(), Some(0), "{name} --version");
        assert_eq!(
            text(&out.stdout).trim(),
            format!("{name} {}", env!("CARGO_PKG_VERSION"))
        );
    }
}

/// `out` is a refusal: exit status 2, nothing on stdout, one line on stderr naming `word`.
fn assert_refused(name: &str, args: &[&str], word: &str) {
    let out = run(name, args);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name} {args:?}: {stderr}");
    assert!(out.stdout.is_empty(), "{name} {args:?} printed to stdout");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "{name} {args:?}: {stderr}"
    );
    assert!(stderr.contains(word), "{name} {args:?}: {stderr}");
}

#[test]
fn every_example_refuses_an_unknown_flag_in_one_line_with_status_2() {
    for name in EXAMPLES {
        assert_refused(name, &["--no-such-flag"], "--no-such-flag");
    }
}

#[test]
fn a_misspelt_flag_is_answered_with_the_flag_it_resembles() {
    assert_refused("skid_study", &["--ideal-motor"], "'--ideal-motors'");
}

#[test]
fn a_bad_value_is_refused_in_one_line_with_status_2() {
    assert_refused("monte_carlo", &["--cases", "many"], "many");
    assert_refused("monte_carlo", &["--cases", "0"], "0");
    assert_refused("monte_carlo", &["--trace"], "--trace");
    assert_refused("skid_study", &["--first", "-1"], "-1");
    assert_refused("commission", &["--seed", "x"], "x");
    assert_refused("commission", &["--robots"], "--robots");
    assert_refused("commission", &["--noise", "-1"], "-1");
    assert_refused("sand_cement", &["--plant-seed", "1.5"], "1.5");
    assert_refused("replay", &["--cpr", "lots"], "lots");
    assert_refused("replay", &["a.csv", "b.csv"], "b.csv");
}

//! The built-in regression suite (`mislab check --suite regression`, `make
//! check`) as a test, for `make mutants` (cargo-mutants runs `cargo test`):
//! ignored in the normal suite (minutes, README "Charts and checks").
//! Results go to `target/regression-suite/`, references to its
//! `references/` cache, which the first (trusted, unmutated) run fills:
//! under a mutant, test 1 then compares the mutated build with the
//! unmutated build's reference.

#[test]
#[ignore = "minutes: the regression suite; run by make mutants"]
fn regression_suite_passes() {
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/regression-suite");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_mislab"))
        .args(["check", "--suite", "regression", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "the regression suite failed: {status}");
}

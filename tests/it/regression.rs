//! The built-in regression suite (`mislab check --suite regression`, `make
//! check`) as a test, for `make mutants` (cargo-mutants runs `cargo test`):
//! ignored in the normal suite (minutes, README "Charts and checks").
//! References come from the cache `results/references` (rendered by the
//! first, trusted, run), so under a mutant test 1 compares the mutated
//! build with the unmutated reference.

#[test]
#[ignore = "minutes: the regression suite; run by make mutants"]
fn regression_suite_passes() {
    let out = std::env::temp_dir().join(format!("mislab-regression-{}", std::process::id()));
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_mislab"))
        .args(["check", "--suite", "regression", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    std::fs::remove_dir_all(&out).ok();
    assert!(status.success(), "the regression suite failed: {status}");
}

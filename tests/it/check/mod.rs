//! Calibration and power of `mislab check`.
//!
//! The power tests and the end-to-end tests run real small experiments
//! through the harness (`experiment::run` into a temporary folder, then
//! `check::CheckInput::load`, or the `mislab check` binary). The
//! false-positive calibration needs 100 independent experiments, more
//! than the harness's file writing allows in the CI budget, so it renders
//! them in memory and forms exactly the store's quantities (run mean,
//! one-run variance over R runs, reference mean with the variance of its
//! mean over B batches, the pyramid from the runs of balance).
//!
//! Significance: every check runs at the default family-wise level
//! α = 0.01 unless stated; the calibration also evaluates α = 0.1 on the
//! same stores. All seeds are fixed. Negative controls: the injected
//! defects (test-only `Defect`, through `RunOptions::defect`; they reach
//! the runs and the pyramid, never the reference) must make check fail.

mod harness;
mod memory;

pub(crate) use harness::{run_store, spec, tmp, Size, DEFAULT};
pub(crate) use memory::memory_input;

use harness::SMALL;

use mislab::check::{check, units, CheckConfig, Report, Scope, Test};
use mislab::transport::bdpt::Defect;
use mislab::transport::Strategy;
use statrs::distribution::{Binomial, DiscreteCDF};

/// (lower, upper): the central interval of Binomial(n, p) holding at
/// least 1 − 2·tail of its mass.
pub(crate) fn binomial_interval(n: u64, p: f64, tail: f64) -> (u64, u64) {
    let b = Binomial::new(p, n).unwrap();
    let lo = (0..=n).find(|&k| b.cdf(k) > tail).unwrap();
    let hi = (0..=n).find(|&k| 1.0 - b.cdf(k) < tail).unwrap();
    (lo, hi)
}

pub(crate) fn describe_failures(r: &Report) -> String {
    r.failures()
        .iter()
        .map(|f| {
            format!(
                "{} [{} {}] t={:.2} p={:.2e} rel={:+.4} at {}",
                f.subject,
                f.test,
                f.scope,
                f.statistic,
                f.p_value.unwrap_or(f64::NAN),
                f.rel_diff.unwrap_or(f64::NAN),
                f.worst
            )
        })
        .collect::<Vec<_>>()
        .join("\n  ")
}

/// Calibration on a correct renderer: 100 independent small Cornell
/// experiments (balance with the pyramid, nee) and 50 furnace experiments
/// (balance with the pyramid, pt; tests 1–3).
///
/// - Family-wise: the number of experiments that check fails at α = 0.01
///   and at α = 0.1 must not exceed the upper end of the central 99.9 %
///   interval of Binomial(n, α) (the rule controls the family-wise rate
///   at most at α; it is conservative because channels, blocks and pairs
///   are positively dependent, so there is no lower bound here).
/// - Single p-values, where the dependence is gone: per experiment the
///   green channel of every image-level comparison of test 1 and test 3
///   and of the first pair of each length of test 2, and of every block
///   of test 1 and of the first strategy of each length in the paired
///   test 2. The share below 0.1 and below 0.01 must lie in the
///   central 99.9 % binomial interval (two-sided: too conservative fails
///   too, which the family-wise count cannot show). The paired test 2
///   (each strategy against the weighted sum over the runs, the exact
///   variance of the difference) is exact in that sense; the unpaired
///   test 2 it replaces was not: two strategies of one pass share
///   subpaths (C[-1,2] and C[0,1] share y_0, y_1), so their estimates are
///   positively correlated and Welch's test of their difference, which
///   assumes independence, is conservative by construction (measured
///   before: ≈ 5–8 % below 0.1 depending on which pairs the CLT guard
///   admits).
#[test]
fn false_positive_rate_is_consistent_with_alpha() {
    let furnace = Size {
        res: 16,
        max_vertices: 5,
        ..SMALL
    };
    let cases: Vec<(&str, Size, [&str; 2], u64)> = (0..100)
        .map(|s| ("cornell", SMALL, ["balance", "nee"], 7000 + s))
        .chain((0..50).map(|s| ("furnace", furnace, ["balance", "pt"], 8000 + s)))
        .collect();
    let n = cases.len() as u64;
    let (mut fail01, mut fail10) = (0u64, 0u64);
    let mut examples = Vec::new();
    let (mut t1_image, mut t1_block, mut t2_image, mut t2_block, mut t3_image) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (scene, size, est, seed) in &cases {
        let input = memory_input(scene, *size, est, *seed);
        let r01 = check(&input, &CheckConfig::default());
        let cfg10 = CheckConfig {
            alpha: 0.1,
            ..Default::default()
        };
        let r10 = check(&input, &cfg10);
        if !r01.pass {
            fail01 += 1;
            examples.push(format!("{scene} seed {seed}: {}", describe_failures(&r01)));
        }
        if !r10.pass {
            fail10 += 1;
        }
        let (units, _, _) = units(&input, &CheckConfig::default());
        // Σw with the Cauchy–Schwarz variance bound (test 3) is conservative
        // by design: left out; the paired test 2 (exact variance) is in
        let mut seen = std::collections::HashSet::new();
        let mut first_pair = std::collections::HashMap::new();
        for u in units.iter().filter(|u| {
            u.channel == 1
                && (u.label.ends_with("(paired)")
                    || !u.subject.contains('Σ') && !u.label.contains('Σ'))
        }) {
            let list = match (u.test, u.scope) {
                (Test::Reference, Scope::Image) => &mut t1_image,
                (Test::Reference, Scope::Block) => &mut t1_block,
                (Test::Agreement, Scope::Image) if seen.insert(u.subject.clone()) => &mut t2_image,
                // one strategy per length: its blocks are independent
                (Test::Agreement, Scope::Block)
                    if *first_pair
                        .entry(u.subject.clone())
                        .or_insert(u.label.clone())
                        == u.label =>
                {
                    &mut t2_block
                }
                (Test::Furnace, Scope::Image) => &mut t3_image,
                _ => continue,
            };
            list.push(u.result.p);
        }
    }
    let (_, hi01) = binomial_interval(n, 0.01, 5e-4);
    let (_, hi10) = binomial_interval(n, 0.1, 5e-4);
    println!(
        "family-wise false-positive rate over {n} experiments: {fail01}/{n} at α = 0.01 (at most {hi01}), \
         {fail10}/{n} at α = 0.1 (at most {hi10})"
    );
    for e in &examples {
        println!("  {e}");
    }
    let mut bad = Vec::new();
    for (what, ps) in [
        ("test 1 image", &t1_image),
        ("test 1 block", &t1_block),
        ("test 2 image", &t2_image),
        ("test 2 block", &t2_block),
        ("test 3 image", &t3_image),
    ] {
        let m = ps.len() as u64;
        for level in [0.1, 0.01] {
            let k = ps.iter().filter(|&&p| p < level).count() as u64;
            let (lo, hi) = binomial_interval(m, level, 5e-4);
            println!(
                "{what} p-values: {k}/{m} below {level} (rate {:.4}, 99.9% interval [{lo}, {hi}])",
                k as f64 / m as f64
            );
            if !(lo..=hi).contains(&k) {
                bad.push(format!("{what} at {level}: {k}/{m}"));
            }
        }
    }
    assert_calibrated((fail01, hi01), (fail10, hi10), n, &bad);
}

/// The verdict of a calibration run: the experiments failing at α = 0.01
/// and at α = 0.1 (each with the upper end of its binomial interval), out
/// of `n`, and the p-value groups whose rate fell outside their interval.
pub(crate) fn assert_calibrated(at01: (u64, u64), at10: (u64, u64), n: u64, bad: &[String]) {
    let ((fail01, hi01), (fail10, hi10)) = (at01, at10);
    assert!(
        fail01 <= hi01,
        "too many false positives at α = 0.01: {fail01}/{n}"
    );
    assert!(
        fail10 <= hi10,
        "too many false positives at α = 0.1: {fail10}/{n}"
    );
    assert!(bad.is_empty(), "p-values not calibrated: {bad:?}");
}

/// Smallest family-adjusted p of a test ("1 reference", …) over image or block rows.
fn min_p(r: &Report, test: &str, image: bool) -> f64 {
    r.min_p(test, image).unwrap_or(1.0)
}

fn summary_line(r: &Report) -> String {
    let mut parts = Vec::new();
    for t in ["1 reference", "2 strategies", "3 furnace"] {
        for (image, scope) in [(true, "image"), (false, "block")] {
            if let Some(p) = r.min_p(t, image) {
                parts.push(format!("t{} {scope} p={p:.1e}", &t[..1]));
            }
        }
    }
    parts.join(", ")
}

/// Power at the default size: each injected defect must make check fail.
/// Cornell (DEFAULT size, nee and balance with the pyramid) and the
/// furnace with a thin lens (tests 1–3).
#[test]
fn injected_defects_make_check_fail() {
    let root = tmp("power");
    let cornell = spec("power", "cornell", DEFAULT, &["nee", "balance"], 11, "");
    // experiments/furnace.json's size (32×32, 16 runs × 16 spp), 5 vertices, reference 256 spp
    let fsize = Size {
        res: 32,
        max_vertices: 5,
        spp: 16,
        runs: 16,
        ref_spp: 256,
    };
    let extra = r#","camera":{"aperture":0.3,"focus_distance":0.5}"#;
    let furnace = spec("fpower", "furnace", fsize, &["pt", "balance"], 12, extra);
    // the negative of the negative controls: no defect, no failure
    for s in [&cornell, &furnace] {
        let (_, input) = run_store(s, Defect::None, &root);
        let r = check(&input, &CheckConfig::default());
        println!("{} without defect: {}", s.scene, summary_line(&r));
        assert!(r.pass, "{}: {}", s.scene, describe_failures(&r));
    }
    let cases = [
        (
            "(a) C[0,1] x 1.02",
            &cornell,
            Defect::ScaleStrategy {
                st: Strategy::new(0, 1),
                factor: 1.02,
            },
        ),
        (
            "(b) no cosine in C[1,1]",
            &cornell,
            Defect::DropConnectionCosine(Strategy::new(1, 1)),
        ),
        (
            "(c) weights of n=4 sum to 0.98",
            &cornell,
            Defect::ScaleWeights { n: 4, factor: 0.98 },
        ),
        (
            "(d) no Russian-roulette factor",
            &cornell,
            Defect::DropRussianRoulette,
        ),
        (
            "(b) furnace: no cosine in C[1,1]",
            &furnace,
            Defect::DropConnectionCosine(Strategy::new(1, 1)),
        ),
        (
            "(c) furnace: weights of n=4 x 0.98",
            &furnace,
            Defect::ScaleWeights { n: 4, factor: 0.98 },
        ),
        (
            "(d) furnace: no Russian roulette",
            &furnace,
            Defect::DropRussianRoulette,
        ),
    ];
    let mut missed = Vec::new();
    for (what, s, defect) in cases {
        let (_, input) = run_store(s, defect, &root);
        let r = check(&input, &CheckConfig::default());
        println!(
            "{what}: {} -> {}",
            summary_line(&r),
            if r.pass { "PASS" } else { "FAIL" }
        );
        println!("  {}", describe_failures(&r));
        if r.pass {
            missed.push(what);
        }
    }
    assert!(missed.is_empty(), "not detected: {missed:?}");
    std::fs::remove_dir_all(&root).ok();
}

/// The smallest bias each test detects at the default size: one strategy
/// scaled by f (C[0,1], direct light by NEE) and the MIS weights of one
/// length (n = 4) scaled by f, |f − 1| ∈ {0.005, 0.01, 0.02, 0.05}. For
/// each defect the factors are tried from small to large and the first
/// one each test (and scope) rejects is printed with the relative bias it
/// caused in the image of balance. Asserted: every defect is detected by
/// some test at |f − 1| ≤ 0.02 (f = 1 passes: injected_defects_make_check_fail).
#[test]
fn smallest_detected_bias() {
    let root = tmp("sweep");
    let cornell = spec("sweep", "cornell", DEFAULT, &["balance"], 11, "");
    let steps = [0.005, 0.01, 0.02, 0.05];
    type MakeDefect = fn(f64) -> Defect;
    let defects: [(&str, MakeDefect); 2] = [
        ("C[0,1] x f", |f| Defect::ScaleStrategy {
            st: Strategy::new(0, 1),
            factor: f as f32,
        }),
        ("weights n=4 x f", |f| Defect::ScaleWeights {
            n: 4,
            factor: f,
        }),
    ];
    for (what, make) in defects {
        let mut first: Vec<(String, f64, f64)> = Vec::new();
        for d in steps {
            let f = if what.starts_with("weights") {
                1.0 - d
            } else {
                1.0 + d
            };
            let (_, input) = run_store(&cornell, make(f), &root);
            let r = check(&input, &CheckConfig::default());
            for t in ["1 reference", "2 strategies"] {
                for image in [true, false] {
                    let key = format!("test {t} {}", if image { "image" } else { "block" });
                    if min_p(&r, t, image) < r.alpha && !first.iter().any(|x| x.0 == key) {
                        // relative bias of balance's image against the reference
                        let rel = r
                            .rows
                            .iter()
                            .find(|x| x.subject == "balance" && x.scope == "image")
                            .and_then(|x| x.rel_diff)
                            .unwrap_or(f64::NAN);
                        first.push((key, f, rel));
                    }
                }
            }
            let images = first.iter().filter(|x| x.0.ends_with("image")).count();
            if images == 2 {
                break;
            }
        }
        for (key, f, rel) in &first {
            println!("{what}: {key} first rejects f = {f} (balance image bias {rel:+.4})");
        }
        let detected = first
            .iter()
            .map(|x| (x.1 - 1.0).abs())
            .fold(f64::INFINITY, f64::min);
        println!("{what}: smallest detected |f - 1| = {detected}");
        assert!(
            detected <= 0.02 + 1e-12,
            "{what} not detected at |f - 1| = 0.02"
        );
    }
    std::fs::remove_dir_all(&root).ok();
}

/// `mislab check <results folder>`: exit status 0 and a check.json with
/// per-block z-scores on a correct store; non-zero on a store with a
/// dropped Russian-roulette factor (α = 0.01).
#[test]
fn command_exit_status_and_check_json() {
    let root = tmp("cli");
    let size = Size {
        res: 16,
        max_vertices: 4,
        spp: 8,
        runs: 4,
        ref_spp: 64,
    };
    let s = spec("cli", "cornell", size, &["balance"], 21, "");
    let bin = env!("CARGO_BIN_EXE_mislab");
    for (defect, ok) in [(Defect::None, true), (Defect::DropRussianRoulette, false)] {
        let (dir, _) = run_store(&s, defect, &root);
        let out = std::process::Command::new(bin)
            .arg("check")
            .arg(&dir)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        // README "Exit codes": 0 pass, 1 a detected bias
        assert_eq!(
            out.status.code(),
            Some(if ok { 0 } else { 1 }),
            "{defect:?}:\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains("estimator / strategy") && stdout.contains("p (adj.)"),
            "{stdout}"
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("check.json")).unwrap())
                .unwrap();
        assert_eq!(json["pass"].as_bool(), Some(ok));
        // every test row states its smallest detectable bias, the headline too
        let headline = json["headline"].as_str().unwrap_or_default();
        assert!(
            headline.starts_with(if ok { "PASS" } else { "FAIL" })
                && headline.contains("smallest detectable bias")
                && stdout.contains(headline),
            "{headline}"
        );
        assert!(json["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["p_value"].is_number())
            .all(|r| r["mdb"].as_f64().is_some_and(|d| d > 0.0)));
        let z = json["z_scores"]["balance"]
            .as_array()
            .expect("z-scores of balance");
        assert!(!z.is_empty() && z.iter().all(|v| v.as_f64().is_some_and(f64::is_finite)));
    }
    std::fs::remove_dir_all(&root).ok();
}

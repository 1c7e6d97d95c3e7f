//! The golden references of tests/golden/ (`mislab check --golden`,
//! `mislab::check::golden`): the current build against the runs of the
//! build that saved them, its negative control, and its false-positive
//! calibration.
//!
//! Significance: the family-wise level α = 0.01 of `check` (the golden
//! groups get their Bonferroni share, Šidák within), α = 0.1 too in the
//! calibration. Seeds are fixed: the check's runs use the specs' seed 1,
//! the goldens were rendered with `golden_seed(1)` (independent streams).
//! Negative control: C[0,1] (next-event estimation of direct light)
//! scaled by 1.01 through the test-only `Defect::ScaleStrategy` must fail
//! the golden test on both scenes, and C[1,1] (interior) on the furnace. When tests/golden/ is regenerated on
//! purpose (`make golden`), the commit says why.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use mislab::check::golden::{self, Build, Golden, Key};
use mislab::check::{CheckConfig, Report, Test};
use mislab::experiment::spec::CameraSpec;
use mislab::experiment::{run, RunOptions, Spec};
use mislab::transport::bdpt::Defect;
use mislab::transport::Strategy;

use crate::check::{binomial_interval, describe_failures, memory_input, Size};

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn tmp(tag: &str) -> PathBuf {
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("mislab-golden-{}-{tag}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The committed golden scenes: (spec, golden folder).
fn goldens() -> Vec<(Spec, PathBuf)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    ["furnace", "cornell"]
        .iter()
        .map(|n| {
            (
                Spec::load(&root.join(format!("{n}.json"))).unwrap(),
                root.join(n),
            )
        })
        .collect()
}

/// Runs `spec` with `defect` into `root` and checks it against `golden`.
fn check_against(spec: &Spec, defect: Defect, golden: &Path, root: &Path) -> Report {
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let opts = RunOptions {
        out: Some(root.join(format!("{}-{k}", spec.name))),
        quiet: true,
        references: Some(root.join("references")),
        defect,
        ..Default::default()
    };
    let dir = run(spec, None, &opts).unwrap();
    golden::check_dir(&dir, &CheckConfig::default(), golden).unwrap()
}

/// Smallest family-adjusted p of the golden rows (image or block scope).
fn golden_p(r: &Report, image: bool) -> f64 {
    r.min_p(Test::Golden.label(), image).unwrap_or(1.0)
}

fn golden_failed(r: &Report) -> bool {
    r.failures().iter().any(|f| f.test == Test::Golden.label())
}

/// C[0,1] scaled by `factor`.
fn scale_nee(factor: f32) -> Defect {
    Defect::ScaleStrategy {
        st: Strategy::new(0, 1),
        factor,
    }
}

/// The current build against tests/golden passes (every test of check,
/// the golden one included, which tests something); C[0,1] × 1.01 fails
/// the golden test on both scenes, and C[1,1] × 1.01 on the furnace.
#[test]
fn current_build_matches_the_goldens_and_a_one_percent_scale_fails() {
    let root = tmp("ci");
    for (spec, dir) in goldens() {
        let r = check_against(&spec, Defect::None, &dir, &root);
        let units: usize = r
            .rows
            .iter()
            .filter(|x| x.test == Test::Golden.label())
            .map(|x| x.units)
            .sum();
        println!(
            "{}: golden image p = {:.3}, block p = {:.3}, {units} golden units",
            spec.name,
            golden_p(&r, true),
            golden_p(&r, false)
        );
        assert!(units > 0, "{}: the golden test tested nothing", spec.name);
        assert!(r.pass, "{}: {}", spec.name, describe_failures(&r));
        let bad = check_against(&spec, scale_nee(1.01), &dir, &root);
        println!(
            "{} with C[0,1] x 1.01: golden image p = {:.1e}",
            spec.name,
            golden_p(&bad, true)
        );
        assert!(
            golden_failed(&bad),
            "{}: C[0,1] x 1.01 passed the golden test",
            spec.name
        );
        if spec.scene == "furnace" {
            // an interior strategy (one light and one eye vertex)
            let st = Strategy::new(1, 1);
            let bad = check_against(
                &spec,
                Defect::ScaleStrategy { st, factor: 1.01 },
                &dir,
                &root,
            );
            println!(
                "{} with C[1,1] x 1.01: golden image p = {:.1e}",
                spec.name,
                golden_p(&bad, true)
            );
            assert!(
                golden_failed(&bad),
                "furnace: C[1,1] x 1.01 passed the golden test"
            );
        }
    }
    std::fs::remove_dir_all(&root).ok();
}

/// The sweep behind the stated sensitivity (run once, reported in the
/// README): for C[0,1] and C[1,1] scaled by 1 + d, d ∈ {0.005, 0.01,
/// 0.02}, on both golden scenes, whether the golden test fails and the
/// smallest adjusted p of its image and block rows.
#[test]
#[ignore]
fn golden_sensitivity_sweep() {
    let root = tmp("sweep");
    for (spec, dir) in goldens() {
        for st in [Strategy::new(0, 1), Strategy::new(1, 1)] {
            for d in [0.005f32, 0.01, 0.02] {
                let defect = Defect::ScaleStrategy {
                    st,
                    factor: 1.0 + d,
                };
                let r = check_against(&spec, defect, &dir, &root);
                println!(
                    "{} {st} x {}: golden {} (image p = {:.1e}, block p = {:.1e})",
                    spec.name,
                    1.0 + d,
                    if golden_failed(&r) { "FAIL" } else { "pass" },
                    golden_p(&r, true),
                    golden_p(&r, false)
                );
            }
        }
    }
    std::fs::remove_dir_all(&root).ok();
}

/// A change of scene or settings is refused with every differing field
/// named; runs, spp and seed are not part of the key, nor is the
/// transport version.
#[test]
fn key_mismatch_names_what_differs() {
    let key = Key {
        scene: "cornell".into(),
        scene_content: "builtin:cornell".into(),
        width: 32,
        height: 32,
        max_vertices: 5,
        pinhole: true,
        camera: CameraSpec::default(),
        has_delta: false,
        furnace: None,
    };
    assert!(key.differences(&key.clone()).is_empty());
    let other = Key {
        width: 64,
        max_vertices: 6,
        ..key.clone()
    };
    let d = key.differences(&other).join("; ");
    assert!(
        d.contains("width: golden 32, current 64") && d.contains("max_vertices"),
        "{d}"
    );
    assert!(!d.contains("height"), "{d}");
    let json = serde_json::to_string(&key).unwrap();
    assert!(
        !json.contains("transport") && !json.contains("seed"),
        "{json}"
    );
    // the committed goldens: a store of another resolution is refused
    let root = tmp("key");
    let (spec, dir) = goldens().remove(1);
    let mut small = spec.clone();
    small.resolution = Some([8, 8]);
    small.runs = 2;
    small.spp = 1;
    let opts = RunOptions {
        out: Some(root.join("small")),
        quiet: true,
        references: Some(root.join("references")),
        ..Default::default()
    };
    let store = run(&small, None, &opts).unwrap();
    let e = format!(
        "{:#}",
        golden::check_dir(&store, &CheckConfig::default(), &dir).unwrap_err()
    );
    assert!(
        e.contains("does not match the golden") && e.contains("width: golden 32, current 8"),
        "{e}"
    );
    std::fs::remove_dir_all(&root).ok();
}

/// False-positive calibration of the golden test alone: `n` independent
/// pairs (golden from one seed, current runs from another) of a tiny
/// in-memory Cornell box (balance with the pyramid, and nee). The other
/// tests are switched off in the current input (no reference, scene facts
/// unknown: tests 1 and 2 skip) so that the family-wise rate measured is
/// the golden test's. Asserted like tests/it/check/: the number of
/// failing pairs at α = 0.01 and 0.1 at most the upper end of the central
/// 99.9 % interval of Binomial(n, α) (the rule is conservative under
/// positive dependence, so no lower end), and the green-channel p-values
/// (image and blocks) of the subjects whose contributions stay in their
/// pixel inside the central 99.9 % interval at 0.1 and 0.01 (two-sided: a
/// too conservative test fails too); for the splatting subjects only the
/// upper end ([`stays_in_pixel`]).
fn calibrate(n: u64, size: Size) {
    let build = Build::current();
    let (mut fail01, mut fail10) = (0u64, 0u64);
    let (mut pixel_p, mut splat_p) = (Vec::new(), Vec::new());
    let mut examples = Vec::new();
    let mut per_subject = std::collections::BTreeMap::<String, (u64, u64)>::new();
    for s in 0..n {
        let g = memory_input("cornell", size, &["balance", "nee"], 20_000 + s);
        let key = dummy_key(&g);
        let golden = Golden::from_input(&g, key, build.clone(), 20_000 + s);
        let mut cur = memory_input("cornell", size, &["balance", "nee"], 30_000 + s);
        cur.reference = None;
        cur.has_delta = None;
        let r01 = golden::check(&cur, &CheckConfig::default(), &golden);
        let cfg10 = CheckConfig {
            alpha: 0.1,
            ..Default::default()
        };
        let r10 = golden::check(&cur, &cfg10, &golden);
        assert!(r01.rows.iter().all(|r| r.test == Test::Golden.label()));
        if !r01.pass {
            fail01 += 1;
            examples.push(format!("seed {s}: {}", describe_failures(&r01)));
        }
        fail10 += u64::from(!r10.pass);
        for u in golden::units(&cur, &CheckConfig::default(), &golden) {
            if u.channel != 1 {
                continue;
            }
            let e = per_subject.entry(u.subject.clone()).or_insert((0, 0));
            e.0 += 1;
            e.1 += u64::from(u.result.p < 0.1);
            if stays_in_pixel(&u.subject) {
                pixel_p.push(u.result.p);
            } else {
                splat_p.push(u.result.p);
            }
        }
    }
    let (_, hi01) = binomial_interval(n, 0.01, 5e-4);
    let (_, hi10) = binomial_interval(n, 0.1, 5e-4);
    println!(
        "golden family-wise false positives over {n} pairs: {fail01}/{n} at α = 0.01 (at most {hi01}), {fail10}/{n} at α = 0.1 (at most {hi10})"
    );
    for e in &examples {
        println!("  {e}");
    }
    for (subject, (m, k)) in &per_subject {
        println!("  {subject}: {k}/{m} green p-values below 0.1");
    }
    let mut bad = Vec::new();
    for (what, ps, two_sided) in [("in-pixel", &pixel_p, true), ("splatting", &splat_p, false)] {
        let m = ps.len() as u64;
        for level in [0.1, 0.01] {
            let k = ps.iter().filter(|&&p| p < level).count() as u64;
            let (lo, hi) = binomial_interval(m, level, 5e-4);
            println!(
                "golden {what} p-values (image and blocks, G): {k}/{m} below {level} (99.9% interval [{lo}, {hi}])"
            );
            let lo = if two_sided { lo } else { 0 };
            if !(lo..=hi).contains(&k) {
                bad.push(format!("{what}: {k}/{m} below {level}"));
            }
        }
    }
    crate::check::assert_calibrated((fail01, hi01), (fail10, hi10), n, &bad);
}

/// Do the contributions of `subject` stay in their pixel? Eye-side
/// strategies `C[i,j]`, j ≥ 1, and the estimators built of them (`nee`,
/// `pt`) do; light-side strategies (j ≤ 0) and combinations splat the
/// W·H light subpaths of a pass over the image, whose fixed number makes
/// pixels negatively correlated: the sum of pixel variances then
/// overestimates the variance of an image or block mean, and their
/// Welch test is conservative (only the upper end is asserted).
fn stays_in_pixel(subject: &str) -> bool {
    match subject {
        "nee" | "pt" => true,
        s => s
            .strip_prefix("C[")
            .and_then(|r| {
                r.trim_end_matches(']')
                    .split(',')
                    .nth(1)?
                    .parse::<i32>()
                    .ok()
            })
            .is_some_and(|j| j >= 1),
    }
}

fn dummy_key(input: &mislab::check::CheckInput) -> Key {
    Key {
        scene: input.scene.clone(),
        scene_content: format!("builtin:{}", input.scene),
        width: input.width,
        height: input.height,
        max_vertices: input.max_vertices,
        pinhole: input.pinhole,
        camera: CameraSpec::default(),
        has_delta: input.has_delta.unwrap_or(false),
        furnace: input.furnace,
    }
}

/// The CI variant: 100 pairs at 12×12, 4 vertices, 8 runs × 4 spp.
#[test]
fn false_positive_rate_is_consistent_with_alpha() {
    let size = Size {
        res: 12,
        max_vertices: 4,
        spp: 4,
        runs: 8,
        ref_spp: 16,
    };
    calibrate(100, size);
}

/// The larger calibration (run once, reported in the README): 200 pairs
/// at 24×24, 4 vertices, 8 runs × 8 spp.
#[test]
#[ignore]
fn false_positive_rate_is_consistent_with_alpha_large() {
    let size = Size {
        res: 24,
        max_vertices: 4,
        spp: 8,
        runs: 8,
        ref_spp: 16,
    };
    calibrate(200, size);
}

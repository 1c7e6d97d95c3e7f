//! The experiment harness end to end on tiny specs: determinism at 1 and 2
//! threads, bit-identical `--resume`, the reference cache, nothing
//! overwritten by a failed run, the memory limit.

use std::path::{Path, PathBuf};

use mislab::experiment::{run, Results, RunOptions, Spec};

use crate::common;
use common::store::contents;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(extra: &str) -> Spec {
    Spec::parse(
        &format!(
            r#"{{"name":"tiny","scene":"furnace","resolution":[8,6],"max_vertices":4,"camera":{{"aperture":0.2}},
               "estimators":["pt","balance","lt"],"pyramid":true,"spp":4,"runs":4,
               "reference":{{"estimator":"balance","spp":32,"batches":4}},"seed":9{extra}}}"#
        ),
        "tiny.json",
    )
    .unwrap()
}

fn opts(dir: &Path) -> RunOptions {
    RunOptions {
        out: Some(dir.join("tiny")),
        references: Some(dir.join("refs")),
        quiet: true,
        ..Default::default()
    }
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn bit_identical_at_one_and_two_threads() {
    let (a, b) = (tmp("t1"), tmp("t2"));
    let s = spec("");
    let ra = in_pool(1, || run(&s, None, &opts(&a)).unwrap());
    let rb = in_pool(2, || run(&s, None, &opts(&b)).unwrap());
    let (ca, cb) = (contents(&ra), contents(&rb));
    assert!(ca.len() > 20, "too few files: {}", ca.len());
    assert_eq!(
        ca.iter().map(|c| &c.0).collect::<Vec<_>>(),
        cb.iter().map(|c| &c.0).collect::<Vec<_>>()
    );
    for (x, y) in ca.iter().zip(&cb) {
        assert!(x.1 == y.1, "{} differs between 1 and 2 threads", x.0);
    }
    let r = Results::load(&ra).unwrap();
    assert_eq!(r.summary.runs, 4);
    assert_eq!(r.summary.estimators.len(), 3);
    assert_eq!(r.summary.pyramid.as_ref().unwrap().estimator, "balance");
    assert!(r.estimator_image("balance", "relmse").is_ok());
    assert!(r.pyramid_image("C[1,-1]", "unweighted", "mean").is_ok());
}

#[test]
fn resume_gives_the_uninterrupted_result_and_failures_overwrite_nothing() {
    let (a, b) = (tmp("full"), tmp("resumed"));
    let s = spec("");
    let full = run(&s, None, &opts(&a)).unwrap();
    // a previous result in b survives a failed (interrupted) run
    let first = run(&s, None, &opts(&b)).unwrap();
    let before = contents(&first);
    let mut o = opts(&b);
    o.stop_after_runs = Some(5);
    let s2 = spec(r#","epsilon":0.02"#); // another spec, so that results would differ
    assert!(run(&s2, None, &o).is_err());
    assert_eq!(
        contents(&first),
        before,
        "a failed run changed the previous results"
    );
    // resume the interrupted run of s2 and compare with an uninterrupted s2
    o.stop_after_runs = None;
    o.resume = true;
    let resumed = run(&s2, None, &o).unwrap();
    let c = tmp("full2");
    let full2 = run(&s2, None, &opts(&c)).unwrap();
    let (x, y) = (contents(&resumed), contents(&full2));
    assert_eq!(x.len(), y.len());
    for (p, q) in x.iter().zip(&y) {
        assert!(
            p.1 == q.1,
            "{} differs between resumed and uninterrupted runs",
            p.0
        );
    }
    assert_ne!(
        contents(&full),
        x,
        "the two specs should give different summaries"
    );
}

#[test]
fn reference_is_cached_by_key_and_memory_limit_refuses() {
    let d = tmp("cache");
    let s = spec("");
    let r1 = Results::load(&run(&s, None, &opts(&d)).unwrap()).unwrap();
    assert_eq!(r1.summary.reference.source, "rendered");
    let r2 = Results::load(&run(&s, None, &opts(&d)).unwrap()).unwrap();
    assert_eq!(r2.summary.reference.source, "cached");
    assert_eq!(r1.summary.reference.key, r2.summary.reference.key);
    let s3 = Spec::parse(
        &serde_json::to_string(&s)
            .unwrap()
            .replace("\"spp\":32", "\"spp\":36"),
        "x",
    )
    .unwrap();
    let r3 = Results::load(&run(&s3, None, &opts(&d)).unwrap()).unwrap();
    assert_eq!(r3.summary.reference.source, "rendered");
    assert_ne!(r3.summary.reference.key, r1.summary.reference.key);
    let mut o = opts(&d);
    o.max_memory_mib = Some(0);
    let e = run(&s, None, &o).unwrap_err().to_string();
    assert!(e.contains("--max-memory"), "{e}");
}

/// On the furnace against its analytic image (a constant EXR given as the
/// reference): MSE equals the variance (no bias) within the sampling
/// tolerance, and MSE falls as 1/spp (log-log slope −1 ± 0.1).
#[test]
fn furnace_mse_is_variance_and_falls_as_one_over_spp() {
    let d = tmp("analytic");
    // paths of 2..=4 vertices: Le (1 + a + a²) with a = 0.5, Le = 1
    let exact = 1.0 + 0.5 + 0.25;
    let img = mislab::image::Image {
        width: 8,
        height: 6,
        data: vec![[exact; 3]; 48],
    };
    mislab::image::write_exr(&d.join("exact.exr"), &img).unwrap();
    let s = Spec::parse(
        &format!(
            r#"{{"name":"tiny","scene":"furnace","resolution":[8,6],"max_vertices":4,"estimators":["pt","balance"],
               "spp":64,"runs":24,"reference":{{"path":"{}"}},"seed":3}}"#,
            d.join("exact.exr").display()
        ),
        "analytic.json",
    )
    .unwrap();
    let r = Results::load(&run(&s, None, &opts(&d)).unwrap()).unwrap();
    for e in &r.summary.estimators {
        // E[MSE] = σ² + bias² against the exact image and E[s²] = σ²: with
        // no bias MSE/s² ≈ 1. Over 144 pixel-channels of 24 runs each the
        // ratio's relative standard deviation is about sqrt(2/(24·144)) ≈
        // 2.4 % (more with correlated pixels): allow 0.1.
        let ratio = e.mse / e.variance_mean;
        println!(
            "{}: MSE {:.4e}, variance {:.4e}, ratio {ratio:.4}",
            e.name, e.mse, e.variance_mean
        );
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "{}: MSE/variance = {ratio}",
            e.name
        );
        let c = &e.convergence;
        let (a, b) = (c.first().unwrap(), c.last().unwrap());
        let slope = (b.mse.ln() - a.mse.ln()) / ((b.spp as f64).ln() - (a.spp as f64).ln());
        println!(
            "{}: convergence slope {slope:.3} over spp {}..{}",
            e.name, a.spp, b.spp
        );
        assert!((slope + 1.0).abs() < 0.1, "{}: slope {slope}", e.name);
    }
}

/// Negative control of the test above: a biased reference (2 % off; the 0.1 tolerance
/// on MSE/s² corresponds to a bias of about 1.3 % here) makes
/// MSE exceed the variance.
#[test]
fn negative_control_biased_reference_breaks_mse_equals_variance() {
    let d = tmp("analytic-neg");
    let img = mislab::image::Image {
        width: 8,
        height: 6,
        data: vec![[1.75 * 1.02; 3]; 48],
    };
    mislab::image::write_exr(&d.join("off.exr"), &img).unwrap();
    let s = Spec::parse(
        &format!(
            r#"{{"name":"tiny","scene":"furnace","resolution":[8,6],"max_vertices":4,"estimators":["balance"],
               "spp":64,"runs":24,"reference":{{"path":"{}"}},"seed":3}}"#,
            d.join("off.exr").display()
        ),
        "analytic.json",
    )
    .unwrap();
    let r = Results::load(&run(&s, None, &opts(&d)).unwrap()).unwrap();
    let e = &r.summary.estimators[0];
    let ratio = e.mse / e.variance_mean;
    assert!(
        ratio > 1.1,
        "a 2% bias went unnoticed: MSE/variance = {ratio}"
    );
}

/// The store is self-sufficient and versioned: summary.json records the
/// scene's identity and facts (the furnace's closed form), `check` reads
/// them from the store alone (a scene name that no longer resolves does
/// not matter), a summary without a schema version is refused with what
/// to do, and `Results::is_current` (what `mislab check SPEC` asks before
/// running) says no for it, for another spec and for another transport
/// version.
#[test]
fn store_records_scene_facts_and_refuses_unversioned_summaries() {
    use mislab::experiment::results::SCHEMA_VERSION;
    let d = tmp("schema");
    let s = spec("");
    let dir = run(&s, None, &opts(&d)).unwrap();
    let r = Results::load(&dir).unwrap();
    assert_eq!(r.summary.schema_version, SCHEMA_VERSION);
    assert_eq!(r.summary.scene_id, "builtin:furnace");
    let f = r
        .summary
        .scene_facts
        .analytic
        .expect("the furnace's answer");
    assert_eq!((f.le, f.albedo), (1.0, 0.5));
    assert!(!r.summary.scene_facts.has_delta);
    assert!(Results::is_current(&dir, &s));
    assert!(!Results::is_current(&dir, &spec(r#","epsilon":0.02"#)));

    // check reads the facts from the store, never the scene
    let path = dir.join("summary.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let renamed = good.replace("\"scene\": \"furnace\"", "\"scene\": \"no-such-scene\"");
    assert_ne!(renamed, good);
    std::fs::write(&path, &renamed).unwrap();
    let input = mislab::check::CheckInput::load(&Results::load(&dir).unwrap()).unwrap();
    assert_eq!(input.has_delta, Some(false));
    assert_eq!(input.furnace, Some(f));

    // another transport version is stale
    let stale = good.replace(
        &format!(
            "\"transport_version\": \"{}\"",
            mislab::transport::TRANSPORT_VERSION
        ),
        "\"transport_version\": \"0-old\"",
    );
    assert_ne!(stale, good);
    std::fs::write(&path, &stale).unwrap();
    assert!(Results::load(&dir).is_ok() && !Results::is_current(&dir, &s));

    // a store written before the schema version: a clear error
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v.as_object_mut().unwrap().remove("schema_version");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let e = format!("{:#}", Results::load(&dir).err().unwrap());
    assert!(
        e.contains("summary.json")
            && e.contains("no schema version")
            && e.contains("mislab check SPEC"),
        "{e}"
    );
    assert!(!Results::is_current(&dir, &s));
    v["schema_version"] = serde_json::json!(SCHEMA_VERSION + 1);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let e = format!("{:#}", Results::load(&dir).err().unwrap());
    assert!(
        e.contains(&format!("schema version {}", SCHEMA_VERSION + 1)),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Settings from a spec have the command line's limits, and a mistyped
/// scene is answered with the closest built-in name.
#[test]
fn spec_settings_are_validated_like_the_command_line() {
    for (extra, key) in [
        (r#","max_vertices":65"#, "'max_vertices' 65"),
        (
            r#","camera":{"focus_distance":0}"#,
            "'camera.focus_distance' 0",
        ),
        (r#","camera":{"aperture":-1}"#, "'camera.aperture' -1"),
        (r#","resolution":[20000,4]"#, "'resolution' 20000x4"),
        (r#","spp":0"#, "'spp' 0"),
    ] {
        let spp = if extra.contains("\"spp\"") {
            ""
        } else {
            r#","spp":4"#
        };
        let text = format!(r#"{{"name":"t","scene":"furnace","estimators":["pt"]{spp}{extra}}}"#);
        let e = format!("{:#}", Spec::parse(&text, "s.json").unwrap_err());
        assert!(e.contains(key), "{extra}: {e}");
    }
    let s = Spec::parse(
        r#"{"name":"t","scene":"furnce","estimators":["pt"],"spp":4}"#,
        "s.json",
    )
    .unwrap();
    let e = format!("{:#}", run(&s, None, &opts(&tmp("typo"))).unwrap_err());
    assert!(e.contains("did you mean 'furnace'?"), "{e}");
}

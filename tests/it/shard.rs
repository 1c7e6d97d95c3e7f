//! Sharded experiments: `run --shard K/N` then `merge` gives the store of
//! one machine bit for bit at N = 1, 2, 3 and 7 (reference batches rendered
//! by the shards, and a cached reference), and with path classes (their
//! EXRs and summary figures, the reference's too) at N = 2; resuming a shard that stopped
//! mid-way; and the refusals (K ≥ N, mixed N, another spec, a corrupted or
//! truncated unit file, a unit claimed by two shards, missing shards with
//! the rerun line), each leaving the previous store untouched.

use std::path::{Path, PathBuf};

use mislab::experiment::merge::{merge, MergeOptions};
use mislab::experiment::shard::{run_shard, shards_dir};
use mislab::experiment::unit_file;
use mislab::experiment::{run, RunOptions, Spec};

use crate::common;
use common::store::contents;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-shard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 4 reference batches + 3 estimators × 5 runs = 19 units.
fn spec(seed: u64) -> Spec {
    Spec::parse(
        &format!(
            r#"{{"name":"tiny","scene":"furnace","resolution":[8,6],"max_vertices":4,"camera":{{"aperture":0.2}},
               "estimators":["pt","balance","lt"],"pyramid":true,"spp":4,"runs":5,
               "reference":{{"estimator":"balance","spp":32,"batches":4}},"seed":{seed}}}"#
        ),
        "tiny.json",
    )
    .unwrap()
}

fn opts(out: &Path, refs: &Path) -> RunOptions {
    RunOptions {
        out: Some(out.to_path_buf()),
        references: Some(refs.to_path_buf()),
        quiet: true,
        ..Default::default()
    }
}

fn mopts(refs: &Path) -> MergeOptions {
    MergeOptions {
        quiet: true,
        references: Some(refs.to_path_buf()),
        ..Default::default()
    }
}

fn shards(spec: &Spec, o: &RunOptions, n: u32) {
    for k in 0..n {
        run_shard(spec, None, o, k, n).unwrap();
    }
}

fn err_of<T>(r: anyhow::Result<T>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn merged_shards_are_bit_identical_to_one_machine_at_any_n() {
    let d = tmp("identity");
    let s = spec(9);
    let single = run(&s, None, &opts(&d.join("single"), &d.join("refs-single"))).unwrap();
    let want = contents(&single);
    assert!(want.iter().any(|(f, _)| f.ends_with("second_moment.exr")));
    for n in [1u32, 2, 3, 7] {
        // a fresh reference cache each time: the shards render its batches
        let (out, refs) = (d.join(format!("n{n}")), d.join(format!("refs-{n}")));
        shards(&s, &opts(&out, &refs), n);
        merge(&out, &mopts(&refs)).unwrap();
        assert!(
            contents(&out) == want,
            "merge of {n} shards differs from the single-machine store"
        );
    }
    // the reference already cached: the shards skip its batches
    let out = d.join("cached");
    shards(&s, &opts(&out, &d.join("refs-single")), 3);
    let mut cached = 0;
    for k in 0..3 {
        for e in std::fs::read_dir(shards_dir(&out).join(k.to_string())).unwrap() {
            let p = e.unwrap().path();
            if p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("reference-")
            {
                assert_eq!(unit_file::read_header(&p).unwrap().content, "cached");
                cached += 1;
            }
        }
    }
    assert_eq!(cached, 4, "every reference batch is a unit of some shard");
    merge(&out, &mopts(&d.join("refs-single"))).unwrap();
    assert!(
        contents(&out) == want,
        "merge with a cached reference differs"
    );
    // negative control: the comparison sees a different experiment
    let other = run(
        &spec(10),
        None,
        &opts(&d.join("seed10"), &d.join("refs-10")),
    )
    .unwrap();
    assert!(contents(&other) != want);
}

/// Path classes: the class accumulators travel in the unit files and
/// `merge` folds them (and the reference's) in canonical order, so the
/// class EXRs and summary.json's `path_classes` equal one machine's bit for
/// bit. mirror-caustic at 8×6 with a mirror and glass: several classes are
/// non-zero (asserted, so that the comparison is not of empty images).
#[test]
fn merged_shards_with_path_classes_are_bit_identical_to_one_machine() {
    let d = tmp("classes");
    let s = Spec::parse(
        r#"{"name":"tinyc","scene":"mirror-caustic","resolution":[8,6],"max_vertices":5,
           "estimators":["pt","lt-nee","balance"],"spp":2,"runs":3,
           "reference":{"estimator":"balance","spp":8,"batches":2},"seed":4,
           "path_classes":["L D E","L S+ D E","L .* S E"]}"#,
        "tinyc.json",
    )
    .unwrap();
    let single = run(&s, None, &opts(&d.join("single"), &d.join("refs-single"))).unwrap();
    let want = contents(&single);
    let class_files = want
        .iter()
        .filter(|(f, _)| f.starts_with("classes/") && f.ends_with("mean.exr"))
        .count();
    // 4 classes × (reference + 3 estimators)
    assert_eq!(class_files, 16);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(single.join("summary.json")).unwrap()).unwrap();
    let nonzero = summary["path_classes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["reference_mean"].as_array().unwrap()[0].as_f64().unwrap() > 0.0)
        .count();
    assert!(nonzero >= 3, "{nonzero} non-zero classes");
    let (out, refs) = (d.join("n2"), d.join("refs-2"));
    for k in 0..2 {
        // the folder of a spec named by a bare file name (`mislab run
        // x.json --shard 0/2`) is "", which once failed "cannot make an
        // empty path absolute"
        run_shard(&s, Some(Path::new("")), &opts(&out, &refs), k, 2).unwrap();
    }
    merge(&out, &mopts(&refs)).unwrap();
    let got = contents(&out);
    for ((f, a), (g, b)) in want.iter().zip(&got) {
        assert!(f == g && a == b, "{f} / {g} differ after the merge");
    }
    assert_eq!(want.len(), got.len());
}

#[test]
fn a_stopped_shard_resumes_unit_by_unit_and_merge_names_what_is_missing() {
    let d = tmp("resume");
    let (s, refs) = (spec(9), d.join("refs"));
    let single = run(&s, None, &opts(&d.join("single"), &refs)).unwrap();
    let out = d.join("sharded");
    let mut o = opts(&out, &d.join("refs-sharded"));
    run_shard(&s, None, &o, 0, 3).unwrap();
    o.stop_after_runs = Some(2);
    let e = err_of(run_shard(&s, None, &o, 1, 3));
    assert!(e.contains("stopped after 2 units"), "{e}");
    // shard 1 incomplete, shard 2 never started
    let e = err_of(merge(&out, &mopts(&d.join("refs-sharded"))));
    assert!(e.contains("shard 1: incomplete, 2 of"), "{e}");
    assert!(e.contains("shard 2: missing"), "{e}");
    assert!(e.contains("sbatch --array=1,2 "), "{e}");
    assert!(!out.exists(), "a refused merge wrote {}", out.display());
    o.stop_after_runs = None;
    o.resume = true;
    run_shard(&s, None, &o, 1, 3).unwrap();
    run_shard(&s, None, &o, 2, 3).unwrap();
    merge(&out, &mopts(&d.join("refs-sharded"))).unwrap();
    assert!(contents(&out) == contents(&single));
}

#[test]
fn bad_shards_are_refused_and_overwrite_nothing() {
    let d = tmp("bad");
    let (s, refs) = (spec(9), d.join("refs"));
    let out = d.join("tiny");
    let o = opts(&out, &refs);
    let e = err_of(run_shard(&s, None, &o, 3, 3));
    assert!(e.contains("K must be below N"), "{e}");
    assert!(
        !shards_dir(&out).exists(),
        "K >= N created the shards folder"
    );
    shards(&s, &o, 2);
    merge(&out, &mopts(&refs)).unwrap();
    let good = contents(&out);
    let unit_of = |k: u32| {
        let mut v: Vec<PathBuf> = std::fs::read_dir(shards_dir(&out).join(k.to_string()))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "unit"))
            .collect();
        v.sort();
        v.pop().unwrap()
    };

    // a truncated unit file, then one flipped byte: the checksum
    let f = unit_of(1);
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() - 100]).unwrap();
    let e = err_of(merge(&out, &mopts(&refs)));
    assert!(
        e.contains("corrupt shard file") && e.contains("truncated"),
        "{e}"
    );
    let mut flipped = bytes.clone();
    let at = bytes.len() - 50;
    flipped[at] ^= 0x10;
    std::fs::write(&f, &flipped).unwrap();
    let e = err_of(merge(&out, &mopts(&refs)));
    assert!(e.contains("corrupt shard file: checksum"), "{e}");
    std::fs::write(&f, &bytes).unwrap();
    assert!(contents(&out) == good, "a refused merge changed the store");

    // a half-written temporary file left by a killed task is ignored
    std::fs::write(
        shards_dir(&out)
            .join("1")
            .join(".run-e00-pt-r00000.unit.77.0.tmp.unit"),
        &bytes[..10],
    )
    .unwrap();

    // a unit claimed by two shards
    let u = unit_of(0);
    let copy = shards_dir(&out).join("1").join(u.file_name().unwrap());
    std::fs::copy(&u, &copy).unwrap();
    let e = err_of(merge(&out, &mopts(&refs)));
    assert!(e.contains("two shards claim the same unit"), "{e}");
    std::fs::remove_file(&copy).unwrap();
    merge(&out, &mopts(&refs)).unwrap();
    assert!(
        contents(&out) == good,
        "merging the same shards again changed the store"
    );

    // a shard of another N
    run_shard(&s, None, &o, 2, 3).unwrap();
    let e = err_of(merge(&out, &mopts(&refs)));
    assert!(e.contains("different N"), "{e}");
    std::fs::remove_dir_all(shards_dir(&out).join("2")).unwrap();

    // a shard of another spec (another seed)
    let o1 = opts(&out, &refs);
    run_shard(&spec(10), None, &o1, 1, 2).unwrap();
    let e = err_of(merge(&out, &mopts(&refs)));
    assert!(e.contains("different specs"), "{e}");
    assert!(contents(&out) == good, "a refused merge changed the store");
}

/// `mislab slurm`: the scripts, `--shards 0`, and `--submit` without
/// sbatch (the message says Slurm is needed and the scripts are written).
#[test]
fn slurm_scripts_and_their_refusals() {
    let d = tmp("cli");
    let spec_path = d.join("tiny.json");
    std::fs::write(&spec_path, serde_json::to_string(&spec(9)).unwrap()).unwrap();
    let empty = d.join("empty-path");
    std::fs::create_dir_all(&empty).unwrap();
    let mislab = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_mislab"))
            .args(args)
            .current_dir(&d)
            .env("PATH", &empty)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let spec_arg = spec_path.to_str().unwrap();
    let (ok, err) = mislab(&["slurm", spec_arg, "--shards", "0"]);
    assert!(!ok && err.contains("--shards must be at least 1"), "{err}");
    assert!(!d.join("results").exists(), "--shards 0 wrote something");
    let (ok, err) = mislab(&["run", spec_arg, "--shard", "2/2"]);
    assert!(!ok && err.contains("K must be below N"), "{err}");
    let (ok, err) = mislab(&[
        "slurm",
        spec_arg,
        "--shards",
        "2",
        "--partition",
        "short",
        "--time",
        "0:10:00",
        "--cpus-per-task",
        "2",
        "--submit",
    ]);
    assert!(!ok, "--submit without sbatch succeeded");
    assert!(
        err.contains("sbatch not found")
            && err.contains("Slurm is needed for --submit")
            && err.contains("the scripts were written anyway"),
        "{err}"
    );
    let array = std::fs::read_to_string(d.join("results/tiny.slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-1\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --time=0:10:00\n",
        "--shard \"$SLURM_ARRAY_TASK_ID/2\" --threads \"${SLURM_CPUS_PER_TASK:-1}\" --resume",
        &format!("'{}'", spec_path.display()),
    ] {
        assert!(
            array.contains(line),
            "array.sbatch lacks {line:?}:\n{array}"
        );
    }
    let merge = std::fs::read_to_string(d.join("results/tiny.slurm/merge.sbatch")).unwrap();
    assert!(
        merge.contains(" merge '") && merge.contains("results/tiny'"),
        "{merge}"
    );
}

//! The results store across interruptions (issue 13, "Also found"):
//! checkpoints validated before `--resume` uses them, Ctrl-C stopping
//! after the run in progress with a resumable checkpoint, temporary files
//! never installed, the two-rename install recovered by the next run, and
//! estimator parameters whose names cannot be file names refused up
//! front. Each test fails on the code before these fixes (noted per test).

use crate::common::store::{fresh_dir, quiet_run as opts};
use std::path::{Path, PathBuf};
use std::process::Command;

use mislab::experiment::outdir::{is_temp_name, OutDir};
use mislab::experiment::unit_file::checksum;
use mislab::experiment::{run, Results, Spec};

fn tmp(name: &str) -> PathBuf {
    fresh_dir("resume", name)
}

const SPEC: &str = r#"{"name":"t","scene":"furnace","resolution":[8,6],"max_vertices":3,
    "estimators":["pt","balance"],"pyramid":true,"spp":2,"runs":4,
    "reference":{"estimator":"balance","spp":4,"batches":2},"seed":3}"#;

fn spec() -> Spec {
    Spec::parse(SPEC, "s.json").unwrap()
}

/// Stops a run after `n` runs, leaving `<out>.partial` with checkpoints.
fn interrupted(root: &Path, out: &Path, n: u32) {
    let mut o = opts(root, out);
    o.stop_after_runs = Some(n);
    let e = format!("{:#}", run(&spec(), None, &o).unwrap_err());
    assert!(e.contains("stopped after"), "{e}");
}

fn resume(root: &Path, out: &Path) -> anyhow::Result<PathBuf> {
    let mut o = opts(root, out);
    o.resume = true;
    run(&spec(), None, &o)
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(d: &Path, base: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, base, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_path_buf());
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

/// The EXRs of two stores are byte-identical.
fn assert_same_images(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let exrs: Vec<&PathBuf> = fa
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    assert!(exrs.len() > 5, "{fa:?}");
    for p in exrs {
        assert!(fb.contains(p), "{} missing in {}", p.display(), b.display());
        assert!(
            std::fs::read(a.join(p)).unwrap() == std::fs::read(b.join(p)).unwrap(),
            "{} differs",
            p.display()
        );
    }
}

/// The checkpoint of the first estimator in `<out>.partial/state/`.
fn first_checkpoint(out: &Path) -> PathBuf {
    let state = PathBuf::from(format!("{}.partial/state", out.display()));
    let mut v: Vec<PathBuf> = std::fs::read_dir(&state)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v.remove(0)
}

/// Before: a header with `level_mse` or `level_times` shortened made
/// `--resume` panic (index out of bounds); negative M2, an empty `times`
/// and `runs_done` 1000000 were accepted. Now each is refused with the
/// reason, the file and a hint to delete it; the untouched checkpoint
/// still resumes.
#[test]
fn corrupt_checkpoints_are_refused_with_the_reason() {
    let d = tmp("ckpt");
    let out = d.join("r");
    interrupted(&d, &out, 2);
    let ckpt = first_checkpoint(&out);
    let name = ckpt.file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with("e00-") && name.len() < 30, "{name}");
    let good = std::fs::read(&ckpt).unwrap();
    let nl = good.iter().position(|&b| b == b'\n').unwrap();
    let header: serde_json::Value = serde_json::from_slice(&good[..nl]).unwrap();
    let with_header = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut h = header.clone();
        f(&mut h);
        let mut b = serde_json::to_vec(&h).unwrap();
        b.extend_from_slice(&good[nl..]);
        b
    };
    // the first M2 value negative, with the checksum made to match
    let mut neg = good.clone();
    let m2_at = nl + 1 + 8 * 8 * 6 * 3;
    neg[m2_at..m2_at + 8].copy_from_slice(&(-1.0f64).to_le_bytes());
    let mut h = header.clone();
    h["checksum"] = format!("{:016x}", checksum(&neg[nl + 1..])).into();
    let mut neg_fixed = serde_json::to_vec(&h).unwrap();
    neg_fixed.extend_from_slice(&neg[nl..]);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "level_mse shortened",
            with_header(&|h| {
                h["level_mse"].as_array_mut().unwrap().pop();
            }),
            "level_mse has",
        ),
        (
            "level_times shortened",
            with_header(&|h| {
                h["level_times"].as_array_mut().unwrap().truncate(1);
            }),
            "level_times has",
        ),
        (
            "empty times",
            with_header(&|h| h["times"] = serde_json::json!([])),
            "times has 0 entries",
        ),
        (
            "runs_done 1000000",
            with_header(&|h| h["runs_done"] = 1_000_000.into()),
            "runs_done 1000000",
        ),
        ("negative M2, checksum fixed", neg_fixed, "M2 -1"),
        ("negative M2", neg, "checksum"),
        ("truncated", good[..good.len() - 100].to_vec(), "checksum"),
        ("garbage", b"garbage".to_vec(), "no header line"),
    ];
    for (what, bytes, reason) in cases {
        std::fs::write(&ckpt, &bytes).unwrap();
        let e = format!("{:#}", resume(&d, &out).unwrap_err());
        assert!(
            e.contains(reason)
                && e.contains(&name)
                && e.contains("corrupt")
                && e.contains("delete it"),
            "{what}: {e}"
        );
    }
    std::fs::write(&ckpt, &good).unwrap();
    resume(&d, &out).unwrap();
    run(&spec(), None, &opts(&d, &d.join("straight"))).unwrap();
    assert_same_images(&out, &d.join("straight"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: a write cut short left `.variance.exr.PID.N.tmp.exr` files in
/// `<out>.partial/`, and `--resume` installed them into the store. Now a
/// run removes them when it starts and before the install.
#[test]
fn temporary_files_are_never_installed() {
    let d = tmp("temp");
    let out = d.join("r");
    interrupted(&d, &out, 1);
    let partial = PathBuf::from(format!("{}.partial", out.display()));
    let planted = [
        partial.join(".variance.exr.12345.0.tmp.exr"),
        partial.join("estimators/pt/.run0.exr.4a7b9c.tmp.exr"),
        partial.join("reference/.mean.exr.99.1.tmp.exr"),
    ];
    for p in &planted {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"").unwrap();
    }
    resume(&d, &out).unwrap();
    let temps: Vec<PathBuf> = files(&out)
        .into_iter()
        .filter(|p| is_temp_name(&p.file_name().unwrap().to_string_lossy()))
        .collect();
    assert!(temps.is_empty(), "{temps:?}");
    assert!(Results::load(&out).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: a crash between the install's two renames (`<out>` moved to
/// `<out>.old.<pid>`, `<out>.partial` not yet renamed) left no `<out>`,
/// and the next run refused the unmarked `.partial`. Now the next run
/// installs the finished `.partial`, or moves the previous store back,
/// and removes leftover `.old.*` stores.
#[test]
fn an_interrupted_install_is_recovered_by_the_next_run() {
    let d = tmp("install");
    let out = d.join("r");
    let old = |pid: u32| PathBuf::from(format!("{}.old.{pid}", out.display()));
    let partial = PathBuf::from(format!("{}.partial", out.display()));
    run(&spec(), None, &opts(&d, &out)).unwrap();
    run(&spec(), None, &opts(&d, &d.join("second"))).unwrap();
    // crash after the first rename: the finished store is installed
    std::fs::rename(&out, old(999_991)).unwrap();
    std::fs::rename(d.join("second"), &partial).unwrap();
    drop(OutDir::open(&out, false).unwrap());
    assert!(Results::load(&out).is_ok() && !partial.exists() && !old(999_991).exists());
    // crash with no finished .partial: the previous store comes back
    std::fs::rename(&out, old(999_992)).unwrap();
    drop(OutDir::open(&out, false).unwrap());
    assert!(Results::load(&out).is_ok() && !old(999_992).exists());
    // crash before the previous store was removed: removed by the next run
    run(&spec(), None, &opts(&d, &d.join("third"))).unwrap();
    std::fs::rename(d.join("third"), old(999_993)).unwrap();
    let mut o = opts(&d, &out);
    o.resume = true;
    run(&spec(), None, &o).unwrap();
    assert!(Results::load(&out).is_ok() && !old(999_993).exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Before: `power:1e308` was accepted and failed after the first run (its
/// checkpoint's file name, the parameter written out, was too long).
/// Now parameters are checked when the spec is read, and checkpoint
/// files are named by a hash (`e<k>-<hash>.ckpt`, checked above).
#[test]
fn estimator_parameters_are_validated_up_front() {
    for (name, want) in [
        ("power:1e308", "beta must be a number in (0, 100]"),
        ("cutoff:1e-300", "longer than 40 characters"),
        ("power:NaN", "beta must be"),
    ] {
        let text = SPEC.replace(r#""pt","balance""#, &format!(r#""{name}""#));
        let e = format!("{:#}", Spec::parse(&text, "s.json").unwrap_err());
        assert!(e.contains(want) && e.contains(name), "{name}: {e}");
    }
}

/// Before: Ctrl-C killed `mislab run` (status 130 by the signal, no
/// message); now it stops after the run in progress, with the checkpoint
/// written and the command that continues it, status 130, and `--resume`
/// finishes bit-identical to an uninterrupted run.
#[test]
fn ctrl_c_stops_after_the_current_run_and_resumes_bit_identically() {
    let d = tmp("sigint");
    let spec_path = d.join("s.json");
    let long = r#"{"name":"t","scene":"furnace","resolution":[8,8],"max_vertices":3,
        "estimators":["pt"],"spp":1,"runs":150,
        "reference":{"estimator":"balance","spp":2,"batches":2},"seed":5}"#;
    std::fs::write(&spec_path, long).unwrap();
    let bin = env!("CARGO_BIN_EXE_mislab");
    let out = d.join("r");
    let cmd = |out: &Path, resume: bool| {
        let mut c = Command::new(bin);
        c.arg("run").arg(&spec_path).arg("--out").arg(out);
        c.args(["--quiet", "--no-plots", "--threads", "1"]);
        if resume {
            c.arg("--resume");
        }
        c.env("MISLAB_CACHE", d.join("refs"));
        c
    };
    let child = cmd(&out, false)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let state = PathBuf::from(format!("{}.partial/state", out.display()));
    let t0 = std::time::Instant::now();
    while std::fs::read_dir(&state).map_or(true, |mut r| r.next().is_none()) {
        assert!(t0.elapsed().as_secs() < 60, "no checkpoint after 60 s");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    // SAFETY: a plain kill(2) of our own child.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted after")
            && stderr.contains(&format!(
                "continue with: mislab run {} --out {} --resume",
                spec_path.display(),
                out.display()
            )),
        "{stderr}"
    );
    assert!(!out.exists() && state.is_dir());
    let resumed = cmd(&out, true).output().unwrap();
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let straight = cmd(&d.join("straight"), false).output().unwrap();
    assert!(straight.status.success());
    assert_same_images(&out, &d.join("straight"));
    let _ = std::fs::remove_dir_all(&d);
}

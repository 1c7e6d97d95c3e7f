//! The results store never loses or mixes data (issue 13, items 1–4):
//! one run per output folder (a lock), nothing replaced or deleted that
//! mislab did not write, undefined statistics stored and shown as "n/a"
//! instead of failing at the end, and output paths normalised and
//! validated before any rendering. Each test fails on the code before
//! these fixes (noted per test).

use crate::common::store::{fresh_dir, quiet_run as opts};
use std::path::{Path, PathBuf};
use std::process::Command;

use mislab::experiment::outdir::OutDir;
use mislab::experiment::{run, Results, Spec};

fn tmp(name: &str) -> PathBuf {
    fresh_dir("safety", name)
}

fn spec(name: &str, extra: &str) -> Spec {
    Spec::parse(
        &format!(
            r#"{{"name":"{name}","scene":"furnace","resolution":[8,6],"max_vertices":3,
               "estimators":["pt"],"spp":2,"runs":2,
               "reference":{{"estimator":"balance","spp":4,"batches":2}},"seed":1{extra}}}"#
        ),
        "s.json",
    )
    .unwrap()
}

fn err(r: anyhow::Result<PathBuf>) -> String {
    format!("{:#}", r.expect_err("must fail"))
}

/// Item 1. Before: a second run on the same --out cleared the first
/// one's `.partial` or interleaved with it. Now it is refused at once,
/// naming the holder; once the holder is gone the folder is free.
#[test]
fn a_second_run_on_the_same_folder_is_refused() {
    let d = tmp("lock");
    let out = d.join("r");
    let held = OutDir::open(&out, false).unwrap();
    let e = err(run(&spec("t", ""), None, &opts(&d, &out)));
    assert!(
        e.contains("in use by another mislab run")
            && e.contains(&format!("process {}", std::process::id())),
        "{e}"
    );
    assert!(!out.exists(), "the refused run wrote nothing");
    drop(held);
    run(&spec("t", ""), None, &opts(&d, &out)).unwrap();
    assert!(Results::load(&out).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 2. Before: `--out V` deleted V's unrelated files, a sibling
/// `data.old` was deleted, and plotting overwrote a foreign index.html.
#[test]
fn nothing_is_deleted_that_mislab_did_not_write() {
    let d = tmp("foreign");
    let v = d.join("V");
    std::fs::create_dir_all(v.join("sub")).unwrap();
    std::fs::write(v.join("precious.txt"), "x").unwrap();
    let e = err(run(&spec("t", ""), None, &opts(&d, &v)));
    assert!(
        e.contains("not a mislab results folder") && e.contains("--force"),
        "{e}"
    );
    assert!(v.join("precious.txt").is_file() && v.join("sub").is_dir());
    // --force replaces it
    let mut o = opts(&d, &v);
    o.force = true;
    run(&spec("t", ""), None, &o).unwrap();
    assert!(Results::load(&v).is_ok() && !v.join("precious.txt").exists());

    // a sibling named like the old fixed temporary name survives
    let data = d.join("data");
    std::fs::create_dir_all(d.join("data.old")).unwrap();
    std::fs::write(d.join("data.old/backup.txt"), "b").unwrap();
    run(&spec("t", ""), None, &opts(&d, &data)).unwrap();
    run(&spec("t", ""), None, &opts(&d, &data)).unwrap();
    assert!(d.join("data.old/backup.txt").is_file());
    let leftovers: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("data.old.") || n.ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // a .partial that is not mislab's is not cleared
    let w = d.join("w");
    std::fs::create_dir_all(d.join("w.partial")).unwrap();
    std::fs::write(d.join("w.partial/mine.txt"), "m").unwrap();
    let e = err(run(&spec("t", ""), None, &opts(&d, &w)));
    assert!(
        e.contains("w.partial") && e.contains("not made by mislab"),
        "{e}"
    );
    assert!(d.join("w.partial/mine.txt").is_file());

    // plotting writes the parent's index.html only when it is mislab's
    let web = d.join("web");
    std::fs::create_dir_all(&web).unwrap();
    std::fs::write(web.join("index.html"), "<html>my site</html>").unwrap();
    let exp = web.join("exp1");
    run(&spec("t", ""), None, &opts(&d, &exp)).unwrap();
    mislab::plot::plot_all(&exp).unwrap();
    assert_eq!(
        std::fs::read_to_string(web.join("index.html")).unwrap(),
        "<html>my site</html>"
    );
    mislab::plot::plot_all(&v).unwrap();
    let index = std::fs::read_to_string(d.join("index.html")).unwrap();
    assert!(index.contains("mislab experiments"), "{index}");
    mislab::plot::plot_all(&data).unwrap(); // mislab's own index is rewritten
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 3. Before: an estimator with zero error had efficiency 1/0,
/// written as null, and the run failed at the end reading its own
/// summary ("invalid type: null, expected f64") after moving the previous
/// good result away. Now it is stored, read back as undefined and shown
/// as "n/a"; the charts are drawn.
#[test]
fn undefined_statistics_are_stored_and_shown_as_na() {
    let d = tmp("zero");
    let out = d.join("x");
    run(&spec("x", ""), None, &opts(&d, &out)).unwrap();
    // C[1,-1] (the light walk hitting the lens) through a pinhole renders nothing: estimator and reference
    // agree exactly, MSE = 0
    let zero = Spec::parse(
        r#"{"name":"x","scene":"furnace","resolution":[8,6],"max_vertices":3,
           "estimators":["C[1,-1]"],"spp":2,"runs":2,
           "reference":{"estimator":"C[1,-1]","spp":4,"batches":2}}"#,
        "zero.json",
    )
    .unwrap();
    run(&zero, None, &opts(&d, &out)).unwrap();
    let r = Results::load(&out).unwrap();
    let e = &r.summary.estimators[0];
    assert_eq!(e.mse, 0.0);
    assert!(!e.efficiency.is_finite(), "{}", e.efficiency);
    mislab::plot::plot_all(&out).unwrap();
    let show = Command::new(env!("CARGO_BIN_EXE_mislab"))
        .arg("show")
        .arg(&out)
        .output()
        .unwrap();
    assert!(show.status.success());
    let text = String::from_utf8_lossy(&show.stdout);
    assert!(text.contains("n/a"), "{text}");
    // a closed pipe (`mislab show X | head -1`) ends it quietly, no panic:
    // the default SIGPIPE action (as in other Unix tools, status 141 in a shell)
    let mut child = Command::new(env!("CARGO_BIN_EXE_mislab"))
        .arg("show")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(
        {
            use std::os::unix::process::ExitStatusExt;
            (done.status.success() || done.status.signal() == Some(13))
                && !stderr.contains("panicked")
        },
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 4. Before: `--out out/slash/` rendered everything and then
/// failed to move `out/slash/` aside, leaving `out/slash/.partial`; spec
/// names "." and ".." passed validation. Now the path is normalised, and
/// a path that names no folder is refused before rendering.
#[test]
fn output_paths_are_normalised_and_checked_before_rendering() {
    let d = tmp("paths");
    let slash = PathBuf::from(format!("{}/slash/", d.display()));
    let got = run(&spec("t", ""), None, &opts(&d, &slash)).unwrap();
    assert_eq!(got, d.join("slash"));
    assert!(Results::load(&d.join("slash")).is_ok());
    assert!(!d.join("slash/.partial").exists() && !d.join("slash.partial").exists());
    // --resume through the same trailing slash
    let mut o = opts(&d, &slash);
    o.resume = true;
    run(&spec("t", ""), None, &o).unwrap();
    for bad in [".", "..", "/"] {
        let e = err(run(&spec("t", ""), None, &opts(&d, Path::new(bad))));
        assert!(e.contains("does not name a folder"), "{bad}: {e}");
    }
    for name in [".", ".."] {
        let text = format!(r#"{{"name":"{name}","scene":"furnace","estimators":["pt"],"spp":2}}"#);
        let e = format!("{:#}", Spec::parse(&text, "s.json").unwrap_err());
        assert!(e.contains("'name'"), "{name}: {e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Item 5. Before: a pbrt `maxdepth [10000]` with a spec that does not
/// set `max_vertices` bypassed the 2..=64 cap and the accumulators of a
/// huge pyramid aborted the process; a huge resolution did too; an EXR
/// header declaring 60000×60000 aborted every reader. Now the scene's
/// own value goes through the same validation, the accumulators are
/// checked against 80 % of the machine's memory before allocation, and
/// an EXR's declared size is checked before its pixels are allocated.
#[test]
fn settings_of_every_source_and_memory_are_limited_before_allocation() {
    let d = tmp("limits");
    let scene = d.join("deep.pbrt");
    std::fs::write(
        &scene,
        "Integrator \"path\" \"integer maxdepth\" [ 10000 ]\n\
         Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
         Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n\
         AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ]\n\
         Shape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\n\
         AttributeEnd\n",
    )
    .unwrap();
    let deep = Spec::parse(
        &format!(
            r#"{{"name":"deep","scene":"{}","estimators":["balance"],"pyramid":true,"spp":1,"runs":2,
               "reference":{{"spp":2,"batches":2}}}}"#,
            scene.display()
        ),
        "deep.json",
    )
    .unwrap();
    let e = err(run(&deep, None, &opts(&d, &d.join("deep"))));
    assert!(
        e.contains("its max_vertices 1000") && e.contains("2..=64"),
        "{e}"
    );

    if mislab::experiment::run::default_memory_limit_mib().is_some() {
        let huge = Spec::parse(
            r#"{"name":"huge","scene":"furnace","resolution":[8192,8192],"max_vertices":64,
               "pyramid":true,"estimators":["balance"],"spp":1,"runs":2}"#,
            "huge.json",
        )
        .unwrap();
        let e = err(run(&huge, None, &opts(&d, &d.join("huge"))));
        assert!(e.contains("80 % of this machine's memory"), "{e}");
    }

    // an EXR whose header declares 60000 x 60000 pixels
    let small = d.join("small.exr");
    mislab::image::write_exr(&small, &mislab::image::Image::new(2, 2)).unwrap();
    let mut bytes = std::fs::read(&small).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("a dataWindow attribute")
        + key.len()
        + 4;
    for k in [2, 3] {
        bytes[at + 4 * k..at + 4 * k + 4].copy_from_slice(&59_999i32.to_le_bytes());
    }
    let big = d.join("big.exr");
    std::fs::write(&big, &bytes).unwrap();
    let e = format!("{:#}", mislab::image::read_exr(&big).unwrap_err());
    assert!(e.contains("big.exr"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

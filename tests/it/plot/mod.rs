//! Charts and report from a small synthetic results store (no rendering):
//! every file is produced, PNG headers and chunk CRCs are valid with the
//! expected sizes, SVGs are well-formed, the reports reference only files
//! that exist, and corrupt or missing inputs give errors naming the file.
//! The checkers (tag balance, link existence, PNG structure) each have a
//! negative control that they must reject.
//!
//! `MISLAB_PLOT_OUT=<dir> cargo test --release --test plot -- --ignored`
//! leaves a synthetic store with its plots in `<dir>/results/synthetic`
//! (used by tests/screenshot.sh).

use std::fs;
use std::path::{Path, PathBuf};

mod checkers;
mod store;

use checkers::{links_exist, png_size, well_formed};
use store::{synthetic, ESTIMATORS, H, W};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-plot-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn names(files: &[PathBuf], dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = files
        .iter()
        .map(|f| f.strip_prefix(dir).unwrap().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn checkers_reject_broken_inputs() {
    // Negative controls of the machinery below.
    assert!(
        well_formed("<svg width=\"10\" height=\"5\"><g><rect/></g></svg>").unwrap()
            == Some((10, 5))
    );
    assert!(well_formed("<svg><g></svg>").is_err());
    assert!(well_formed("<svg></svg><svg></svg>").is_err());
    assert!(well_formed("<svg><g>").is_err());
    let d = scratch("links");
    fs::write(d.join("a.png"), b"x").unwrap();
    assert!(links_exist("<img src=\"a.png\"> ![x](a.png)", &d).is_ok());
    assert!(links_exist("<img src=\"b.png\">", &d).is_err());
    assert!(links_exist("![x](plots/missing.png)", &d).is_err());
    assert!(png_size(b"\x89PNG\r\n\x1a\n").is_err());
    assert!(png_size(b"GIF89a").is_err());
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn plots_every_file_from_a_synthetic_store() {
    let root = scratch("all").join("results");
    let dir = root.join("synthetic");
    fs::create_dir_all(&dir).unwrap();
    let s = synthetic(&dir, true);
    let files = mislab::plot::plot_all(&dir).unwrap();
    let mut expected: Vec<String> = [
        "convergence.png",
        "convergence.svg",
        "efficiency.png",
        "efficiency.svg",
        "reference.png",
        "estimators-mean.png",
        "errors-relmse.png",
        "errors-zbias.png",
        "pyramid-unweighted.png",
        "pyramid-weighted.png",
        "pyramid-weights.png",
        "pyramid-relvar.png",
        "variance-by-length.png",
        "variance-by-length.svg",
        "zscore-hist.png",
        "zscore-hist.svg",
        "zscore-qq.png",
        "zscore-qq.svg",
    ]
    .iter()
    .map(|n| format!("synthetic/plots/{n}"))
    .chain([
        "synthetic/report.html".into(),
        "synthetic/report.md".into(),
        "index.html".into(),
    ])
    .collect();
    expected.sort();
    assert_eq!(names(&files, &root), expected);

    // PNGs: valid chunk structure; sizes as the layout defines them.
    let mut sizes = std::collections::BTreeMap::new();
    for f in files.iter().filter(|f| f.extension().unwrap() == "png") {
        let size =
            png_size(&fs::read(f).unwrap()).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        sizes.insert(f.file_stem().unwrap().to_string_lossy().into_owned(), size);
    }
    eprintln!("PNG sizes: {sizes:?}");
    assert_eq!(sizes["reference"], (W, H));
    assert_eq!(sizes["convergence"], (1400, 1110));
    assert_eq!(sizes["efficiency"], (1400, 250 + 56 * 3));
    assert_eq!(sizes["variance-by-length"], (1300, 800));
    assert_eq!(sizes["zscore-hist"], (3 * 460 + 40, 60 + 380));
    assert_eq!(sizes["zscore-qq"], (1000, 900));
    // Estimator sheets: 24×16 thumbnails scaled ×10 (to ≤ 256 px wide),
    // cells 258 × (160 + 18 gap + label lines of 21 + 4) px, margins 20,
    // title 78, legend 34, note 34; means: 4 cells in one row (3 label
    // lines); error maps: 3 cells + bar 190 (2 label lines, legend).
    assert_eq!(
        sizes["estimators-mean"],
        (40 + 4 * 258, 78 + (160 + 18 + 3 * 21 + 4) + 34 + 20)
    );
    assert_eq!(
        sizes["errors-relmse"],
        (40 + 3 * 258 + 190, 78 + 320 + 34 + 34 + 20)
    );
    // Pyramid: ×7 thumbnails (168×112), cells 186 × 176, 3 rows,
    // 4 column slots (n = 4 has s = 0..3; no lens hits), row labels 150.
    for p in ["pyramid-unweighted", "pyramid-weighted"] {
        assert_eq!(
            sizes[p],
            (40 + 150 + 4 * 186, 78 + 3 * 176 + 34 + 20),
            "{p}"
        );
    }
    for p in ["pyramid-weights", "pyramid-relvar"] {
        assert_eq!(
            sizes[p],
            (40 + 150 + 4 * 186 + 190, 78 + 3 * 176 + 34 + 34 + 20),
            "{p}"
        );
    }
    // SVGs: well-formed, same size as their PNG, text as <text>.
    for f in files.iter().filter(|f| f.extension().unwrap() == "svg") {
        let text = fs::read_to_string(f).unwrap();
        let size = well_formed(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let stem = f.file_stem().unwrap().to_string_lossy().into_owned();
        assert_eq!(size, Some(sizes[&stem]), "{}", f.display());
        assert!(text.contains("<text"), "{}", f.display());
    }
    // The legend names estimators as in the spec.
    let conv = fs::read_to_string(dir.join("plots/convergence.svg")).unwrap();
    for (name, _) in ESTIMATORS {
        assert!(conv.contains(name), "{name} not in the convergence legend");
    }
    // Reports: well-formed HTML, links only to existing files, every chart shown.
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    let targets = links_exist(&html, &dir).unwrap();
    for f in files
        .iter()
        .filter(|f| f.starts_with(dir.join("plots")) && f.extension().unwrap() == "png")
    {
        let rel = f.strip_prefix(&dir).unwrap().to_string_lossy().into_owned();
        assert!(targets.contains(&rel), "report.html does not show {rel}");
    }
    // Self-contained: inline scripts only, nothing from the network.
    assert!(!html.contains("<script src"));
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(html.contains("id=\"viewer-data\""));
    // The check section: a verdict per estimator, the left-out counts.
    assert!(
        html.contains("<span class=\"fail\">FAIL</span>"),
        "overall verdict"
    );
    assert!(
        html.contains("<td class=\"fail\">FAIL</td>"),
        "pt's verdict"
    );
    assert!(
        html.contains("<td class=\"pass\">PASS</td>"),
        "balance's verdict"
    );
    assert!(html.contains("30 of 72"), "pt's left-out blocks");
    for (name, _) in ESTIMATORS {
        assert!(html.contains(&format!("<td>{name}</td>")), "{name} row");
    }
    let md = fs::read_to_string(dir.join("report.md")).unwrap();
    links_exist(&md, &dir).unwrap();
    assert!(md.contains("| power:2 |"));
    let index = fs::read_to_string(root.join("index.html")).unwrap();
    assert_eq!(
        links_exist(&index, &root).unwrap(),
        vec!["synthetic/report.html".to_string()]
    );
    assert!(index.contains(&s.scene));

    // Again without check.json and pyramid: their charts are removed.
    fs::remove_file(dir.join("check.json")).unwrap();
    let mut s2 = s.clone();
    s2.pyramid = None;
    fs::write(
        dir.join("summary.json"),
        serde_json::to_string(&s2).unwrap(),
    )
    .unwrap();
    let files = mislab::plot::plot_all(&dir).unwrap();
    assert_eq!(files.len(), expected.len() - 10);
    assert!(!dir.join("plots/zscore-qq.png").exists());
    assert!(!dir.join("plots/pyramid-weights.png").exists());
    links_exist(&fs::read_to_string(dir.join("report.html")).unwrap(), &dir).unwrap();
    let _ = fs::remove_dir_all(root.parent().unwrap());
}

#[test]
fn missing_or_corrupt_inputs_name_the_file() {
    let root = scratch("bad").join("results");
    let dir = root.join("broken");
    fs::create_dir_all(&dir).unwrap();
    let err = |d: &Path| format!("{:#}", mislab::plot::plot_all(d).unwrap_err());
    let e = err(&dir);
    assert!(e.contains("summary.json"), "{e}");
    synthetic(&dir, true);
    let good = fs::read_to_string(dir.join("summary.json")).unwrap();
    fs::write(dir.join("summary.json"), &good[..good.len() / 2]).unwrap();
    let e = err(&dir);
    assert!(e.contains("summary.json") && e.contains("corrupt"), "{e}");
    fs::write(dir.join("summary.json"), &good).unwrap();
    fs::write(dir.join("check.json"), "{\"z_scores\": [1, 2").unwrap();
    let e = err(&dir);
    assert!(e.contains("check.json"), "{e}");
    fs::remove_file(dir.join("check.json")).unwrap();
    fs::remove_file(dir.join("estimators/power-2/relmse.exr")).unwrap();
    let e = err(&dir);
    assert!(e.contains("estimators/power-2/relmse.exr"), "{e}");
    fs::write(dir.join("estimators/power-2/relmse.exr"), b"not an exr").unwrap();
    let e = err(&dir);
    assert!(e.contains("relmse.exr"), "{e}");
    synthetic(&dir, false);
    fs::remove_file(dir.join("pyramid/C[0,1]/weight.exr")).unwrap();
    let e = err(&dir);
    assert!(e.contains("pyramid/C[0,1]/weight.exr"), "{e}");
    // A corrupt sibling is listed in the index, not fatal.
    synthetic(&dir, false);
    let other = root.join("other");
    fs::create_dir_all(&other).unwrap();
    fs::write(other.join("summary.json"), "{").unwrap();
    mislab::plot::plot_all(&dir).unwrap();
    let index = fs::read_to_string(root.join("index.html")).unwrap();
    assert!(
        index.contains("other") && index.contains("corrupt summary"),
        "{index}"
    );
    let _ = fs::remove_dir_all(root.parent().unwrap());
}

/// Writes a synthetic store with plots under `$MISLAB_PLOT_OUT/results/
/// synthetic` and keeps it (for tests/screenshot.sh).
#[test]
#[ignore]
fn synthetic_store_for_screenshot() {
    let out = PathBuf::from(std::env::var("MISLAB_PLOT_OUT").expect("set MISLAB_PLOT_OUT"));
    let dir = out.join("results/synthetic");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    synthetic(&dir, true);
    let files = mislab::plot::plot_all(&dir).unwrap();
    eprintln!("wrote {} files under {}", files.len(), dir.display());
}

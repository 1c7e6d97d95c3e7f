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

use mislab::experiment::results::{
    ConvergencePoint, EstimatorSummary, PyramidSummary, ReferenceInfo, StrategySummary, Summary,
    Timing,
};
use mislab::image::{write_exr, Image};
use mislab::rng::Sampler;

const W: u32 = 24;
const H: u32 = 16;
const RUNS: u32 = 8;
const MAX_N: i32 = 4;
const ESTIMATORS: [(&str, &str); 3] =
    [("balance", "balance"), ("power:2", "power-2"), ("pt", "pt")];

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-plot-{tag}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn field(f: impl Fn(f32, f32) -> [f32; 3]) -> Image {
    let mut img = Image::new(W, H);
    for y in 0..H {
        for x in 0..W {
            img.data[(y * W + x) as usize] = f(x as f32 / W as f32, y as f32 / H as f32);
        }
    }
    img
}

fn put(dir: &Path, rel: &str, img: &Image) {
    let p = dir.join(rel);
    fs::create_dir_all(p.parent().unwrap()).unwrap();
    write_exr(&p, img).unwrap();
}

/// The strategies C[i,j] of paths with n = 2..=MAX_N vertices, without the
/// lens hits C[n−1,−1] (a pinhole camera cannot be hit).
fn strategies() -> Vec<(i32, i32, i32)> {
    let mut v = Vec::new();
    for n in 2..=MAX_N {
        for i in -1..=n - 2 {
            v.push((i, n - 2 - i, n));
        }
    }
    v
}

/// Writes a complete synthetic store into `dir` (with check.json when
/// `check`); returns its summary.
fn synthetic(dir: &Path, check: bool) -> Summary {
    let reference = |x: f32, y: f32| {
        0.05 + 0.6 * x
            + if (x - 0.5).abs() < 0.1 && y < 0.2 {
                5.0
            } else {
                0.0
            }
    };
    put(
        dir,
        "reference/mean.exr",
        &field(|x, y| {
            [
                reference(x, y),
                0.8 * reference(x, y),
                0.5 * reference(x, y),
            ]
        }),
    );
    put(
        dir,
        "reference/variance.exr",
        &field(|x, _| [1e-5 * (1.0 + x); 3]),
    );
    let mut rng = Sampler::new(&[7]);
    let mut estimators = Vec::new();
    for (k, (name, slug)) in ESTIMATORS.iter().enumerate() {
        let noise = 10f32.powi(k as i32) * 1e-3; // per-run variance scale
        let mut bias_px = vec![0f32; (W * H) as usize];
        for b in bias_px.iter_mut() {
            *b = (rng.next_f32() - 0.5) * noise.sqrt() * 0.3;
        }
        let at = |x: f32, y: f32| ((y * H as f32) as u32 * W + (x * W as f32) as u32) as usize;
        let e = format!("estimators/{slug}");
        let mean = field(|x, y| {
            let r = reference(x, y) + bias_px[at(x, y)];
            [r, 0.8 * r, 0.5 * r]
        });
        put(dir, &format!("{e}/mean.exr"), &mean);
        put(
            dir,
            &format!("{e}/variance.exr"),
            &field(|x, _| [noise * (0.2 + x); 3]),
        );
        put(
            dir,
            &format!("{e}/mse.exr"),
            &field(|x, _| [noise * (0.2 + x) * 1.1; 3]),
        );
        put(
            dir,
            &format!("{e}/relmse.exr"),
            &field(|x, y| [noise * (0.2 + x) / (reference(x, y).powi(2) + 0.01); 3]),
        );
        put(
            dir,
            &format!("{e}/bias.exr"),
            &field(|x, y| [bias_px[at(x, y)]; 3]),
        );
        put(
            dir,
            &format!("{e}/max_sample.exr"),
            &field(|x, y| [5.0 * reference(x, y); 3]),
        );
        let rel = noise as f64 * 3.0;
        let time = 0.1 * (k as f64 + 1.0);
        estimators.push(EstimatorSummary {
            name: name.to_string(),
            slug: slug.to_string(),
            image_mean: [0.4, 0.32, 0.2],
            variance_mean: noise as f64,
            mse: noise as f64,
            rel_mse: rel,
            bias: 1e-4 * k as f64,
            bias_se: 2e-4,
            time: Timing {
                median_s: time,
                min_s: time * 0.9,
                max_s: time * 1.2,
                per_run_s: vec![time; RUNS as usize],
                shared_pass: false,
            },
            efficiency: 1.0 / (rel * time),
            efficiency_mse: 1.0 / (noise as f64 * time),
            relative_efficiency: 0.0,
            rays_per_run: 1e5,
            nonfinite: 0,
            max_sample_ratio: 5.0,
            notes: if k == 2 {
                vec!["synthetic note".into()]
            } else {
                vec![]
            },
            convergence: (0..4)
                .map(|l| ConvergencePoint {
                    spp: 1 << l,
                    time_s: time * (1 << l) as f64 / 8.0,
                    mse: noise as f64 * 8.0 / (1 << l) as f64,
                    rel_mse: rel * 8.0 / (1 << l) as f64,
                    runs_mse: (0..RUNS)
                        .map(|r| noise as f64 * 8.0 / (1 << l) as f64 * (0.8 + 0.05 * r as f64))
                        .collect(),
                    runs_rel_mse: (0..RUNS)
                        .map(|r| rel * 8.0 / (1 << l) as f64 * (0.8 + 0.05 * r as f64))
                        .collect(),
                    runs_time_s: (0..RUNS)
                        .map(|r| time * (1 << l) as f64 / 8.0 * (0.9 + 0.03 * r as f64))
                        .collect(),
                })
                .collect(),
            pilot: None,
            lengths: Vec::new(),
        });
    }
    let best = estimators.iter().map(|e| e.efficiency).fold(0.0, f64::max);
    for e in &mut estimators {
        e.relative_efficiency = e.efficiency / best;
    }
    let mut strat = Vec::new();
    for (i, j, n) in strategies() {
        let name = format!("C[{i},{j}]");
        let scale = 0.5f32.powi(n - 2);
        let count = n as f32; // strategies of this length (no lens hits)
                              // Weights of one row sum to 1: a tilt by s across the image.
        let weight = move |x: f32| {
            ((1.0 + (i + 1) as f32 * x) / (count + x * (0..n).sum::<i32>() as f32)).clamp(0.0, 1.0)
        };
        let p = format!("pyramid/{name}");
        let um = field(|x, y| [scale * reference(x, y); 3]);
        put(dir, &format!("{p}/unweighted/mean.exr"), &um);
        put(
            dir,
            &format!("{p}/unweighted/variance.exr"),
            &field(|x, _| [1e-3 * (1.0 + 10.0 * x * (i + 2) as f32); 3]),
        );
        put(
            dir,
            &format!("{p}/weighted/mean.exr"),
            &field(|x, y| [scale * reference(x, y) * weight(x); 3]),
        );
        put(
            dir,
            &format!("{p}/weighted/variance.exr"),
            &field(|x, _| [1e-4 * (1.0 + x); 3]),
        );
        put(
            dir,
            &format!("{p}/weight.exr"),
            &field(|x, _| [weight(x); 3]),
        );
        strat.push(StrategySummary {
            name,
            i,
            j,
            s: i + 1,
            t: j + 1,
            n,
            unweighted_mean: [scale as f64 * 0.4; 3],
            weighted_mean: [scale as f64 * 0.4 / count as f64; 3],
            unweighted_variance_mean: 1e-3 * (i + 2) as f64,
            weighted_variance_mean: 1e-4 * (i + 2) as f64,
        });
    }
    let summary = Summary {
        schema_version: mislab::experiment::results::SCHEMA_VERSION,
        mislab_version: "0.1.0".into(),
        transport_version: mislab::transport::TRANSPORT_VERSION.into(),
        experiment: dir.file_name().unwrap().to_string_lossy().into_owned(),
        scene: "cornell".into(),
        scene_id: "builtin:cornell".into(),
        scene_facts: mislab::scene::SceneFacts {
            has_delta: false,
            analytic: None,
            delta_lights: false,
        },
        width: W,
        height: H,
        max_vertices: MAX_N as u32,
        spp: 8,
        runs: RUNS,
        seed: 1,
        epsilon: 0.01,
        pinhole: true,
        reference: ReferenceInfo {
            estimator: "balance".into(),
            spp: 1024,
            batches: 16,
            key: "0123abcd".into(),
            source: "rendered".into(),
            mean: [0.4, 0.32, 0.2],
        },
        estimators,
        pyramid: Some(PyramidSummary {
            estimator: "balance".into(),
            strategies: strat,
            oracle: false,
            pass_per_run_s: vec![0.5; RUNS as usize],
            decomposition: Vec::new(),
        }),
        timings_note: "synthetic".into(),
        path_classes: Vec::new(),
        optimum: None,
    };
    fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    fs::write(dir.join("spec.json"), r#"{"name": "synthetic", "scene": "cornell", "estimators": ["balance", "power:2", "pt"], "spp": 8, "pyramid": true}"#).unwrap();
    if check {
        // Box–Muller normals; "pt" deliberately shifted by 0.5 and widened.
        let mut z = |shift: f64, sd: f64| -> Vec<f64> {
            (0..W * H)
                .map(|_| {
                    let (u, v) = (rng.next_f32().max(1e-7) as f64, rng.next_f32() as f64);
                    shift + sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
                })
                .collect()
        };
        let check = serde_json::json!({
            "experiment": "synthetic", "scene": "cornell", "groups": [], "tails": [], "notes": [], "z_layout": "blocks",
            "pass": false, "alpha": 0.01, "block": 4, "max_rel_se": 0.03,
            "rows": [
                {"subject": "balance", "test": "1 reference", "scope": "image", "status": "pass", "p_value": 0.5, "worst": "image, R", "statistic": 0.7, "units": 3},
                {"subject": "pt", "test": "1 reference", "scope": "4x4", "status": "fail", "p_value": 1e-5, "worst": "(2,2) 4x4, G", "statistic": 5.1, "units": 42}
            ],
            "left_out": [
                {"test": "1 reference", "scope": "4x4", "subject": "pt", "left_out": 30, "tested": 42},
                {"test": "1 reference", "scope": "4x4", "subject": "balance", "left_out": 3, "tested": 69}
            ],
            "guard_blocks": {"pt": [[0, 0, 4, 4], [4, 0, 4, 4]]},
            "z_scores": { "balance": z(0.0, 1.0), "power:2": z(0.0, 1.0)[..12].to_vec(), "pt": z(0.5, 1.5) }
        });
        fs::write(dir.join("check.json"), check.to_string()).unwrap();
    }
    summary
}

/// CRC-32 (ISO 3309, polynomial 0xEDB88320).
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Walks a PNG's chunks: signature, every CRC, IHDR first (8-bit RGB),
/// at least one IDAT, IEND last. Returns (width, height).
fn png_size(b: &[u8]) -> Result<(u32, u32), String> {
    if b.len() < 8 || &b[..8] != b"\x89PNG\r\n\x1a\n" {
        return Err("not a PNG signature".into());
    }
    let (mut at, mut kinds, mut size) = (8usize, Vec::new(), None);
    while at < b.len() {
        if at + 12 > b.len() {
            return Err("truncated chunk".into());
        }
        let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        if at + 12 + len > b.len() {
            return Err("truncated chunk body".into());
        }
        let body = &b[at + 4..at + 8 + len];
        let crc = u32::from_be_bytes(b[at + 8 + len..at + 12 + len].try_into().unwrap());
        if crc32(body) != crc {
            return Err(format!(
                "bad CRC in {:?}",
                String::from_utf8_lossy(&body[..4])
            ));
        }
        if &body[..4] == b"IHDR" {
            let d = &body[4..];
            if (d[8], d[9]) != (8, 2) {
                return Err("not 8-bit RGB".into());
            }
            size = Some((
                u32::from_be_bytes(d[0..4].try_into().unwrap()),
                u32::from_be_bytes(d[4..8].try_into().unwrap()),
            ));
        }
        kinds.push(String::from_utf8_lossy(&body[..4]).into_owned());
        at += 12 + len;
    }
    if kinds.first().map(String::as_str) != Some("IHDR")
        || kinds.last().map(String::as_str) != Some("IEND")
        || !kinds.iter().any(|k| k == "IDAT")
    {
        return Err(format!("bad chunk order {kinds:?}"));
    }
    size.ok_or_else(|| "no IHDR".into())
}

/// Checks that tags balance (start/end/self-closing; comments, `<?…?>`
/// and `<!…>` skipped) and that there is exactly one root element.
/// Returns the root's `width`/`height` attributes when present.
fn well_formed(xml: &str) -> Result<Option<(u32, u32)>, String> {
    let mut stack: Vec<String> = Vec::new();
    let (mut roots, mut size, mut rest) = (0, None, xml);
    while let Some(p) = rest.find('<') {
        rest = &rest[p..];
        if rest.starts_with("<!--") {
            let e = rest.find("-->").ok_or("unterminated comment")?;
            rest = &rest[e + 3..];
            continue;
        }
        let e = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..e];
        rest = &rest[e + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        if stack.is_empty() {
            roots += 1;
            let attr = |a: &str| -> Option<u32> {
                let k = tag.find(&format!(" {a}=\""))? + a.len() + 3;
                tag[k..]
                    .split('"')
                    .next()?
                    .trim_end_matches("px")
                    .parse()
                    .ok()
            };
            size = attr("width").zip(attr("height"));
        }
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(size)
}

/// Every relative `src="…"`/`href="…"` (HTML) or `](…)` (Markdown) target
/// of `text` exists relative to `base`. Returns the targets.
fn links_exist(text: &str, base: &Path) -> Result<Vec<String>, String> {
    let mut targets = Vec::new();
    for pat in ["src=\"", "href=\"", "]("] {
        let close = if pat == "](" { ')' } else { '"' };
        for (k, _) in text.match_indices(pat) {
            let t: String = text[k + pat.len()..]
                .chars()
                .take_while(|&c| c != close)
                .collect();
            if t.starts_with('#') || t.contains("://") {
                continue;
            }
            let decoded = percent_decode(&t);
            if !base.join(&decoded).exists() {
                return Err(format!("{t} does not exist under {}", base.display()));
            }
            targets.push(t);
        }
    }
    Ok(targets)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let (mut out, mut i) = (Vec::new(), 0);
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) = u8::from_str_radix(&s[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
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

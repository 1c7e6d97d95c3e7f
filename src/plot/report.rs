//! The static report of one experiment (`report.html`, `report.md`, no
//! network, no JavaScript) and the index of all experiments
//! (`<results>/index.html`, one row per folder with a `summary.json`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};

use super::{fmt_num, CheckData};
use crate::experiment::results::{EstimatorSummary, Summary};
use crate::experiment::Results;
use crate::image::write_bytes_atomically;

/// Escapes text for HTML element content and attribute values.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Percent-encodes a path segment for an href (keeps `A-Za-z0-9._-`).
fn url_seg(s: &str) -> String {
    let mut o = String::new();
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b"._-".contains(&b) {
            o.push(b as char);
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

const CSS: &str = "body{font-family:'DejaVu Sans',Verdana,sans-serif;max-width:1400px;margin:24px auto;padding:0 16px;color:#222;line-height:1.4}\
table{border-collapse:collapse;margin:12px 0;font-size:15px}th,td{border:1px solid #bbb;padding:4px 9px;text-align:right}td{white-space:nowrap}\
th{background:#eee}td:first-child,th:first-child{text-align:left}figure{margin:18px 0}img{max-width:100%;border:1px solid #ccc}\
img.px{image-rendering:pixelated}figcaption{color:#555;font-size:14px}pre{background:#f6f6f6;padding:10px;overflow:auto;font-size:13px}\
.warn{color:#a40}";

/// One table row of an estimator: the cells as text.
fn row(e: &EstimatorSummary) -> Vec<String> {
    let z = if e.bias_se > 0.0 {
        format!("{:+.2}", e.bias / e.bias_se)
    } else {
        "–".into()
    };
    let mean = e.image_mean.map(|c| format!("{c:.4}")).join(", ");
    let t = &e.time;
    vec![
        e.name.clone(),
        mean,
        fmt_num(e.rel_mse),
        fmt_num(e.mse),
        format!("{} ± {}", fmt_num(e.bias), fmt_num(e.bias_se)),
        z,
        format!(
            "{}{}",
            fmt_num(t.median_s),
            if t.shared_pass { " (shared)" } else { "" }
        ),
        fmt_num(e.efficiency),
        format!("{}×", fmt_num(e.relative_efficiency)),
        format!("{}", e.nonfinite),
        fmt_num(e.max_sample_ratio),
    ]
}

const HEADER: [&str; 11] = [
    "estimator",
    "mean (R, G, B)",
    "relMSE",
    "MSE",
    "bias ± s.e.",
    "z",
    "time (s, median)",
    "efficiency 1/(relMSE·T)",
    "relative",
    "non-finite",
    "max sample / mean",
];

fn meta_lines(s: &Summary) -> Vec<String> {
    let r = &s.reference;
    vec![
        format!(
            "scene {} · {}×{} · max {} vertices · {} spp per run × {} runs · seed {} · ε = {} · {}",
            s.scene,
            s.width,
            s.height,
            s.max_vertices,
            s.spp,
            s.runs,
            s.seed,
            s.epsilon,
            if s.pinhole { "pinhole" } else { "thin lens" }
        ),
        format!(
            "reference: {} at {} spp in {} batches ({}), mean ({:.4}, {:.4}, {:.4})",
            r.estimator, r.spp, r.batches, r.source, r.mean[0], r.mean[1], r.mean[2]
        ),
        format!("mislab {} · {}", s.mislab_version, s.timings_note),
    ]
}

/// Caption of a plot file by its stem.
fn caption(stem: &str) -> &'static str {
    match stem {
        "convergence" => "Convergence, log-log: relMSE and MSE (mean over pixels and channels, over the runs) against samples per pixel and time; dashed: ∝ 1/N.",
        "efficiency" => "Efficiency 1/(relMSE·T), T the median time of one run, relative to the best estimator.",
        "estimators-mean" => "Reference and the mean image of every estimator over the runs.",
        "errors-relmse" => "Per-pixel relMSE of every estimator (log false colour, one scale).",
        "errors-zbias" => "Per-pixel signed bias over its standard error (diverging false colour).",
        "pyramid-unweighted" => "Every strategy C[i,j] alone, unweighted (rows: path length n, columns: s).",
        "pyramid-weighted" => "Every strategy's contribution with its MIS weight; each row sums to that path length's image.",
        "pyramid-weights" => "The effective MIS weight of each strategy per pixel (0..1).",
        "pyramid-relvar" => "Per-pixel relative variance of each strategy alone (log false colour).",
        "variance-by-length" => "Per path length, each strategy's share of the summed weighted variance.",
        "zscore-hist" => "Histogram of per-pixel z-scores (from check.json) against the N(0,1) density.",
        "zscore-qq" => "Normal Q–Q plot of the per-pixel z-scores (from check.json).",
        _ => "",
    }
}

/// Plot files under `plots/` as (stem, has svg), in the order written,
/// without the reference PNG (shown separately).
fn charts(plots: &[PathBuf]) -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = Vec::new();
    for p in plots {
        let (Some(stem), Some(ext)) = (p.file_stem(), p.extension()) else {
            continue;
        };
        let stem = stem.to_string_lossy().into_owned();
        if stem == "reference" {
            continue;
        }
        match ext.to_str() {
            Some("png") if !out.iter().any(|(s, _)| *s == stem) => out.push((stem, false)),
            Some("svg") => {
                if let Some(e) = out.iter_mut().find(|(s, _)| *s == stem) {
                    e.1 = true;
                }
            }
            _ => {}
        }
    }
    out
}

/// Writes `report.html` and `report.md` for `res`, showing `plots`.
pub fn write(res: &Results, check: Option<&CheckData>, plots: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let s = &res.summary;
    let spec_path = res.dir.join("spec.json");
    let spec = if spec_path.exists() {
        let text = std::fs::read_to_string(&spec_path)
            .with_context(|| format!("cannot read {}", spec_path.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            anyhow!(
                "{}:{}:{}: corrupt spec: {e}",
                spec_path.display(),
                e.line(),
                e.column()
            )
        })?;
        Some(serde_json::to_string_pretty(&v)?)
    } else {
        None
    };
    let charts = charts(plots);
    let rows: Vec<Vec<String>> = s.estimators.iter().map(row).collect();
    let warnings: Vec<String> = s
        .estimators
        .iter()
        .flat_map(|e| {
            let mut w: Vec<String> = e.notes.iter().map(|n| format!("{}: {n}", e.name)).collect();
            if e.nonfinite > 0 {
                w.push(format!("{}: {} non-finite samples", e.name, e.nonfinite));
            }
            w
        })
        .collect();
    let zsum: Vec<(String, usize, f64, f64)> = check
        .map(|c| {
            c.z_scores
                .iter()
                .map(|(n, z)| {
                    let k = z.len().max(1) as f64;
                    let m = z.iter().sum::<f64>() / k;
                    let sd = (z.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0).max(1.0))
                        .sqrt();
                    (n.clone(), z.len(), m, sd)
                })
                .collect()
        })
        .unwrap_or_default();

    // HTML.
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>mislab: {0}</title>\n<style>{CSS}</style></head>\n<body>\n<p><a href=\"../index.html\">all experiments</a></p>\n<h1>{0}</h1>\n",
        esc(&s.experiment)
    );
    for l in meta_lines(s) {
        let _ = writeln!(h, "<p>{}</p>", esc(&l));
    }
    h.push_str("<h2>Summary</h2>\n<table>\n<tr>");
    for c in HEADER {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr>\n");
    for r in &rows {
        h.push_str("<tr>");
        for c in r {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<p>relMSE, MSE and bias: means over pixels and channels; z = bias / s.e.; relative = efficiency / best.</p>\n");
    for w in &warnings {
        let _ = writeln!(h, "<p class=\"warn\">{}</p>", esc(w));
    }
    if !zsum.is_empty() {
        h.push_str("<h2>Check: per-pixel z-scores</h2>\n<table><tr><th>estimator</th><th>pixels</th><th>mean z</th><th>sd z</th></tr>\n");
        for (n, k, m, sd) in &zsum {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{k}</td><td>{m:+.3}</td><td>{sd:.3}</td></tr>",
                esc(n)
            );
        }
        h.push_str("</table>\n");
    }
    let scale = (512 / s.width.max(1)).max(1) * s.width;
    let _ = write!(
        h,
        "<h2>Reference image</h2>\n<figure><img class=\"px\" src=\"plots/reference.png\" width=\"{scale}\" alt=\"reference\"><figcaption>Reference ({} spp, {}), tone mapped: exposure to its mean, sRGB.</figcaption></figure>\n<h2>Charts</h2>\n",
        s.reference.spp,
        esc(&s.reference.estimator)
    );
    for (stem, svg) in &charts {
        let img = format!("<img src=\"plots/{0}.png\" alt=\"{0}\">", url_seg(stem));
        let link = if *svg {
            format!("<a href=\"plots/{}.svg\">{img}</a>", url_seg(stem))
        } else {
            img
        };
        let _ = writeln!(
            h,
            "<figure id=\"{}\">{link}<figcaption>{} ({}{})</figcaption></figure>",
            esc(stem),
            esc(caption(stem)),
            esc(stem),
            if *svg { ".png, click for SVG" } else { ".png" }
        );
    }
    if let Some(p) = &s.pyramid {
        let _ = write!(h, "<h2>Strategies (weights of {})</h2>\n<table><tr><th>strategy</th><th>(s,t)</th><th>n</th><th>unweighted mean Y</th><th>weighted mean Y</th><th>unweighted variance</th><th>weighted variance</th></tr>\n", esc(&p.estimator));
        for st in &p.strategies {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>({},{})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&st.name),
                st.s,
                st.t,
                st.n,
                esc(&fmt_num(super::colour::luminance(st.unweighted_mean))),
                esc(&fmt_num(super::colour::luminance(st.weighted_mean))),
                esc(&fmt_num(st.unweighted_variance_mean)),
                esc(&fmt_num(st.weighted_variance_mean))
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Spec</h2>\n");
    match &spec {
        Some(t) => {
            let _ = writeln!(h, "<pre>{}</pre>", esc(t));
        }
        None => h.push_str("<p class=\"warn\">spec.json is missing from the results folder.</p>\n"),
    }
    h.push_str("</body></html>\n");

    // Markdown.
    let mut m = String::new();
    let _ = writeln!(m, "# {}\n", s.experiment);
    for l in meta_lines(s) {
        let _ = writeln!(m, "{l}  ");
    }
    m.push_str("\n## Summary\n\n|");
    for c in HEADER {
        let _ = write!(m, " {c} |");
    }
    m.push_str("\n|");
    for (k, _) in HEADER.iter().enumerate() {
        m.push_str(if k == 0 { "---|" } else { "---:|" });
    }
    m.push('\n');
    for r in &rows {
        m.push('|');
        for c in r {
            let _ = write!(m, " {} |", c.replace('|', "\\|"));
        }
        m.push('\n');
    }
    for w in &warnings {
        let _ = writeln!(m, "\n> {w}");
    }
    if !zsum.is_empty() {
        m.push_str("\n## Check: per-pixel z-scores\n\n| estimator | pixels | mean z | sd z |\n|---|---:|---:|---:|\n");
        for (n, k, mz, sd) in &zsum {
            let _ = writeln!(m, "| {n} | {k} | {mz:+.3} | {sd:.3} |");
        }
    }
    m.push_str("\n## Reference image\n\n![reference](plots/reference.png)\n\n## Charts\n\n");
    for (stem, _) in &charts {
        let _ = writeln!(
            m,
            "![{stem}](plots/{}.png)  \n{}\n",
            url_seg(stem),
            caption(stem)
        );
    }
    if let Some(p) = &s.pyramid {
        let _ = writeln!(m, "## Strategies (weights of {})\n\n| strategy | (s,t) | n | weighted mean Y | unweighted variance | weighted variance |\n|---|---|---:|---:|---:|---:|", p.estimator);
        for st in &p.strategies {
            let _ = writeln!(
                m,
                "| {} | ({},{}) | {} | {} | {} | {} |",
                st.name,
                st.s,
                st.t,
                st.n,
                fmt_num(super::colour::luminance(st.weighted_mean)),
                fmt_num(st.unweighted_variance_mean),
                fmt_num(st.weighted_variance_mean)
            );
        }
    }
    if let Some(t) = &spec {
        let _ = writeln!(m, "\n## Spec\n\n```json\n{t}\n```");
    }

    let html_path = res.dir.join("report.html");
    let md_path = res.dir.join("report.md");
    write_bytes_atomically(&html_path, h.as_bytes())?;
    write_bytes_atomically(&md_path, m.as_bytes())?;
    Ok(vec![html_path, md_path])
}

/// Writes `<results>/index.html`: every sub-folder with a `summary.json`
/// (sorted by name), linking its report when there is one.
/// The title that marks an index written by mislab.
const INDEX_TITLE: &str = "<title>mislab experiments</title>";

/// May `write_index` write `results/index.html`: there is none, or the
/// one there is mislab's (its title)?
pub fn is_index_ours(results: &Path) -> bool {
    match std::fs::read_to_string(results.join("index.html")) {
        Ok(text) => text.contains(INDEX_TITLE),
        Err(_) => !results.join("index.html").exists(),
    }
}

pub fn write_index(results: &Path) -> Result<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(results)
        .with_context(|| format!("cannot list {}", results.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("summary.json").is_file())
        .collect();
    dirs.sort();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n{INDEX_TITLE}\n<style>{CSS}</style></head>\n<body>\n<h1>mislab experiments</h1>\n<table>\n<tr><th>experiment</th><th>scene</th><th>resolution</th><th>spp × runs</th><th>estimators</th><th>most efficient</th></tr>\n"
    );
    for d in &dirs {
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let link = if d.join("report.html").is_file() {
            format!(
                "<a href=\"{}/report.html\">{}</a>",
                url_seg(&name),
                esc(&name)
            )
        } else {
            format!(
                "{} (no report yet: run <code>mislab plot</code>)",
                esc(&name)
            )
        };
        match Results::load(d) {
            Ok(r) => {
                let s = &r.summary;
                let best = s
                    .estimators
                    .iter()
                    .max_by(|a, b| a.relative_efficiency.total_cmp(&b.relative_efficiency))
                    .map(|e| e.name.clone())
                    .unwrap_or_default();
                let names: Vec<&str> = s.estimators.iter().map(|e| e.name.as_str()).collect();
                let _ = writeln!(
                    h,
                    "<tr><td>{link}</td><td>{}</td><td>{}×{}</td><td>{} × {}</td><td>{}</td><td>{}</td></tr>",
                    esc(&s.scene),
                    s.width,
                    s.height,
                    s.spp,
                    s.runs,
                    esc(&names.join(", ")),
                    esc(&best)
                );
            }
            Err(e) => {
                let _ = writeln!(
                    h,
                    "<tr><td>{link}</td><td colspan=\"5\" class=\"warn\">{}</td></tr>",
                    esc(&format!("{e:#}"))
                );
            }
        }
    }
    h.push_str("</table>\n</body></html>\n");
    let path = results.join("index.html");
    write_bytes_atomically(&path, h.as_bytes())?;
    Ok(path)
}

//! The report of one experiment (`report.html`, `report.md`) and the
//! index of all experiments (`<results>/index.html`, one row per folder
//! with a `summary.json`), rendered with minijinja from the templates in
//! `assets/report/` (HTML auto-escaped). `report.html` is self-contained:
//! CSS, the viewer script (`viewer.js`) and its image data are inline, no
//! network, so it works opened from disk.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use minijinja::{context, Environment, Value};
use serde::Serialize;

use super::check::CheckData;
use super::fmt_num;
use super::viewer::ViewerData;
use crate::experiment::results::{EstimatorSummary, Summary};
use crate::experiment::Results;
use crate::image::write_bytes_atomically;

const CSS: &str = include_str!("../../assets/report/report.css");
const VIEWER_JS: &str = include_str!("../../assets/report/viewer.js");

/// The template environment (templates compiled in).
fn env() -> Result<Environment<'static>> {
    let mut env = Environment::new();
    env.add_template(
        "report.html",
        include_str!("../../assets/report/report.html.j2"),
    )?;
    env.add_template(
        "report.md",
        include_str!("../../assets/report/report.md.j2"),
    )?;
    env.add_template(
        "index.html",
        include_str!("../../assets/report/index.html.j2"),
    )?;
    // A Markdown table cell: `|` escaped.
    env.add_filter("cell", |s: String| s.replace('|', "\\|"));
    Ok(env)
}

/// JSON for inside `<script>`: `</` cannot close the element.
fn script_json<T: Serialize>(v: &T) -> Result<Value> {
    let text = serde_json::to_string(v)?.replace("</", "<\\/");
    Ok(Value::from_safe_string(text))
}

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
        "convergence" => "Convergence, log-log: relMSE and MSE (mean over pixels and channels, over the runs) against samples per pixel and time; bands and whiskers: 10–90 % of the runs; dashed: ∝ 1/N.",
        "efficiency" => "Efficiency 1/(relMSE·T), T the median time of one run, relative to the best estimator, with 95 % bootstrap intervals over the runs.",
        "estimators-mean" => "Reference and the mean image of every estimator over the runs.",
        "errors-relmse" => "Per-pixel relMSE of every estimator (log false colour, one scale).",
        "errors-zbias" => "Per-pixel signed bias over its standard error (diverging false colour); hatched: blocks the CLT guard of check left out.",
        "pyramid-unweighted" => "Every strategy C[i,j] alone, unweighted (rows: path length n, columns: s).",
        "pyramid-weighted" => "Every strategy's contribution with its MIS weight; each row sums to that path length's image.",
        "pyramid-weights" => "The effective MIS weight of each strategy per pixel (0..1).",
        "pyramid-relvar" => "Per-pixel relative variance of each strategy alone (log false colour).",
        "variance-by-length" => "Per path length, each strategy's share of the summed weighted variance.",
        "optimum-by-length" => "Per path length n, each estimator's one-run variance of its length-n image over that of optimal (independent pilot), from the independent runs; dashed: 1. The legend gives the whole image's ratio.",
        "excess-variance" => "Per pixel, each estimator's one-run variance over that of optimal (independent pilot), from the independent runs; above 1 is variance the optimum removes.",
        "covariance-by-length" => "Per path length, the variance of the pyramid estimator's length-n image: the strategies' own variances Σ_s Var(w_s F_s) (blue, 100 %) and the covariances between the strategies of that length (orange: added, red: removed), per pixel over the independent runs; black tick: the covariance estimated within each run's passes (its label, ± its standard error over the runs).",
        "zscore-hist" => "Histogram of test 1's block z-scores (k×k blocks × channels that the CLT guard kept, from check.json) against the N(0,1) density; points below 30 values.",
        "zscore-qq" => "Normal Q–Q plot of test 1's block z-scores (from check.json), n per estimator in the legend.",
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
        if stem == "reference" || stem.starts_with("classes-") {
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

/// One estimator's verdict line of the check section.
#[derive(Serialize)]
struct Verdict {
    name: String,
    verdict: String,
    class: &'static str,
    p: String,
    worst: String,
    left_out: String,
}

/// Left-out counts of one (test, scope), over its subjects.
#[derive(Serialize)]
struct LeftOutRow {
    test: String,
    scope: String,
    tested: usize,
    left_out: usize,
    share: String,
}

fn percent(part: usize, total: usize) -> String {
    if total == 0 {
        "–".into()
    } else {
        format!("{:.1} %", 100.0 * part as f64 / total as f64)
    }
}

/// The check section's context: verdicts per estimator, what the CLT
/// guard left out per test, and what that means for power.
fn check_context(s: &Summary, c: &CheckData) -> Value {
    let verdicts: Vec<Verdict> = s
        .estimators
        .iter()
        .map(|e| {
            let rows: Vec<_> = c
                .rows
                .iter()
                .filter(|r| r.subject == e.name && r.test.starts_with('1'))
                .collect();
            let worst = rows.iter().filter(|r| r.p_value.is_some()).min_by(|a, b| {
                a.p_value
                    .unwrap_or(1.0)
                    .total_cmp(&b.p_value.unwrap_or(1.0))
            });
            let (out, tested) = c
                .left_out
                .iter()
                .filter(|l| l.subject == e.name && l.test.starts_with('1') && l.scope != "image")
                .fold((0, 0), |(a, b), l| (a + l.left_out, b + l.tested));
            let (verdict, class) = match c.verdict(&e.name) {
                Some(true) => ("PASS", "pass"),
                Some(false) => ("FAIL", "fail"),
                None => ("not tested", "warn"),
            };
            Verdict {
                name: e.name.clone(),
                verdict: verdict.into(),
                class,
                p: worst
                    .and_then(|r| r.p_value)
                    .map(fmt_num)
                    .unwrap_or_else(|| "–".into()),
                worst: worst.map(|r| r.worst.clone()).unwrap_or_default(),
                left_out: if out + tested > 0 {
                    format!("{out} of {} ({})", out + tested, percent(out, out + tested))
                } else {
                    "–".into()
                },
            }
        })
        .collect();
    let mut groups: Vec<LeftOutRow> = Vec::new();
    for l in &c.left_out {
        match groups
            .iter_mut()
            .find(|g| g.test == l.test && g.scope == l.scope)
        {
            Some(g) => {
                g.tested += l.tested;
                g.left_out += l.left_out;
            }
            None => groups.push(LeftOutRow {
                test: l.test.clone(),
                scope: l.scope.clone(),
                tested: l.tested,
                left_out: l.left_out,
                share: String::new(),
            }),
        }
    }
    for g in groups.iter_mut() {
        g.share = percent(g.left_out, g.left_out + g.tested);
    }
    let power = format!(
        "Counts are pixel-channel comparisons (units). A unit is left out where the CLT guard (relative standard error > {}) says Student's t would be meaningless; \
         no p-value is computed there, so a bias confined to left-out blocks cannot be detected: the power of the test there is zero, \
         and the more an estimator loses, the less its PASS says. The tested units keep the stated family-wise α.",
        c.max_rel_se
    );
    let zsum: Vec<Value> = s
        .estimators
        .iter()
        .filter_map(|e| c.z_scores.get(&e.name).map(|z| (e, z)))
        .map(|(e, z)| {
            let k = z.len().max(1) as f64;
            let m = z.iter().sum::<f64>() / k;
            let sd = (z.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0).max(1.0)).sqrt();
            context! { name => e.name, n => z.len(), mean => format!("{m:+.3}"), sd => format!("{sd:.3}") }
        })
        .collect();
    context! {
        pass => c.pass.unwrap_or(c.rows.iter().all(|r| r.status != "fail")),
        alpha => c.alpha,
        verdicts => verdicts,
        left_out => groups,
        power => power,
        zsum => zsum,
    }
}

/// Writes `report.html` and `report.md` for `res`, showing `plots` and
/// the image viewer with `viewer`.
pub fn write(
    res: &Results,
    check: Option<&CheckData>,
    plots: &[PathBuf],
    viewer: &ViewerData,
) -> Result<Vec<PathBuf>> {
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
    let charts: Vec<Value> = charts(plots)
        .into_iter()
        .map(|(stem, svg)| context! { caption => caption(&stem), stem => stem, svg => svg })
        .collect();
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
    let pyramid = s.pyramid.as_ref().map(|p| {
        let lum = super::colour::luminance;
        let strategies: Vec<Value> = p
            .strategies
            .iter()
            .map(|st| {
                context! {
                    name => st.name, s => st.s, t => st.t, n => st.n,
                    unweighted_mean => fmt_num(lum(st.unweighted_mean)),
                    weighted_mean => fmt_num(lum(st.weighted_mean)),
                    unweighted_variance => fmt_num(st.unweighted_variance_mean),
                    weighted_variance => fmt_num(st.weighted_variance_mean),
                }
            })
            .collect();
        let decomposition: Vec<Value> = (p.decomposition.iter())
            .map(|d| {
                context! {
                    n => d.n,
                    variance => fmt_num(d.variance),
                    parts => fmt_num(d.parts),
                    covariance => fmt_num(d.covariance),
                    share => if d.variance > 0.0 {
                        format!("{:+.1} %", 100.0 * d.covariance / d.variance)
                    } else {
                        "–".into()
                    },
                    in_pass => match (d.covariance_in_pass, d.covariance_in_pass_se) {
                        (Some(c), Some(se)) => format!("{} ± {}", fmt_num(c), fmt_num(se)),
                        _ => "–".into(),
                    },
                    in_pass_share => match d.covariance_in_pass {
                        Some(c) if d.variance > 0.0 => format!("{:+.1} %", 100.0 * c / d.variance),
                        _ => "–".into(),
                    },
                }
            })
            .collect();
        context! { estimator => p.estimator, strategies => strategies, decomposition => decomposition }
    });
    let classes = (!s.path_classes.is_empty()).then(|| {
        let (header, rows) = super::classes::table(s);
        let strips: Vec<Value> = (0..s.path_classes.len())
            .map(|k| {
                let stem = super::classes::strip_stem(k);
                let svg = plots.iter().any(|p| p.file_stem().is_some_and(|f| f == stem.as_str()) && p.extension().is_some_and(|e| e == "svg"));
                context! { stem => stem, expression => s.path_classes[k].expression, svg => svg }
            })
            .collect();
        context! {
            header => header,
            rows => rows,
            sentences => super::classes::sentences(s),
            strips => strips,
            note => "Relative efficiency 1/(relMSE·T) within each class, to the best estimator of that class (★) among those not biased there (|bias| > 5 s.e.: \"biased\", they miss paths of the class). relMSE against the reference's class image; T the median time of the estimator's WHOLE run (a class is not rendered apart). Classes: first match wins, \"other\" takes the rest (README \"Path classes\").",
        }
    });
    let viewer_json = script_json(viewer)?;
    let viewer_bytes: usize = viewer.images.iter().map(|i| i.data.len()).sum();
    // Canvas: the image scaled by an integer to about 512 px wide.
    let k = (512 / s.width.max(1)).max(1);
    let (cw, ch) = (s.width * k, s.height * k);
    let ctx = context! {
        experiment => s.experiment,
        meta => meta_lines(s),
        header => HEADER,
        rows => rows,
        warnings => warnings,
        check => check.map(|c| check_context(s, c)),
        css => Value::from_safe_string(CSS.into()),
        viewer_js => Value::from_safe_string(VIEWER_JS.replace("</", "<\\/")),
        viewer_json => viewer_json,
        viewer_mb => format!("{:.2}", viewer_bytes as f64 / 1e6),
        viewer_left_out => viewer.left_out.join(", "),
        canvas => cw,
        canvas_h => ch,
        ref_width => cw,
        ref_caption => format!(
            "Reference ({} spp, {}), tone mapped: exposure to its mean, sRGB.",
            s.reference.spp, s.reference.estimator
        ),
        charts => charts,
        pyramid => pyramid,
        classes => classes,
        optimum => super::optimum::context(s),
        spec => spec,
    };
    let env = env()?;
    let h = env.get_template("report.html")?.render(&ctx)?;
    let m = env.get_template("report.md")?.render(&ctx)?;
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
    let rows: Vec<Value> = dirs
        .iter()
        .map(|d| {
            let name = d
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let report = d.join("report.html").is_file();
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
                    context! {
                        name => name, report => report, scene => s.scene,
                        resolution => format!("{}×{}", s.width, s.height),
                        samples => format!("{} × {}", s.spp, s.runs),
                        estimators => names.join(", "), best => best,
                    }
                }
                Err(e) => context! { name => name, report => report, error => format!("{e:#}") },
            }
        })
        .collect();
    let h = env()?.get_template("index.html")?.render(context! {
        css => Value::from_safe_string(CSS.into()),
        dirs => rows,
    })?;
    let path = results.join("index.html");
    write_bytes_atomically(&path, h.as_bytes())?;
    Ok(path)
}

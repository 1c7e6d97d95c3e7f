//! Charts and the experiment report, drawn from the results store alone
//! (`results/<experiment>/`, see `experiment::results`); nothing here renders.
//!
//! [`plot_all`] writes into `results/<experiment>/plots/`:
//! - `convergence.{png,svg}`: log-log relMSE and MSE versus spp and versus
//!   time, one line per estimator with its 10–90 % band over the runs, a
//!   dashed ∝ 1/N guide, one shared legend;
//! - `efficiency.{png,svg}`: 1/(relMSE·T) relative to the best, dots with
//!   95 % bootstrap intervals over the runs, labelled with the factor;
//! - `reference.png`, `estimators-mean.png`: tone-mapped images;
//! - `errors-relmse.png`, `errors-zbias.png`: per estimator, per-pixel
//!   relMSE (log false colour) and (m_p − I*_p)/s.e. (diverging false colour);
//! - with a pyramid: `pyramid-{unweighted,weighted,weights,relvar}.png`
//!   (Veach's thesis fig. 10.3 layout), `variance-by-length.{png,svg}` and
//!   `covariance-by-length.{png,svg}` (the variance decomposition per length);
//! - with `check.json`: `zscore-hist.{png,svg}` and `zscore-qq.{png,svg}`;
//! - with `optimal`: the report's table of every estimator's variance,
//!   relMSE and efficiency over those of `optimal`, its variance per path
//!   length over optimal's (table and `optimum-by-length.{png,svg}`) and
//!   `excess-variance.png` (`optimum`);
//!
//! then `report.html` (with an interactive image viewer, `viewer`) and
//! `report.md` beside `summary.json`, and `../index.html` listing every
//! experiment of the parent folder.
//!
//! Image sheets are PNG only: their content is raster, and plotters' SVG
//! backend (without its `bitmap_encoder` feature) would write one `<rect>`
//! per pixel. Text is drawn with the embedded DejaVu Sans
//! (`assets/fonts/`, license beside it), registered once.

mod charts;
mod check;
mod classes;
mod colour;
mod decomposition;
mod efficiency;
mod estimators;
mod optimum;
mod pyramid;
mod report;
mod sheet;
mod spread;
mod variance_by_length;
mod viewer;

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::experiment::Results;

pub use check::{read_check, CheckData};
pub use colour::{diverging, tonemap_stops, viridis};

/// DejaVu Sans, embedded (license: assets/fonts/LICENSE-DejaVu.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family every chart uses.
pub(crate) const SANS: &str = "sans-serif";

/// Registers the embedded font for the families plotters may ask for
/// (other styles fall back to Normal). Idempotent.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            // The bytes are a valid TrueType font (checked by the tests).
            let _ = plotters::style::register_font(family, FontStyle::Normal, FONT);
        }
    });
}

/// Something drawable on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels.
    fn size(&self) -> (u32, u32);
    /// Whether an SVG version is written too (false for raster sheets).
    fn svg(&self) -> bool {
        true
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Converts a plotters error (not `'static` in general) into anyhow.
pub(crate) fn pe<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Writes `dir/<stem>.png` (and `.svg` when the figure wants one),
/// each atomically (temporary sibling, then rename). Returns the paths.
pub(crate) fn save(dir: &Path, stem: &str, fig: &impl Figure) -> Result<Vec<PathBuf>> {
    let size = fig.size();
    let png = dir.join(format!("{stem}.png"));
    let tmp = dir.join(format!(".{stem}.{}.tmp.png", std::process::id()));
    let drawn = (|| -> Result<()> {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        fig.draw(&root)?;
        root.present().map_err(pe)?;
        Ok(())
    })();
    let drawn = drawn.and_then(|()| Ok(std::fs::rename(&tmp, &png)?));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drawn.with_context(|| format!("cannot write {}", png.display()))?;
    let mut out = vec![png];
    if fig.svg() {
        let svg = dir.join(format!("{stem}.svg"));
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            root.fill(&WHITE).map_err(pe)?;
            fig.draw(&root)
                .with_context(|| format!("drawing {}", svg.display()))?;
            root.present().map_err(pe)?;
        }
        crate::image::write_bytes_atomically(&svg, text.as_bytes())?;
        out.push(svg);
    }
    Ok(out)
}

/// Every file name under `plots/` that [`plot_all`] may write; files of
/// this list that a run does not produce (e.g. a pyramid that is no longer
/// in the spec) are removed so the folder never shows stale charts.
const KNOWN_PLOTS: &[&str] = &[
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
    "covariance-by-length.png",
    "covariance-by-length.svg",
    "excess-variance.png",
    "optimum-by-length.png",
    "optimum-by-length.svg",
    "zscore-hist.png",
    "zscore-hist.svg",
    "zscore-qq.png",
    "zscore-qq.svg",
];

/// Regenerates every chart, `report.html`, `report.md` of the results
/// folder `results_dir` and the parent's `index.html`, from the stored
/// files only. Returns the written files. Missing or corrupt inputs give
/// an error naming the file.
pub fn plot_all(results_dir: &Path) -> Result<Vec<PathBuf>> {
    register_fonts();
    let res = Results::load(results_dir)?;
    let check = check::read_check(results_dir)?;
    let plots = results_dir.join("plots");
    std::fs::create_dir_all(&plots)
        .with_context(|| format!("cannot create {}", plots.display()))?;

    let mut files = Vec::new();
    files.extend(charts::convergence(&res, &plots)?);
    files.extend(efficiency::efficiency(&res, &plots)?);
    let (sheets, relmse_scale) = estimators::images(&res, check.as_ref(), &plots)?;
    files.extend(sheets);
    files.extend(optimum::excess_map(&res, &plots)?);
    files.extend(optimum::by_length(&res, &plots)?);
    if res.summary.pyramid.is_some() {
        files.extend(pyramid::pyramid(&res, &plots)?);
        files.extend(variance_by_length::variance_by_length(&res, &plots)?);
        files.extend(decomposition::covariance_by_length(&res, &plots)?);
    }
    if let Some(c) = &check {
        files.extend(check::charts(&res, c, &plots)?);
    }
    files.extend(classes::strips(&res, &plots)?);
    for name in KNOWN_PLOTS {
        let p = plots.join(name);
        if p.exists() && !files.contains(&p) {
            std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
        }
    }
    let stops = colour::tonemap_stops(res.summary.reference.mean);
    let viewer = viewer::collect(&res, stops, relmse_scale)?;
    files.extend(report::write(&res, check.as_ref(), &files, &viewer)?);
    if let Some(parent) = results_dir.parent() {
        let parent = if parent.as_os_str().is_empty() {
            Path::new(".")
        } else {
            parent
        };
        // only in a results root: never over an index.html mislab did not write
        if report::is_index_ours(parent) {
            files.push(report::write_index(parent)?);
        }
    }
    Ok(files)
}

/// Ten distinguishable line colours (the Tableau 10 hues).
pub(crate) fn palette(k: usize) -> RGBColor {
    const P: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = P[k % P.len()];
    RGBColor(r, g, b)
}

/// The colour of estimator `name` in every chart of experiment `s`: its
/// position in the spec's list (grey for a name not in it).
pub(crate) fn estimator_colour(s: &crate::experiment::results::Summary, name: &str) -> RGBColor {
    match s.estimators.iter().position(|e| e.name == name) {
        Some(k) => palette(k),
        None => RGBColor(127, 127, 127),
    }
}

/// `10ᵏ` with Unicode superscripts.
pub(crate) fn pow10_label(k: i32) -> String {
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if k < 0 {
        s.push('⁻');
    }
    for d in k.unsigned_abs().to_string().bytes() {
        s.push(SUP[(d - b'0') as usize]);
    }
    s
}

/// A number for an axis or a table: powers of ten as `10ᵏ`, ordinary
/// magnitudes with three significant digits, others as `a.bc×10ᵏ`.
pub(crate) fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        // undefined figures (the efficiency of a zero-error estimator)
        return "n/a".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let l = v.abs().log10();
    if (l - l.round()).abs() < 1e-9 && !(-2.0..=3.0).contains(&l.round()) {
        let s = if v < 0.0 { "−" } else { "" };
        return format!("{s}{}", pow10_label(l.round() as i32));
    }
    if (1e-3..1e4).contains(&v.abs()) {
        let digits = (2 - l.floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return s;
    }
    let e = l.floor() as i32;
    let m = v / 10f64.powi(e);
    format!("{m:.2}×{}", pow10_label(e))
}

/// The smallest and largest positive finite values, or None if there are none.
pub(crate) fn positive_extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, 0f64);
    for v in values {
        if v.is_finite() && v > 0.0 {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (hi > 0.0).then_some((lo, hi))
}

/// A positive range `[10^floor(log10 lo), 10^ceil(log10 hi)]` around the
/// positive finite values, or None if there are none.
pub(crate) fn decade_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = positive_extent(values)?;
    let a = 10f64.powf(lo.log10().floor());
    let mut b = 10f64.powf(hi.log10().ceil());
    if b <= a {
        b = a * 10.0;
    }
    Some((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formats() {
        assert_eq!(fmt_num(1e-3), "10⁻³");
        assert_eq!(fmt_num(100.0), "100");
        assert_eq!(fmt_num(0.0123), "0.0123");
        assert_eq!(fmt_num(2.5), "2.5");
        assert_eq!(fmt_num(1234.0), "1234");
        assert_eq!(fmt_num(3.2e-6), "3.20×10⁻⁶");
        assert_eq!(pow10_label(12), "10¹²");
        assert_eq!(
            decade_range([0.03, 2.0, -1.0, f64::NAN]),
            Some((0.01, 10.0))
        );
        assert_eq!(decade_range([0.0]), None);
    }
}

//! `mislab compare A.exr B.exr [--blocks K] [--json]`: compares two linear
//! EXR images by their means, for validation against other renderers.
//!
//! The larger image is box-downsampled to the smaller one's resolution
//! (each output pixel is the plain average of the f × f input pixels it
//! covers); this needs both sides to be integer multiples by the same
//! factor f (the same aspect ratio), with the same image larger or equal
//! on both axes, and is an error otherwise. Then the
//! command reports, per channel (R, G, B): the image mean of both, the
//! ratio A/B, and the means of a K × K grid of blocks of both with their
//! ratios. Block (bx, by) covers columns ⌊bx·w/K⌋ .. ⌊(bx+1)·w/K⌋ and rows
//! ⌊by·h/K⌋ .. ⌊(by+1)·h/K⌋ (by = 0 is the top row). A ratio whose
//! denominator is 0 is reported as absent (`-` in text, `null` in JSON),
//! never as NaN or infinity. Inputs with non-finite pixels are refused.
//! At the common resolution it also reports the image metrics of A
//! against the reference B (`mislab::metrics`): MSE, relMSE (ε from
//! `--epsilon`, default 0.01 as the experiments'), MAE per channel and
//! their mean, and LDR-FLIP of both images tone-mapped (`--exposure`,
//! clamp to [0, 1]); `--diff` writes A − B as EXR and `--error-map` the
//! FLIP map as PNG, like pbrt-v4's `imgtool diff` / `imgtool error`.
//!
//! This file is also compiled into the integration tests (`tests/it/main.rs`, `#[path]`), so it
//! depends only on the `mislab` library and external crates.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mislab::image::{read_exr, Image};
use mislab::metrics::flip::{ldr_flip, tonemap_ldr, FlipMap, FlipStats, DEFAULT_PPD};
use mislab::metrics::{error_metrics, ErrorMetrics};
use serde::Serialize;

/// Arguments of `mislab compare`.
#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// First image (linear float EXR); ratios are A/B.
    pub a: PathBuf,
    /// Second image (linear float EXR).
    pub b: PathBuf,
    /// Number of blocks per side of the grid of block means.
    #[arg(long, default_value_t = 4)]
    pub blocks: u32,
    /// Print the comparison as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// ε of relMSE = mean of (A − B)² / (B² + ε), B the reference.
    #[arg(long, default_value_t = 0.01)]
    pub epsilon: f64,
    /// Exposure in stops of the tone mapping before FLIP (scale 2^stops, clamp to [0, 1]).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Pixels per degree of visual angle for FLIP.
    #[arg(long, default_value_t = DEFAULT_PPD)]
    pub ppd: f64,
    /// Write the difference A − B (at the common resolution, linear, signed) to this EXR.
    #[arg(long, value_name = "FILE.exr")]
    pub diff: Option<PathBuf>,
    /// Write the per-pixel FLIP error map to this PNG (grey: black 0, white 1).
    #[arg(long, value_name = "FILE.png")]
    pub error_map: Option<PathBuf>,
}

/// How the metrics are computed (the flags of the same names).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricOptions {
    pub epsilon: f64,
    pub exposure: f32,
    pub ppd: f64,
}

impl Default for MetricOptions {
    fn default() -> Self {
        MetricOptions {
            epsilon: 0.01,
            exposure: 0.0,
            ppd: DEFAULT_PPD,
        }
    }
}

/// The image metrics of A against the reference B, at the common
/// resolution (`mislab::metrics`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Metrics {
    #[serde(flatten)]
    pub errors: ErrorMetrics,
    /// LDR-FLIP of the tone-mapped images (exposure `flip_exposure`).
    pub flip: FlipStats,
    pub flip_exposure: f32,
}

/// Per-channel (R, G, B) values.
pub type Rgb64 = [f64; 3];

/// One input image as compared.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Side {
    pub path: String,
    /// Resolution of the file.
    pub width: u32,
    pub height: u32,
    /// Box-downsampling factors applied (1, 1 for the smaller image).
    pub factor: [u32; 2],
    pub mean: Rgb64,
}

/// The means of one block of the grid.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Block {
    /// Column (0 = left) and row (0 = top) of the block.
    pub bx: u32,
    pub by: u32,
    pub a: Rgb64,
    pub b: Rgb64,
    pub ratio: [Option<f64>; 3],
}

/// The whole comparison (what `--json` prints).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Comparison {
    pub a: Side,
    pub b: Side,
    /// The common resolution the means are taken at.
    pub width: u32,
    pub height: u32,
    pub ratio: [Option<f64>; 3],
    pub blocks: u32,
    /// Row-major, `blocks × blocks` entries.
    pub grid: Vec<Block>,
    /// MSE, relMSE, MAE and FLIP of A against the reference B.
    pub metrics: Metrics,
}

/// x / y, or None when y is 0 or the quotient is not finite.
pub fn ratio(x: f64, y: f64) -> Option<f64> {
    let r = x / y;
    (y != 0.0 && r.is_finite()).then_some(r)
}

fn ratios(x: Rgb64, y: Rgb64) -> [Option<f64>; 3] {
    [ratio(x[0], y[0]), ratio(x[1], y[1]), ratio(x[2], y[2])]
}

/// Box-downsamples `img` by integer factors (fx, fy): output pixel (x, y)
/// is the mean of input pixels [fx·x, fx·x + fx) × [fy·y, fy·y + fy),
/// accumulated in f64. Errors unless the sides are divisible.
pub fn downsample(img: &Image, fx: u32, fy: u32) -> Result<Image> {
    if fx == 0 || fy == 0 || !img.width.is_multiple_of(fx) || !img.height.is_multiple_of(fy) {
        bail!(
            "cannot box-downsample {}x{} by {fx}x{fy}: not integer multiples",
            img.width,
            img.height
        );
    }
    Ok(img.box_downsample(fx, fy))
}

/// The integer factors that bring `(w, h)` down to `(tw, th)`, if any.
fn factors(w: u32, h: u32, tw: u32, th: u32) -> Option<(u32, u32)> {
    (tw > 0 && th > 0 && w.is_multiple_of(tw) && h.is_multiple_of(th)).then(|| (w / tw, h / th))
}

/// Brings two images to a common resolution: the larger one (on both
/// axes) is box-downsampled to the smaller one's size, by the same
/// integer factor on both axes (unequal factors, 32x32 against 32x16,
/// would compare pictures of different aspect ratios: refused). Returns
/// the two images and their factors.
pub fn common_resolution(a: &Image, b: &Image) -> Result<(Image, Image, [u32; 2], [u32; 2])> {
    let found = factors(a.width, a.height, b.width, b.height)
        .or_else(|| factors(b.width, b.height, a.width, a.height));
    if let Some((fx, fy)) = found.filter(|(fx, fy)| fx != fy) {
        bail!(
            "resolutions {}x{} and {}x{} differ by {fx} horizontally and {fy} vertically: \
             not the same picture (compare needs the same integer ratio on both axes)",
            a.width,
            a.height,
            b.width,
            b.height
        );
    }
    if let Some((fx, fy)) = factors(a.width, a.height, b.width, b.height) {
        return Ok((downsample(a, fx, fy)?, b.clone(), [fx, fy], [1, 1]));
    }
    if let Some((fx, fy)) = factors(b.width, b.height, a.width, a.height) {
        return Ok((a.clone(), downsample(b, fx, fy)?, [1, 1], [fx, fy]));
    }
    bail!(
        "resolutions {}x{} and {}x{} are not integer multiples of each other \
         (both axes of one image must divide those of the other)",
        a.width,
        a.height,
        b.width,
        b.height
    )
}

/// Means of the k × k grid of blocks of `img`, row-major (by, then bx);
/// block (bx, by) covers columns ⌊bx·w/k⌋..⌊(bx+1)·w/k⌋ and rows
/// ⌊by·h/k⌋..⌊(by+1)·h/k⌋. Needs 1 ≤ k ≤ min(w, h).
pub fn block_means(img: &Image, k: u32) -> Result<Vec<Rgb64>> {
    if k == 0 || k > img.width || k > img.height {
        bail!(
            "--blocks {k}: need 1 <= blocks <= min(width, height) = {}",
            img.width.min(img.height)
        );
    }
    let edge = |i: u32, n: u32| (i as u64 * n as u64 / k as u64) as u32;
    let mut out = Vec::with_capacity((k * k) as usize);
    for by in 0..k {
        let (y0, y1) = (edge(by, img.height), edge(by + 1, img.height));
        for bx in 0..k {
            let (x0, x1) = (edge(bx, img.width), edge(bx + 1, img.width));
            let mut s = [0.0f64; 3];
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = img.get(x, y);
                    for c in 0..3 {
                        s[c] += p[c] as f64;
                    }
                }
            }
            let n = ((x1 - x0) * (y1 - y0)) as f64;
            out.push(s.map(|v| v / n));
        }
    }
    Ok(out)
}

/// A comparison with what it was computed from: the two images at the
/// common resolution and the per-pixel FLIP values.
pub struct Compared {
    pub comparison: Comparison,
    pub a: Image,
    pub b: Image,
    pub flip: FlipMap,
}

/// Compares two images already in memory (`pa`, `pb` only label them),
/// with the default metric options.
#[cfg(test)]
pub fn compare_images(a: &Image, b: &Image, pa: &str, pb: &str, k: u32) -> Result<Comparison> {
    Ok(compare_images_with(a, b, pa, pb, k, MetricOptions::default())?.comparison)
}

/// Compares two images already in memory (`pa`, `pb` only label them).
pub fn compare_images_with(
    a: &Image,
    b: &Image,
    pa: &str,
    pb: &str,
    k: u32,
    opts: MetricOptions,
) -> Result<Compared> {
    for (img, p) in [(a, pa), (b, pb)] {
        let bad = img.count_nonfinite();
        if bad > 0 {
            bail!("{p}: {bad} pixels are NaN or infinite");
        }
        if img.width == 0 || img.height == 0 {
            bail!("{p}: empty image");
        }
    }
    let (da, db, fa, fb) = common_resolution(a, b)?;
    let (ga, gb) = (block_means(&da, k)?, block_means(&db, k)?);
    let (ma, mb) = (da.mean(), db.mean());
    let grid = ga
        .iter()
        .zip(&gb)
        .enumerate()
        .map(|(i, (&x, &y))| Block {
            bx: i as u32 % k,
            by: i as u32 / k,
            a: x,
            b: y,
            ratio: ratios(x, y),
        })
        .collect();
    let side = |img: &Image, p: &str, f: [u32; 2], m: Rgb64| Side {
        path: p.to_string(),
        width: img.width,
        height: img.height,
        factor: f,
        mean: m,
    };
    let errors = error_metrics(&da, &db, opts.epsilon)?;
    let flip = ldr_flip(
        &tonemap_ldr(&db, opts.exposure),
        &tonemap_ldr(&da, opts.exposure),
        opts.ppd,
    )?;
    let comparison = Comparison {
        a: side(a, pa, fa, ma),
        b: side(b, pb, fb, mb),
        width: da.width,
        height: da.height,
        ratio: ratios(ma, mb),
        blocks: k,
        grid,
        metrics: Metrics {
            errors,
            flip: flip.stats(opts.ppd),
            flip_exposure: opts.exposure,
        },
    };
    Ok(Compared {
        comparison,
        a: da,
        b: db,
        flip,
    })
}

/// Reads an input image, naming it in the error.
fn read_input(p: &Path, which: &str) -> Result<Image> {
    read_exr(p).with_context(|| format!("reading {which} = {}", p.display()))
}

/// Reads both files and compares them.
#[cfg(test)]
pub fn compare_files(a: &Path, b: &Path, k: u32) -> Result<Comparison> {
    let (ia, ib) = (read_input(a, "A")?, read_input(b, "B")?);
    compare_images(
        &ia,
        &ib,
        &a.display().to_string(),
        &b.display().to_string(),
        k,
    )
}

/// The FLIP map as a grey image (linear intensity = ΔE).
fn flip_image(m: &FlipMap) -> Image {
    let mut img = Image::new(m.width, m.height);
    for (p, &v) in img.data.iter_mut().zip(&m.values) {
        *p = [v; 3];
    }
    img
}

fn fmt3(v: Rgb64) -> String {
    format!("{:.5e} {:.5e} {:.5e}", v[0], v[1], v[2])
}

fn fmt_ratio(r: [Option<f64>; 3]) -> String {
    r.map(|x| x.map_or_else(|| "-".to_string(), |x| format!("{x:.4}")))
        .join(" ")
}

/// The text report, one line each.
pub fn text_lines(c: &Comparison) -> Vec<String> {
    let side = |n: &str, s: &Side| {
        let ds = if s.factor == [1, 1] {
            String::new()
        } else {
            format!(", box-downsampled {}x{}", s.factor[0], s.factor[1])
        };
        format!("{n}          {} ({}x{}{ds})", s.path, s.width, s.height)
    };
    let mut l = vec![
        side("A", &c.a),
        side("B", &c.b),
        format!("compared   at {}x{}, channels R G B", c.width, c.height),
        format!("mean A     {}", fmt3(c.a.mean)),
        format!("mean B     {}", fmt3(c.b.mean)),
        format!("ratio A/B  {}", fmt_ratio(c.ratio)),
        format!(
            "blocks     {0}x{0} (bx from the left, by from the top): mean A | mean B | A/B",
            c.blocks
        ),
    ];
    for b in &c.grid {
        l.push(format!(
            "  ({},{})  {} | {} | {}",
            b.bx,
            b.by,
            fmt3(b.a),
            fmt3(b.b),
            fmt_ratio(b.ratio)
        ));
    }
    let m = &c.metrics;
    let e = &m.errors;
    l.push("metrics    A against the reference B, per channel R G B | mean".into());
    l.push(format!(
        "  MSE      {} | {:.5e}",
        fmt3(e.mse.rgb),
        e.mse.all
    ));
    l.push(format!(
        "  relMSE   {} | {:.5e}  (ε = {})",
        fmt3(e.rel_mse.rgb),
        e.rel_mse.all,
        e.epsilon
    ));
    l.push(format!(
        "  MAE      {} | {:.5e}",
        fmt3(e.mae.rgb),
        e.mae.all
    ));
    l.push(format!(
        "  FLIP     mean {:.5}, quartiles {:.5} {:.5} {:.5}, max {:.5}  (LDR-FLIP, exposure {} stops, {} ppd)",
        m.flip.mean, m.flip.q1, m.flip.median, m.flip.q3, m.flip.max, m.flip_exposure, m.flip.ppd
    ));
    l
}

/// Checks what the arguments alone can tell (the caller reports a
/// failure as a usage error, exit code 2).
pub fn validate(args: &CompareArgs) -> Result<()> {
    if !(args.epsilon > 0.0 && args.epsilon.is_finite()) {
        bail!("--epsilon must be a positive number, got {}", args.epsilon);
    }
    if !(args.ppd > 0.0 && args.ppd.is_finite()) {
        bail!("--ppd must be a positive number, got {}", args.ppd);
    }
    let ext_is = |p: &Path, e: &str| p.extension().is_some_and(|x| x.eq_ignore_ascii_case(e));
    if args.diff.as_deref().is_some_and(|p| !ext_is(p, "exr")) {
        bail!("--diff must name a file ending in .exr");
    }
    if args.error_map.as_deref().is_some_and(|p| !ext_is(p, "png")) {
        bail!("--error-map must name a file ending in .png");
    }
    Ok(())
}

/// Runs the comparison (after [`validate`]).
pub fn run(args: &CompareArgs) -> Result<()> {
    let (ia, ib) = (read_input(&args.a, "A")?, read_input(&args.b, "B")?);
    let opts = MetricOptions {
        epsilon: args.epsilon,
        exposure: args.exposure,
        ppd: args.ppd,
    };
    let c = compare_images_with(
        &ia,
        &ib,
        &args.a.display().to_string(),
        &args.b.display().to_string(),
        args.blocks,
        opts,
    )?;
    if let Some(p) = &args.diff {
        mislab::image::write_exr(p, &mislab::metrics::difference(&c.a, &c.b)?)?;
    }
    if let Some(p) = &args.error_map {
        mislab::image::write_png_preview(p, &flip_image(&c.flip), 0.0)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&c.comparison)?);
    } else {
        for line in text_lines(&c.comparison) {
            println!("{line}");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A w × h image whose pixel (x, y) is (x, y, x + 10·y) + offset.
    fn ramp(w: u32, h: u32, offset: f32) -> Image {
        let mut img = Image::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f32, y as f32);
                img.data[(y * w + x) as usize] = [fx + offset, fy + offset, fx + 10.0 * fy];
            }
        }
        img
    }

    #[test]
    fn downsample_averages_boxes() {
        let img = ramp(6, 4, 0.0);
        let d = downsample(&img, 3, 2).unwrap();
        assert_eq!((d.width, d.height), (2, 2));
        // Box x in {0,1,2}, y in {0,1}: mean x = 1, mean y = 0.5.
        assert_eq!(d.get(0, 0), [1.0, 0.5, 6.0]);
        assert_eq!(d.get(1, 1), [4.0, 2.5, 29.0]);
        // The mean is preserved.
        assert_eq!(d.mean(), img.mean());
        assert!(downsample(&img, 4, 1).is_err());
        assert!(downsample(&img, 0, 1).is_err());
        assert_eq!(downsample(&img, 1, 1).unwrap(), img);
    }

    #[test]
    fn common_resolution_either_order_and_errors() {
        let (big, small) = (ramp(8, 6, 0.0), ramp(4, 3, 0.0));
        let (a, b, fa, fb) = common_resolution(&big, &small).unwrap();
        assert_eq!((a.width, a.height, fa, fb), (4, 3, [2, 2], [1, 1]));
        assert_eq!(b, small);
        let (a, b, fa, fb) = common_resolution(&small, &big).unwrap();
        assert_eq!((b.width, b.height, fa, fb), (4, 3, [1, 1], [2, 2]));
        assert_eq!(a, small);
        // Unequal factors per axis (another aspect ratio) are refused, as
        // are non-multiples.
        let e = format!(
            "{}",
            common_resolution(&ramp(8, 3, 0.0), &small).unwrap_err()
        );
        assert!(e.contains("2 horizontally and 1 vertically"), "{e}");
        let e = format!(
            "{}",
            common_resolution(&ramp(6, 6, 0.0), &small).unwrap_err()
        );
        assert!(e.contains("6x6") && e.contains("4x3"), "{e}");
        // Larger on one axis, smaller on the other.
        assert!(common_resolution(&ramp(8, 3, 0.0), &ramp(4, 6, 0.0)).is_err());
    }

    #[test]
    fn block_means_partition_the_image() {
        let img = ramp(7, 5, 0.0);
        let g = block_means(&img, 2).unwrap();
        assert_eq!(g.len(), 4);
        // Columns 0..3 and 3..7, rows 0..2 and 2..5.
        assert_eq!(g[0], [1.0, 0.5, 6.0]);
        assert_eq!(g[1], [4.5, 0.5, 9.5]);
        assert_eq!(g[2], [1.0, 3.0, 31.0]);
        assert_eq!(g[3], [4.5, 3.0, 34.5]);
        // One block is the image mean.
        assert_eq!(block_means(&img, 1).unwrap()[0], img.mean());
        assert!(block_means(&img, 0).is_err());
        assert!(block_means(&img, 6).is_err());
        assert_eq!(block_means(&img, 5).unwrap().len(), 25);
    }

    #[test]
    fn comparison_ratios_and_zero_denominators() {
        let mut a = ramp(8, 8, 1.0);
        for p in &mut a.data {
            *p = p.map(|v| 2.0 * v);
        }
        let mut b = downsample(&ramp(8, 8, 1.0), 2, 2).unwrap();
        b.data[0][2] = 0.0; // top-left pixel: B's third channel in block (0,0) is 0
        let c = compare_images(&a, &b, "a", "b", 4).unwrap();
        assert_eq!(
            (c.width, c.height, c.a.factor, c.b.factor),
            (4, 4, [2, 2], [1, 1])
        );
        for r in &c.ratio[..2] {
            assert!((r.unwrap() - 2.0).abs() < 1e-12);
        }
        assert_eq!(c.grid.len(), 16);
        assert_eq!((c.grid[5].bx, c.grid[5].by), (1, 1));
        assert!((c.grid[5].ratio[1].unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(c.grid[0].ratio[2], None, "0 denominator → no ratio");
        let text = text_lines(&c).join("\n");
        assert!(
            text.contains("box-downsampled 2x2") && text.contains(" -\n"),
            "{text}"
        );
        assert_eq!(text_lines(&c).len(), 7 + 16 + 5);
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["grid"][0]["ratio"][2], serde_json::Value::Null);
        assert_eq!(json["a"]["factor"], serde_json::json!([2, 2]));
        // Non-finite input is refused.
        b.data[3][1] = f32::NAN;
        let e = format!("{}", compare_images(&a, &b, "a", "b.exr", 4).unwrap_err());
        assert!(e.contains("b.exr") && e.contains("1 pixels"), "{e}");
        assert_eq!(ratio(1.0, 0.0), None);
        assert_eq!(ratio(0.0, 0.0), None);
    }

    #[test]
    fn files_round_trip_through_exr() {
        let dir = std::env::temp_dir().join(format!("mislab-compare-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (pa, pb) = (dir.join("a.exr"), dir.join("b.exr"));
        mislab::image::write_exr(&pa, &ramp(16, 16, 1.0)).unwrap();
        mislab::image::write_exr(&pb, &downsample(&ramp(16, 16, 1.0), 4, 4).unwrap()).unwrap();
        let c = compare_files(&pa, &pb, 2).unwrap();
        for r in c.ratio {
            assert!((r.unwrap() - 1.0).abs() < 1e-6);
        }
        let e = format!(
            "{:#}",
            compare_files(&dir.join("none.exr"), &pb, 2).unwrap_err()
        );
        assert!(e.contains("none.exr"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! Comparison of renders with an independent reference image (Tungsten's
//! or pbrt-v4's), shared by `tests/it/validation.rs` and
//! `tests/it/validation_pbrt.rs`: the reference's block means at the render's
//! resolution, their noise from the reference's own pixel noise, a
//! pixel-filter allowance, and the per-quantity test
//! |ours − ref| ≤ t·sqrt(SE_ours² + SE_ref²) + filter + extra allowance
//! over the K × K block means and the image mean.
//!
//! Uses the crate's `compare` module (the block arithmetic of `mislab
//! compare`, compiled in from `src/cli/compare.rs` by `main.rs`).

use mislab::image::Image;
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::common::{mean_se, sidak};
use crate::compare;

/// Blocks per side.
pub const K: u32 = 4;

/// How the reference's own noise is estimated, per block and channel:
/// from a per-pixel noise variance σ², block SE = 2·sqrt(mean σ² / N)
/// over its N pixels (the factor 2 allows for a filter footprint of up to
/// 2 × 2 pixels sharing each sample, i.e. variance up to 4× that of
/// independent pixels).
#[derive(Clone, Copy, Debug)]
pub enum Noise<'a> {
    /// σ² ≈ (p(x+2, y) − p(x, y))² / 2, pixels two apart so that a pixel
    /// filter of radius ≤ 1 px does not hide the noise. Edges and
    /// gradients only inflate it (an upper bound): right for a reference
    /// at high resolution, where edges are a small share of the pixels.
    TwoApart,
    /// Two independent renders `a`, `b` of ours at the reference's
    /// resolution: σ² ≈ (p − (a + b)/2 − e̅)² − (a − b)²/4 with e̅ the
    /// block's mean residual (the second term removes our renders' own
    /// noise, Var((a − b)/2) = Var((a + b)/2)). Unbiased for the
    /// reference's noise plus the within-block spread of any systematic
    /// difference (pixel filter at edges, spectral), which only inflates
    /// it. Unlike `TwoApart` it does not count a bright edge's contrast as
    /// noise, and it sees noise concentrated in a few pixels (a small
    /// directly visible light rendered with spectral sampling) where a
    /// robust estimator would not.
    Residual(&'a Image, &'a Image),
}

/// Per-pixel noise variance of pixel (x, y), channel c, of the reference
/// `r` in block `x0..x1` (`noise` says how; `e_mean` is the block's mean
/// residual for `Residual`). None where the estimator has no value.
fn pixel_variance(
    r: &Image,
    noise: Noise,
    x: u32,
    y: u32,
    x1: u32,
    c: usize,
    e_mean: f64,
) -> Option<f64> {
    let at = |img: &Image, x: u32, y: u32| img.get(x, y)[c] as f64;
    match noise {
        Noise::TwoApart => (x + 2 < x1).then(|| {
            let d = at(r, x + 2, y) - at(r, x, y);
            d * d / 2.0
        }),
        Noise::Residual(a, b) => {
            let e = at(r, x, y) - 0.5 * (at(a, x, y) + at(b, x, y)) - e_mean;
            let d = at(a, x, y) - at(b, x, y);
            Some(e * e - d * d / 4.0)
        }
    }
}

/// Standard errors of the k × k block means of the reference from its own
/// pixel noise, estimated as `noise` says.
fn reference_block_se(r: &Image, k: u32, noise: Noise) -> Vec<[f64; 3]> {
    if let Noise::Residual(a, b) = noise {
        for img in [a, b] {
            assert_eq!(
                (img.width, img.height),
                (r.width, r.height),
                "residual renders must be at the reference's resolution"
            );
        }
    }
    let (bw, bh) = (r.width / k, r.height / k);
    let mut out = Vec::new();
    for by in 0..k {
        for bx in 0..k {
            let (x0, x1) = (bx * bw, (bx + 1) * bw);
            let pixels =
                || (by * bh..(by + 1) * bh).flat_map(move |y| (x0..x1).map(move |x| (x, y)));
            let se = [0, 1, 2].map(|c| {
                let e_mean = match noise {
                    Noise::TwoApart => 0.0,
                    Noise::Residual(a, b) => mean_of(
                        &pixels()
                            .map(|(x, y)| {
                                (r.get(x, y)[c] - 0.5 * (a.get(x, y)[c] + b.get(x, y)[c])) as f64
                            })
                            .collect::<Vec<_>>(),
                    ),
                };
                let v: Vec<f64> = pixels()
                    .filter_map(|(x, y)| pixel_variance(r, noise, x, y, x1, c, e_mean))
                    .collect();
                2.0 * (mean_of(&v).max(0.0) / (bw * bh) as f64).sqrt()
            });
            out.push(se);
        }
    }
    out
}

/// The separable blur [a, 1 − 2a, a] (edges clamped): it adds variance
/// 2a px² per axis to a pixel filter's footprint.
pub fn blur3(r: &Image, a: f32) -> Image {
    let (w, h) = (r.width as i64, r.height as i64);
    let pass = |img: &Image, dx: i64, dy: i64| {
        let mut out = Image::new(img.width, img.height);
        for y in 0..h {
            for x in 0..w {
                let at =
                    |x: i64, y: i64| img.get(x.clamp(0, w - 1) as u32, y.clamp(0, h - 1) as u32);
                let (p, q, s) = (at(x - dx, y - dy), at(x, y), at(x + dx, y + dy));
                out.data[(y * w + x) as usize] =
                    [0, 1, 2].map(|i| a * p[i] + (1.0 - 2.0 * a) * q[i] + a * s[i]);
            }
        }
        out
    };
    pass(&pass(r, 1, 0), 0, 1)
}

/// The [¼, ½, ¼] blur (a tent of radius 1 px), variance ½ px², more than
/// the extra blur of Tungsten's or pbrt's usual pixel filters over a
/// 1-px box (≤ ¼ px²), so the change it makes to a block mean bounds the
/// pixel-filter difference.
fn tent_blur(r: &Image) -> Image {
    blur3(r, 0.25)
}

/// The reference's K² block means and the image mean (index K²), at the
/// render's resolution (`compare`'s downsampling), with their noise SE and
/// the pixel-filter allowance |blocks(reference) − blocks(blurred)|.
pub struct Reference {
    pub blocks: Vec<[f64; 3]>,
    pub se: Vec<[f64; 3]>,
    pub filter: Vec<[f64; 3]>,
}

/// Appends the image-mean entry (index K²) to K² per-block values:
/// `combine` maps the K² values of one channel to the image's.
fn with_image(mut v: Vec<[f64; 3]>, combine: impl Fn(&[f64]) -> f64) -> Vec<[f64; 3]> {
    let image = [0, 1, 2].map(|c| combine(&v.iter().map(|b| b[c]).collect::<Vec<_>>()));
    v.push(image);
    v
}

/// Mean of equal-sized blocks' values (the image mean of means, or the
/// image allowance from per-block allowances).
pub fn mean_of(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

impl Reference {
    /// `r` compared at `w × h` (its sides must be integer multiples), its
    /// noise estimated as `noise` says.
    pub fn new(r: &Image, w: u32, h: u32, noise: Noise) -> Reference {
        let small = compare::downsample(r, r.width / w, r.height / h).unwrap();
        let blocks = compare::block_means(&small, K).unwrap();
        let blurred = compare::block_means(&tent_blur(r), K).unwrap();
        let filter = blocks
            .iter()
            .zip(&blurred)
            .map(|(a, b)| [0, 1, 2].map(|c| (a[c] - b[c]).abs()))
            .collect();
        let m = (K * K) as f64;
        Reference {
            blocks: with_image(blocks, mean_of),
            // The image mean's SE: sqrt(Σ SE²) / K² over independent blocks.
            se: with_image(reference_block_se(r, K, noise), |v| {
                v.iter().map(|x| x * x).sum::<f64>().sqrt() / m
            }),
            filter: with_image(filter, mean_of),
        }
    }
}

/// Per-run block means and image mean (index K²) of `images`:
/// `out[q][run]`.
pub fn run_quantities(images: &[Image]) -> Vec<Vec<[f64; 3]>> {
    let n_blocks = (K * K) as usize;
    let mut ours = vec![Vec::with_capacity(images.len()); n_blocks + 1];
    for img in images {
        for (q, v) in compare::block_means(img, K).unwrap().iter().enumerate() {
            ours[q].push(*v);
        }
        ours[n_blocks].push(img.mean());
    }
    ours
}

/// Compares the quantities of R runs (`ours[q][run]`, from
/// [`run_quantities`]) with the reference. Each of the 3·(K² + 1)
/// quantities passes when |ours − ref| ≤ t·sqrt(SE_ours² + SE_ref²) +
/// filter + `allowance[q][c]`, with t the two-sided Student-t quantile
/// (R − 1 degrees of freedom) at family-wise level `alpha`, Šidák over all
/// quantities. Prints every ratio; returns the number that fail.
pub fn failures(
    tag: &str,
    ours: &[Vec<[f64; 3]>],
    r: &Reference,
    allowance: &[[f64; 3]],
    alpha: f64,
) -> usize {
    let n_blocks = (K * K) as usize;
    let runs = ours[0].len();
    let level = sidak(alpha, 3 * (n_blocks + 1));
    let t = StudentsT::new(0.0, 1.0, runs as f64 - 1.0)
        .unwrap()
        .inverse_cdf(1.0 - level / 2.0);
    let mut failures = 0;
    for q in 0..=n_blocks {
        let name = if q == n_blocks {
            "image".to_string()
        } else {
            format!("({},{})", q as u32 % K, q as u32 / K)
        };
        let mut line = format!("{tag} {name:>6}:");
        for c in 0..3 {
            let x: Vec<f64> = ours[q].iter().map(|v| v[c]).collect();
            let (mo, so) = mean_se(&x);
            let re = r.blocks[q][c];
            let extra = r.filter[q][c] + allowance[q][c];
            let bound = t * (so * so + r.se[q][c].powi(2)).sqrt() + extra;
            let ok = (mo - re).abs() <= bound;
            failures += usize::from(!ok);
            line += &format!(
                "  {:.4} (se {:.4}, ref se {:.4}, allow {:.4}, bound {:.4}){}",
                mo / re,
                so / re,
                r.se[q][c] / re,
                extra / re,
                bound / re,
                if ok { "" } else { " FAIL" }
            );
        }
        println!("{line}");
    }
    println!("{tag}: t quantile {t:.2} (R = {runs}, level {level:.2e}), {failures} failures");
    failures
}

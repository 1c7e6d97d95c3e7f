//! LDR-FLIP, NVIDIA's perceptual difference of two images as seen
//! alternately on a display (Andersson, Nilsson, Akenine-Möller, Oskarsson,
//! Åström, Fairchild, "FLIP: A Difference Evaluator for Alternating
//! Images", HPG 2020), implemented from the paper.
//!
//! Inputs are linear RGB in [0, 1], i.e. already tone-mapped for display
//! ([`tonemap_ldr`]: exposure, clamp); the per-pixel value ΔE ∈ [0, 1] is:
//! 1. both images to the opponent space YyCxCz (linearized CIELAB, D65:
//!    Yy = 116·Y/Yn − 16, Cx = 500(X/Xn − Y/Yn), Cz = 200(Y/Yn − Z/Zn));
//! 2. each channel convolved with its contrast sensitivity filter, a sum
//!    of Gaussians in visual degrees, S(x) = Σ a_k √(π/b_k) exp(−π²x²/b_k)
//!    (achromatic a = 1, b = 0.0047; red–green a = 1, b = 0.0053;
//!    blue–yellow a = (34.1, 13.5), b = (0.04, 0.025)), normalized to sum
//!    1 over its radius ⌈3·√(b_max/(2π²))·ppd⌉ pixels;
//! 3. back to linear RGB, clamped to [0, 1], to CIELAB, the Hunt
//!    adjustment (a*, b*) ← 0.01·L*·(a*, b*), and the HyAB distance
//!    |ΔL*| + √(Δa*² + Δb*²), raised to q_c = 0.7 and mapped to [0, 1]
//!    piecewise linearly: below p_c·c_max (p_c = 0.4) to [0, p_t]
//!    (p_t = 0.95), above it to [p_t, 1], where c_max^(1/q_c) is the HyAB
//!    distance of Hunt-adjusted green (0,1,0) and blue (0,0,1);
//! 4. features of the achromatic channel Y/Yn of the unfiltered images:
//!    edges |∇(G_σ ∗ Y)| and points |(∂²_x, ∂²_y)(G_σ ∗ Y)|, with
//!    σ = ½·0.082°·ppd and each derivative kernel's positive and negative
//!    weights normalized to sum to +1 and −1; ΔF = (max(Δedges, Δpoints)
//!    / √2)^q_f, q_f = 0.5;
//! 5. ΔE = ΔE_colour^(1 − ΔF).
//!
//! Borders are handled by clamping to the edge pixel. `ppd` is pixels per
//! degree of visual angle; the paper's default, 67.02, is a 0.7 m wide
//! 3840-pixel monitor seen from 0.7 m.

use anyhow::{bail, Result};
use serde::Serialize;

use crate::image::Image;

/// The paper's default pixels per degree (0.7 m, 3840 px on 0.7 m).
pub const DEFAULT_PPD: f64 = 67.0206;

const QC: f32 = 0.7;
const QF: f32 = 0.5;
const PC: f32 = 0.4;
const PT: f32 = 0.95;
/// Feature width in degrees (edges and points).
const FEATURE_WIDTH: f64 = 0.082;

/// linear sRGB → XYZ (D65).
const RGB_TO_XYZ: [[f32; 3]; 3] = [
    [0.412_456_4, 0.357_576_1, 0.180_437_5],
    [0.212_672_9, 0.715_152_2, 0.072_175],
    [0.019_333_9, 0.119_192, 0.950_304_1],
];
/// XYZ → linear sRGB (D65).
const XYZ_TO_RGB: [[f32; 3]; 3] = [
    [3.240_454_2, -1.537_138_5, -0.498_531_4],
    [-0.969_266, 1.876_010_8, 0.041_556],
    [0.055_643_4, -0.204_025_9, 1.057_225_2],
];

fn mul(m: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

/// The D65 white (Xn, Yn, Zn): XYZ of linear RGB (1, 1, 1).
fn white() -> [f32; 3] {
    mul(&RGB_TO_XYZ, [1.0; 3])
}

fn rgb_to_ycxcz(rgb: [f32; 3]) -> [f32; 3] {
    let n = white();
    let [x, y, z] = mul(&RGB_TO_XYZ, rgb);
    let (x, y, z) = (x / n[0], y / n[1], z / n[2]);
    [116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)]
}

fn ycxcz_to_rgb(c: [f32; 3]) -> [f32; 3] {
    let n = white();
    let y = (c[0] + 16.0) / 116.0;
    let x = c[1] / 500.0 + y;
    let z = y - c[2] / 200.0;
    mul(&XYZ_TO_RGB, [x * n[0], y * n[1], z * n[2]])
}

/// CIELAB (D65) of linear RGB, then the Hunt adjustment of a*, b*.
fn hunt_lab(rgb: [f32; 3]) -> [f32; 3] {
    let n = white();
    let xyz = mul(&RGB_TO_XYZ, rgb);
    let d = 6.0f32 / 29.0;
    let f = |t: f32| {
        if t > d * d * d {
            t.cbrt()
        } else {
            t / (3.0 * d * d) + 4.0 / 29.0
        }
    };
    let [fx, fy, fz] = [0, 1, 2].map(|k| f(xyz[k] / n[k]));
    let l = 116.0 * fy - 16.0;
    let (a, b) = (500.0 * (fx - fy), 200.0 * (fy - fz));
    [l, 0.01 * l * a, 0.01 * l * b]
}

fn hyab(p: [f32; 3], q: [f32; 3]) -> f32 {
    (p[0] - q[0]).abs() + ((p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
}

/// A single-channel image, row-major.
struct Plane {
    w: usize,
    h: usize,
    v: Vec<f32>,
}

impl Plane {
    /// Separable convolution with odd-length kernels `kx` (along x) and
    /// `ky` (along y), clamping coordinates to the border.
    fn convolve(&self, kx: &[f32], ky: &[f32]) -> Plane {
        let (w, h) = (self.w, self.h);
        let (rx, ry) = (kx.len() / 2, ky.len() / 2);
        let mut tmp = vec![0.0f32; w * h];
        for y in 0..h {
            let row = &self.v[y * w..(y + 1) * w];
            for x in 0..w {
                let mut s = 0.0;
                for (k, &wk) in kx.iter().enumerate() {
                    let xi = (x + k).saturating_sub(rx).min(w - 1);
                    s += wk * row[xi];
                }
                tmp[y * w + x] = s;
            }
        }
        let mut out = vec![0.0f32; w * h];
        for y in 0..h {
            for (k, &wk) in ky.iter().enumerate() {
                let yi = (y + k).saturating_sub(ry).min(h - 1);
                let src = &tmp[yi * w..(yi + 1) * w];
                for (o, &s) in out[y * w..(y + 1) * w].iter_mut().zip(src) {
                    *o += wk * s;
                }
            }
        }
        Plane { w, h, v: out }
    }
}

/// 1-D Gaussian exp(−π²x²/b) at pixel offsets −r..=r (x = offset/ppd
/// degrees), normalized to sum 1; also returns its unnormalized sum.
fn csf_gaussian(b: f64, r: usize, ppd: f64) -> (Vec<f32>, f64) {
    let g: Vec<f64> = (0..=2 * r)
        .map(|i| {
            let x = (i as f64 - r as f64) / ppd;
            (-std::f64::consts::PI.powi(2) * x * x / b).exp()
        })
        .collect();
    let s: f64 = g.iter().sum();
    (g.iter().map(|v| (v / s) as f32).collect(), s)
}

/// The contrast sensitivity filter of one channel, as a list of
/// (weight, separable normalized 1-D Gaussian) whose weights sum to 1.
fn csf_filter(terms: &[(f64, f64)], ppd: f64) -> Vec<(f32, Vec<f32>)> {
    let b_max = terms.iter().map(|t| t.1).fold(0.0, f64::max);
    let r = (3.0 * (b_max / (2.0 * std::f64::consts::PI.powi(2))).sqrt() * ppd).ceil() as usize;
    // 2-D term a √(π/b) exp(−π²(x² + y²)/b) = a √(π/b) g(x) g(y): its sum
    // over the square is a √(π/b) s², s the 1-D sum.
    let parts: Vec<(f64, Vec<f32>)> = terms
        .iter()
        .map(|&(a, b)| {
            let (g, s) = csf_gaussian(b, r, ppd);
            (a * (std::f64::consts::PI / b).sqrt() * s * s, g)
        })
        .collect();
    let total: f64 = parts.iter().map(|p| p.0).sum();
    parts
        .into_iter()
        .map(|(m, g)| ((m / total) as f32, g))
        .collect()
}

/// Filters `p` with a CSF filter (sum of separable Gaussians).
fn apply_csf(p: &Plane, filter: &[(f32, Vec<f32>)]) -> Plane {
    let mut out = Plane {
        w: p.w,
        h: p.h,
        v: vec![0.0; p.v.len()],
    };
    for (wt, g) in filter {
        let c = p.convolve(g, g);
        for (o, v) in out.v.iter_mut().zip(&c.v) {
            *o += wt * v;
        }
    }
    out
}

/// Scales the positive weights of `k` to sum to 1 and the negative ones to −1.
fn normalize_signed(k: &mut [f32]) {
    let pos: f32 = k.iter().filter(|v| **v > 0.0).sum();
    let neg: f32 = -k.iter().filter(|v| **v < 0.0).sum::<f32>();
    for v in k.iter_mut() {
        *v /= if *v > 0.0 {
            pos
        } else {
            neg.max(f32::MIN_POSITIVE)
        };
    }
}

/// The feature kernels at σ = ½·0.082°·ppd: the Gaussian (sum 1), its
/// first derivative and its second derivative (each ±1 normalized).
fn feature_kernels(ppd: f64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let sigma = 0.5 * FEATURE_WIDTH * ppd;
    let r = (3.0 * sigma).ceil() as i64;
    let xs: Vec<f64> = (-r..=r).map(|x| x as f64).collect();
    let g = |x: f64| (-x * x / (2.0 * sigma * sigma)).exp();
    let s: f64 = xs.iter().map(|&x| g(x)).sum();
    let gauss: Vec<f32> = xs.iter().map(|&x| (g(x) / s) as f32).collect();
    let mut d1: Vec<f32> = xs.iter().map(|&x| (-x * g(x)) as f32).collect();
    let mut d2: Vec<f32> = xs
        .iter()
        .map(|&x| ((x * x / (sigma * sigma) - 1.0) * g(x)) as f32)
        .collect();
    normalize_signed(&mut d1);
    normalize_signed(&mut d2);
    (gauss, d1, d2)
}

/// Edge and point magnitudes of the achromatic plane `y`.
fn features(y: &Plane, ppd: f64) -> (Vec<f32>, Vec<f32>) {
    let (g, d1, d2) = feature_kernels(ppd);
    let (ex, ey) = (y.convolve(&d1, &g), y.convolve(&g, &d1));
    let (px, py) = (y.convolve(&d2, &g), y.convolve(&g, &d2));
    let mag = |a: &Plane, b: &Plane| -> Vec<f32> {
        a.v.iter()
            .zip(&b.v)
            .map(|(x, y)| (x * x + y * y).sqrt())
            .collect()
    };
    (mag(&ex, &ey), mag(&px, &py))
}

/// Linear RGB for display: each channel scaled by 2^stops and clamped to
/// [0, 1] (the PNG preview's tone mapping before its sRGB curve).
pub fn tonemap_ldr(img: &Image, stops: f32) -> Image {
    let s = 2f32.powf(stops);
    let mut out = img.clone();
    for p in &mut out.data {
        *p = p.map(|c| {
            if c.is_finite() {
                (c * s).clamp(0.0, 1.0)
            } else {
                1.0
            }
        });
    }
    out
}

/// The per-pixel FLIP values of one comparison.
#[derive(Clone, Debug)]
pub struct FlipMap {
    pub width: u32,
    pub height: u32,
    /// ΔE ∈ [0, 1] per pixel, row-major.
    pub values: Vec<f32>,
}

/// Summary of a FLIP map: mean (the usual single figure), quartiles, max.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct FlipStats {
    pub mean: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub max: f64,
    /// Pixels per degree the filters were built for.
    pub ppd: f64,
}

impl FlipMap {
    pub fn stats(&self, ppd: f64) -> FlipStats {
        let mut v = self.values.clone();
        v.sort_by(f32::total_cmp);
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize] as f64;
        FlipStats {
            mean: v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64,
            q1: q(0.25),
            median: q(0.5),
            q3: q(0.75),
            max: q(1.0),
            ppd,
        }
    }
}

/// LDR-FLIP of `test` against `reference`, both linear RGB in [0, 1]
/// (values outside are clamped), at `ppd` pixels per degree.
pub fn ldr_flip(reference: &Image, test: &Image, ppd: f64) -> Result<FlipMap> {
    super::check_same_size(reference, test)?;
    if !(ppd > 0.0 && ppd.is_finite()) {
        bail!("FLIP needs a positive pixels-per-degree, got {ppd}");
    }
    let (w, h) = (reference.width as usize, reference.height as usize);
    let filters = [
        csf_filter(&[(1.0, 0.0047)], ppd),
        csf_filter(&[(1.0, 0.0053)], ppd),
        csf_filter(&[(34.1, 0.04), (13.5, 0.025)], ppd),
    ];
    // Per image: the filtered colour in Hunt-adjusted CIELAB, and the
    // achromatic plane Y/Yn for the features.
    let prepare = |img: &Image| {
        let opp: Vec<[f32; 3]> = img
            .data
            .iter()
            .map(|p| rgb_to_ycxcz(p.map(|c| c.clamp(0.0, 1.0))))
            .collect();
        let planes: Vec<Plane> = (0..3)
            .map(|c| {
                let p = Plane {
                    w,
                    h,
                    v: opp.iter().map(|o| o[c]).collect(),
                };
                apply_csf(&p, &filters[c])
            })
            .collect();
        let lab: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let rgb = ycxcz_to_rgb([planes[0].v[i], planes[1].v[i], planes[2].v[i]]);
                hunt_lab(rgb.map(|c| c.clamp(0.0, 1.0)))
            })
            .collect();
        let y = Plane {
            w,
            h,
            v: opp.iter().map(|o| (o[0] + 16.0) / 116.0).collect(),
        };
        (lab, features(&y, ppd))
    };
    let (lab_r, (edge_r, point_r)) = prepare(reference);
    let (lab_t, (edge_t, point_t)) = prepare(test);
    let c_max = hyab(hunt_lab([0.0, 1.0, 0.0]), hunt_lab([0.0, 0.0, 1.0])).powf(QC);
    let values = (0..w * h)
        .map(|i| {
            let dc = hyab(lab_r[i], lab_t[i]).powf(QC);
            let dc = if dc < PC * c_max {
                PT / (PC * c_max) * dc
            } else {
                PT + (dc - PC * c_max) / (c_max - PC * c_max) * (1.0 - PT)
            };
            let df = (edge_r[i] - edge_t[i])
                .abs()
                .max((point_r[i] - point_t[i]).abs());
            let df = (df / std::f32::consts::SQRT_2).powf(QF);
            dc.clamp(0.0, 1.0).powf(1.0 - df)
        })
        .collect();
    Ok(FlipMap {
        width: reference.width,
        height: reference.height,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::super::constant;
    use super::*;

    #[test]
    fn colour_spaces_round_trip_and_white_is_neutral() {
        for rgb in [[0.2, 0.5, 0.9], [1.0, 0.0, 0.0], [0.0; 3]] {
            let back = ycxcz_to_rgb(rgb_to_ycxcz(rgb));
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() < 1e-5, "{rgb:?} {back:?}");
            }
        }
        let w = rgb_to_ycxcz([1.0; 3]);
        assert!((w[0] - 100.0).abs() < 1e-4 && w[1].abs() < 1e-4 && w[2].abs() < 1e-4);
        let l = hunt_lab([1.0; 3]);
        assert!((l[0] - 100.0).abs() < 1e-3 && l[1].abs() < 1e-3, "{l:?}");
    }

    #[test]
    fn kernels_are_normalized() {
        for f in [
            csf_filter(&[(1.0, 0.0047)], DEFAULT_PPD),
            csf_filter(&[(34.1, 0.04), (13.5, 0.025)], DEFAULT_PPD),
        ] {
            let total: f32 = f.iter().map(|(w, _)| w).sum();
            assert!((total - 1.0).abs() < 1e-6);
            for (_, g) in &f {
                assert!((g.iter().sum::<f32>() - 1.0).abs() < 1e-5);
                assert_eq!(g.len() % 2, 1);
            }
        }
        let (g, d1, d2) = feature_kernels(DEFAULT_PPD);
        assert_eq!(g.len(), 2 * 9 + 1, "σ = 2.75 px → radius 9");
        for d in [&d1, &d2] {
            let pos: f32 = d.iter().filter(|v| **v > 0.0).sum();
            let neg: f32 = d.iter().filter(|v| **v < 0.0).sum();
            assert!((pos - 1.0).abs() < 1e-5 && (neg + 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn identical_images_give_zero_and_black_against_white_is_large() {
        let mut img = constant(24, 16, [0.1, 0.4, 0.8]);
        img.data[100] = [1.0, 0.0, 0.0];
        let same = ldr_flip(&img, &img, DEFAULT_PPD)
            .unwrap()
            .stats(DEFAULT_PPD);
        assert_eq!((same.mean, same.max), (0.0, 0.0));
        let bw = ldr_flip(
            &constant(16, 16, [0.0; 3]),
            &constant(16, 16, [1.0; 3]),
            DEFAULT_PPD,
        )
        .unwrap()
        .stats(DEFAULT_PPD);
        // constant images: no features, ΔE = the mapped HyAB of black and
        // white, |ΔL*| = 100, above p_c·c_max
        assert!(bw.mean > 0.95 && bw.mean <= 1.0, "{bw:?}");
        assert!((bw.max - bw.mean).abs() < 1e-6 && (bw.q1 - bw.mean).abs() < 1e-6);
    }

    #[test]
    fn a_larger_difference_scores_higher_and_features_count() {
        let base = constant(32, 32, [0.5; 3]);
        let score = |v: f32| {
            ldr_flip(&base, &constant(32, 32, [v; 3]), DEFAULT_PPD)
                .unwrap()
                .stats(DEFAULT_PPD)
                .mean
        };
        let (s1, s2, s3) = (score(0.52), score(0.6), score(0.8));
        assert!(0.0 < s1 && s1 < s2 && s2 < s3, "{s1} {s2} {s3}");
        // A thin line missing from the test image: high error on the line
        // (an edge and point feature difference), none far from it.
        let mut line = base.clone();
        for y in 0..32 {
            line.data[y * 32 + 16] = [0.0; 3];
        }
        let m = ldr_flip(&line, &base, DEFAULT_PPD).unwrap();
        let on = m.values[10 * 32 + 16];
        let far = m.values[10 * 32 + 2];
        assert!(on > 0.3 && far < 0.05 * on, "on {on}, far {far}");
        // and the map is symmetric in which image is the reference
        let m2 = ldr_flip(&base, &line, DEFAULT_PPD).unwrap();
        assert!((m2.values[10 * 32 + 16] - on).abs() < 1e-5);
    }

    /// The reference implementation on a synthetic pair: NVIDIA's
    /// `flip-evaluator` 1.7 (Python, `evaluate(ref, test, "LDR",
    /// inputsRGB=False, parameters={"ppd": 67.0206})`) gives a mean of
    /// 0.195775 and 0.227364, 0.763211, 0 at pixels (5,5), (28,18),
    /// (50,40) of this 64×48 pattern.
    #[test]
    fn agrees_with_the_reference_implementation() {
        let (w, h) = (64u32, 48u32);
        let (mut r, mut t) = (Image::new(w, h), Image::new(w, h));
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64, y as f64);
                let p = [
                    fx / (w - 1) as f64 * 0.9,
                    fy / (h - 1) as f64 * 0.9,
                    0.45 * (1.0 + (fx * 0.4).sin() * (fy * 0.3).cos()),
                ]
                .map(|v| v as f32);
                let mut q = if x < 32 { p.map(|v| 0.85 * v) } else { p };
                if (20..36).contains(&x) && (10..26).contains(&y) {
                    q = [0.8, 0.2, 0.1];
                }
                r.data[(y * w + x) as usize] = p;
                t.data[(y * w + x) as usize] = q;
            }
        }
        let m = ldr_flip(&r, &t, DEFAULT_PPD).unwrap();
        let s = m.stats(DEFAULT_PPD);
        let at = |x: u32, y: u32| m.values[(y * w + x) as usize];
        println!(
            "mean {} (5,5) {} (28,18) {} (50,40) {}",
            s.mean,
            at(5, 5),
            at(28, 18),
            at(50, 40)
        );
        // measured here: 0.195780, 0.227365, 0.763230 (the colour matrices
        // differ from the reference's in the 4th digit)
        assert!((s.mean - 0.195775).abs() < 1e-4, "mean {}", s.mean);
        assert!((at(5, 5) - 0.227364).abs() < 1e-4);
        assert!((at(28, 18) - 0.763211).abs() < 1e-4);
        assert_eq!(at(50, 40), 0.0);
    }

    #[test]
    fn tonemap_clamps_and_scales() {
        let img = constant(2, 2, [0.25, 2.0, -1.0]);
        assert_eq!(tonemap_ldr(&img, 1.0).get(0, 0), [0.5, 1.0, 0.0]);
    }
}

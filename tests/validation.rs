//! Validation of the pbrt-v4 loader on the shared scenes:
//! (a) the three shared scenes load and render; (b) the Cornell box loaded
//! from `scene-v4.pbrt` and the built-in `cornell` agree statistically;
//! (c) the Cornell box agrees coarsely with Tungsten's independent render
//! `cornell-box/TungstenRender.exr` (image mean and 4 × 4 block means).
//!
//! Every test is skipped (with a message, not a failure) when the shared
//! folder (`MISLAB_SCENES`, else `../shared/scenes`) is absent. Seeds are
//! fixed; significance levels are stated where they are used; each
//! statistical test has a negative control (the built-in scene with its
//! light radiance scaled by 1.05) that the same machinery must reject.
//!
//! The block arithmetic (box downsampling, block means) is that of `mislab
//! compare`, compiled in from `src/cli/compare.rs`.

mod common;
#[allow(dead_code)]
#[path = "../src/cli/compare.rs"]
mod compare;

use std::path::PathBuf;

use common::{mean_se, sidak};
use mislab::image::{read_exr, Image};
use mislab::light::Lights;
use mislab::scene::builtin::builtin;
use mislab::scene::pbrt::{load, scenes_dir};
use mislab::scene::Scene;
use mislab::transport::{render, Estimator, RenderSettings};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Family-wise significance level of each statistical test below.
const ALPHA: f64 = 0.01;
/// Effectively unbounded path length (Tungsten's reference used no limit;
/// at the box's albedo ≤ 0.73 a path of 64 vertices carries < 1e-8).
const MAX_VERTICES: u32 = 64;

/// The shared scenes folder, or None (and a message) when it is absent.
fn shared() -> Option<PathBuf> {
    let d = scenes_dir().filter(|d| d.join("cornell-box/scene-v4.pbrt").is_file());
    if d.is_none() {
        println!("skipped: shared scenes not found (set MISLAB_SCENES or add ../shared/scenes)");
    }
    d
}

fn balance() -> Estimator {
    Estimator::parse("balance").unwrap()
}

/// Image of one render of `scene` at `spp`, seed `seed`.
fn render_image(scene: &Scene, spp: u32, seed: u64) -> Image {
    let settings = RenderSettings::new(spp, MAX_VERTICES, seed);
    let out = render(scene, &balance(), &settings, &|_| {});
    assert_eq!(out.nonfinite, 0, "{}: non-finite samples", scene.name);
    out.image
}

/// The Cornell box as loaded from the shared pbrt file, at `w × w`.
fn pbrt_cornell(dir: &std::path::Path, w: u32) -> Scene {
    let mut s = load(&dir.join("cornell-box/scene-v4.pbrt")).unwrap();
    s.camera = s.camera.with_resolution(w, w);
    s
}

/// The built-in `cornell` at `w × w`.
fn builtin_cornell(w: u32) -> Scene {
    let mut s = builtin("cornell").unwrap();
    s.camera = s.camera.with_resolution(w, w);
    s
}

/// `s` with every light's radiance × `scale` (the negative controls).
fn scale_lights(mut s: Scene, scale: f32) -> Scene {
    let mut lights = s.lights.lights.clone();
    for l in &mut lights {
        l.radiance *= scale;
    }
    s.lights = Lights::new(lights).unwrap();
    s
}

#[test]
fn shared_scenes_load_and_render() {
    let Some(dir) = shared() else { return };
    for name in ["cornell-box", "veach-mis", "veach-bidir"] {
        let mut s =
            load(&dir.join(name).join("scene-v4.pbrt")).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        println!("{}", s.summary());
        assert!(
            !s.shapes.is_empty() && !s.lights.lights.is_empty(),
            "{name}"
        );
        s.camera = s.camera.with_resolution(8, 8);
        let img = render_image(&s, 2, 1);
        let m = img.mean();
        println!("  8x8, 2 spp: mean {m:.4?}");
        assert!(m.iter().all(|&c| c > 0.0 && c.is_finite()), "{name}: {m:?}");
    }
}

/// Welch's two-sample t-test of equal means; returns (t, two-sided p).
/// Two samples without spread pass only if their means are equal.
fn welch(x: &[f64], y: &[f64]) -> (f64, f64) {
    let (mx, sx) = mean_se(x);
    let (my, sy) = mean_se(y);
    let v = sx * sx + sy * sy;
    if v == 0.0 {
        return if mx == my {
            (0.0, 1.0)
        } else {
            (f64::INFINITY, 0.0)
        };
    }
    let t = (mx - my) / v.sqrt();
    // Welch–Satterthwaite degrees of freedom.
    let (nx, ny) = (x.len() as f64, y.len() as f64);
    let df = v * v / (sx.powi(4) / (nx - 1.0) + sy.powi(4) / (ny - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).unwrap();
    (t, 2.0 * (1.0 - dist.cdf(t.abs())))
}

/// Per-channel image means of `runs` renders with seeds `seed0 + r`.
fn channel_means(scene: &Scene, spp: u32, seed0: u64, runs: u64) -> [Vec<f64>; 3] {
    let mut out: [Vec<f64>; 3] = Default::default();
    for r in 0..runs {
        let m = render_image(scene, spp, seed0 + r).mean();
        for c in 0..3 {
            out[c].push(m[c]);
        }
    }
    out
}

/// Whether the Welch tests of the three channels all pass at family-wise
/// α = 0.01 (Šidák over the 3 channels); prints t and p.
fn welch_passes(tag: &str, a: &[Vec<f64>; 3], b: &[Vec<f64>; 3]) -> bool {
    let level = sidak(ALPHA, 3);
    let mut ok = true;
    for c in 0..3 {
        let (t, p) = welch(&a[c], &b[c]);
        let (ma, sa) = mean_se(&a[c]);
        let (mb, sb) = mean_se(&b[c]);
        println!(
            "{tag} ch{c}: {ma:.5}±{sa:.5} vs {mb:.5}±{sb:.5}  t {t:+.2}  p {p:.3e} (level {level:.2e})"
        );
        ok &= p > level;
    }
    ok
}

#[test]
fn pbrt_cornell_matches_builtin_cornell() {
    let Some(dir) = shared() else { return };
    // 16 × 16, 16 spp, R = 8 renders per scene; disjoint seeds so that the
    // two samples are independent.
    const W: u32 = 16;
    const SPP: u32 = 16;
    const RUNS: u64 = 8;
    let f = channel_means(&pbrt_cornell(&dir, W), SPP, 100, RUNS);
    let b = channel_means(&builtin_cornell(W), SPP, 200, RUNS);
    assert!(welch_passes("pbrt vs built-in", &f, &b));
    // Negative control: the built-in light 5% brighter must be rejected.
    let b5 = channel_means(&scale_lights(builtin_cornell(W), 1.05), SPP, 200, RUNS);
    assert!(
        !welch_passes("pbrt vs built-in, light x1.05", &f, &b5),
        "a 5% brighter light was not detected"
    );
}

/// Tungsten's reference, 1024 × 1024 linear RGB.
fn tungsten(dir: &std::path::Path) -> Image {
    read_exr(&dir.join("cornell-box/TungstenRender.exr")).unwrap()
}

/// Standard errors of the k × k block means of the reference from its own
/// noise: per block, the pixel variance is estimated from differences of
/// pixels two apart, σ² ≈ mean((p(x+2, y) − p(x, y))²) / 2 (two apart so
/// that a pixel filter of radius ≤ 1 px, which makes neighbours share
/// samples, does not hide the noise; edges and gradients only inflate the
/// estimate), and SE = 2·sqrt(σ² / N): the factor 2 allows for a filter
/// footprint of up to 2 × 2 pixels sharing each sample (variance up to 4×
/// that of independent pixels).
fn reference_block_se(r: &Image, k: u32) -> Vec<[f64; 3]> {
    let (bw, bh) = (r.width / k, r.height / k);
    let mut out = Vec::new();
    for by in 0..k {
        for bx in 0..k {
            let mut s = [0.0f64; 3];
            let mut n = 0.0;
            for y in by * bh..(by + 1) * bh {
                for x in bx * bw..(bx + 1) * bw - 2 {
                    let (p, q) = (r.get(x, y), r.get(x + 2, y));
                    for c in 0..3 {
                        let d = (q[c] - p[c]) as f64;
                        s[c] += d * d;
                    }
                    n += 1.0;
                }
            }
            let pixels = (bw * bh) as f64;
            out.push(s.map(|v| 2.0 * (v / n / 2.0 / pixels).sqrt()));
        }
    }
    out
}

/// The separable [¼, ½, ¼] blur (a tent of radius 1 px; edges clamped).
/// Its variance, ½ px², exceeds the extra blur of Tungsten's or pbrt's
/// usual pixel filters over a 1-px box (≤ ¼ px²), so the change it makes
/// to a block mean bounds the pixel-filter difference.
fn tent_blur(r: &Image) -> Image {
    let (w, h) = (r.width as i64, r.height as i64);
    let pass = |img: &Image, dx: i64, dy: i64| {
        let mut out = Image::new(img.width, img.height);
        for y in 0..h {
            for x in 0..w {
                let at =
                    |x: i64, y: i64| img.get(x.clamp(0, w - 1) as u32, y.clamp(0, h - 1) as u32);
                let (a, b, c) = (at(x - dx, y - dy), at(x, y), at(x + dx, y + dy));
                out.data[(y * w + x) as usize] =
                    [0, 1, 2].map(|i| 0.25 * a[i] + 0.5 * b[i] + 0.25 * c[i]);
            }
        }
        out
    };
    pass(&pass(r, 1, 0), 0, 1)
}

/// Per-block and image-mean quantities of the reference: block means at
/// the render's resolution (`compare`'s downsampling), their noise SE and
/// the pixel-filter allowance |blocks(reference) − blocks(blurred)|.
struct Reference {
    blocks: Vec<[f64; 3]>,
    se: Vec<[f64; 3]>,
    filter: Vec<[f64; 3]>,
}

const K: u32 = 4;

fn reference(dir: &std::path::Path, w: u32) -> Reference {
    let r = tungsten(dir);
    let f = r.width / w;
    let small = compare::downsample(&r, f, f).unwrap();
    let blocks = compare::block_means(&small, K).unwrap();
    let blurred = compare::block_means(&tent_blur(&r), K).unwrap();
    let filter = blocks
        .iter()
        .zip(&blurred)
        .map(|(a, b)| [0, 1, 2].map(|c| (a[c] - b[c]).abs()))
        .collect();
    Reference {
        blocks,
        se: reference_block_se(&r, K),
        filter,
    }
}

/// Compares the block means of `runs` renders of `scene` (R = `runs`,
/// seeds 1..=R) with the reference, plus the image mean (the mean of the
/// equal-sized blocks). Each of the 3·(K² + 1) quantities passes when
/// |ours − ref| ≤ t·sqrt(SE_ours² + SE_ref²) + filter allowance, with t
/// the two-sided Student-t quantile (R − 1 degrees of freedom) at level
/// α = 0.01 family-wise, Šidák over all quantities. Returns the number of
/// quantities that fail.
fn tungsten_failures(tag: &str, scene: &Scene, r: &Reference, spp: u32, runs: u64) -> usize {
    let n_blocks = (K * K) as usize;
    let mut ours = vec![vec![[0.0f64; 3]; runs as usize]; n_blocks + 1];
    for run in 0..runs {
        let img = render_image(scene, spp, 1 + run);
        let b = compare::block_means(&img, K).unwrap();
        for (q, v) in b.iter().enumerate() {
            ours[q][run as usize] = *v;
        }
        ours[n_blocks][run as usize] = img.mean();
    }
    let m = n_blocks as f64;
    let sum_sq = |v: &[[f64; 3]], c: usize| v.iter().map(|x| x[c] * x[c]).sum::<f64>();
    let mut reference = r.blocks.clone();
    reference.push([0, 1, 2].map(|c| r.blocks.iter().map(|b| b[c]).sum::<f64>() / m));
    let mut ref_se = r.se.clone();
    ref_se.push([0, 1, 2].map(|c| sum_sq(&r.se, c).sqrt() / m));
    let mut filter = r.filter.clone();
    filter.push([0, 1, 2].map(|c| r.filter.iter().map(|b| b[c]).sum::<f64>() / m));

    let level = sidak(ALPHA, 3 * (n_blocks + 1));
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
            let re = reference[q][c];
            let bound = t * (so * so + ref_se[q][c].powi(2)).sqrt() + filter[q][c];
            let ok = (mo - re).abs() <= bound;
            failures += usize::from(!ok);
            line += &format!(
                "  {:.4} (se {:.4}, ref se {:.4}, filter {:.0e}, bound {:.4}){}",
                mo / re,
                so / re,
                ref_se[q][c] / re,
                filter[q][c] / re,
                bound / re,
                if ok { "" } else { " FAIL" }
            );
        }
        println!("{line}");
    }
    println!("{tag}: t quantile {t:.2} (R = {runs}, level {level:.2e}), {failures} failures");
    failures
}

#[test]
fn cornell_agrees_with_tungsten_reference() {
    let Some(dir) = shared() else { return };
    // 32 × 32 (reference box-downsampled by 32), 32 spp, R = 8 renders.
    const W: u32 = 32;
    const SPP: u32 = 32;
    const RUNS: u64 = 8;
    let r = reference(&dir, W);
    assert_eq!(
        tungsten_failures("pbrt", &pbrt_cornell(&dir, W), &r, SPP, RUNS),
        0
    );
    // Negative control: the light 5% brighter must fail somewhere.
    let bright = scale_lights(pbrt_cornell(&dir, W), 1.05);
    assert!(tungsten_failures("x1.05", &bright, &r, SPP, RUNS) > 0);
}

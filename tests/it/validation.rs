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

use crate::common;
use crate::common::reference;

use std::path::PathBuf;

use common::{mean_se, sidak, welch};
use mislab::image::{read_exr, Image};
use mislab::light::Lights;
use mislab::scene::builtin::builtin;
use mislab::scene::pbrt::{load, scenes_dir};
use mislab::scene::Scene;
use mislab::transport::{render, Estimator, RenderSettings};
use reference::{run_quantities, Noise, Reference};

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
    s.lights = Lights::new(lights, Vec::new()).unwrap();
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

/// Compares `runs` renders of `scene` (seeds 1..=R) with the reference
/// (`reference::failures`, no extra allowance; α = 0.01 family-wise).
fn tungsten_failures(tag: &str, scene: &Scene, r: &Reference, spp: u32, runs: u64) -> usize {
    let images: Vec<Image> = (0..runs)
        .map(|run| render_image(scene, spp, 1 + run))
        .collect();
    let none = vec![[0.0; 3]; r.blocks.len()];
    reference::failures(tag, &run_quantities(&images), r, &none, ALPHA)
}

#[test]
fn cornell_agrees_with_tungsten_reference() {
    let Some(dir) = shared() else { return };
    // 32 × 32 (reference box-downsampled by 32), 32 spp, R = 8 renders.
    const W: u32 = 32;
    const SPP: u32 = 32;
    const RUNS: u64 = 8;
    let r = Reference::new(&tungsten(&dir), W, W, Noise::TwoApart);
    assert_eq!(
        tungsten_failures("pbrt", &pbrt_cornell(&dir, W), &r, SPP, RUNS),
        0
    );
    // Negative control: the light 5% brighter must fail somewhere.
    let bright = scale_lights(pbrt_cornell(&dir, W), 1.05);
    assert!(tungsten_failures("x1.05", &bright, &r, SPP, RUNS) > 0);
}

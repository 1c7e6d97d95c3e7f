//! Validation against pbrt-v4 itself: the shared scenes
//! rendered by mislab agree with pbrt-v4's renders in
//! `shared/scenes/pbrt-v4-refs/` (the exact pbrt command lines are in its
//! README) in the image mean and the 4 × 4 block means, for the Cornell box
//! (`path`, maxdepth 1: direct light, 3 vertices) and veach-mis (`path`,
//! the file's own maxdepth 3: 5 vertices, rough conductors).
//!
//! Tolerance per quantity and channel (`common/reference.rs`):
//! t·sqrt(SE_ours² + SE_ref²) + filter allowance + spectral allowance, t
//! the Student-t quantile at family-wise α = 0.01 (Šidák over the
//! 3·17 quantities), SE_ours from R independent renders, SE_ref from the
//! reference's own pixel noise. The spectral allowance: pbrt-v4 renders
//! spectrally (RGB reflectances and conductor η, k upsampled to smooth
//! spectra), mislab multiplies RGB triples; the two agree exactly for grey
//! albedos under any light and differ in proportion to how far the
//! block's colour is from the light's. With a = block mean / light colour
//! per channel (the block's effective albedo; every light of a scene must
//! have one chromaticity), the allowance for channel c is
//! [`SPECTRAL_ALLOWANCE`] · (max a − min a) · light_c. Its value, 0.15,
//! was set from these two comparisons (the largest deviations, on the
//! Cornell box's red and green walls and on veach-mis's copper plates,
//! are 0.06–0.11 of the spread): it is a stated allowance, not derived
//! from a spectral model.
//!
//! Negative controls: the same test fails with the Cornell box's light
//! 3 % brighter, with veach-mis's largest sphere light 3 % brighter, and
//! with the `rgb eta` of veach-mis's "Glossy" plate × 0.5.
//!
//! A 3 % change of one conductor's η is *not* detectable by this
//! comparison, and no budget makes it so. The plates are copper-like (η
//! 0.20, 0.92, 1.10; k 3.91, 2.45, 2.14): η × 1.03 changes their
//! normal-incidence reflectance ((η−1)² + k²)/((η+1)² + k²) by −0.1 %,
//! −1.1 %, −1.4 % (R, G, B), less at the plates' oblique view, and a plate
//! fills only part of a block; the spectral-versus-RGB difference on those
//! blocks is itself 1.5–2.2 % (measured ratios 0.978–1.015) and its
//! allowance 5–11 %. More spp or a finer grid shrink only the noise term,
//! not the spectral one. Measured with `MISLAB_ETA_SWEEP` ([`eta_sweep`];
//! 32 runs, the test's own tolerance, fixed seeds), failing quantities per
//! plate and η scale: every plate at × 1.03, × 1.1, × 1.3: 0; "Smooth"
//! (α 0.01) × 0.5: 2, × 1.5: 1, × 2: 2, × 3: 3; "Glossy" (α 0.05) × 0.5:
//! 4, × 1.5: 0, × 2: 1, × 3: 3. The control uses "Glossy" × 0.5, the
//! strongest; a 3 % change of the largest light is detected (3 failures).
//!
//! Skipped with a message when the references (`MISLAB_SCENES`, else
//! `../shared/scenes`) are absent. Seeds fixed. veach-bidir (pbrt-v4
//! `bdpt`, maxdepth 7) is not compared: its reference holds fireflies
//! around the glass egg (two RGB renders at 256 spp differ by 14 % in
//! that block), so a test would need far more than this file's CI budget.

use crate::common::reference;
use crate::compare;

use std::path::{Path, PathBuf};

use mislab::image::{read_exr, Image};
use mislab::light::Lights;
use mislab::math::Rgb;
use mislab::scene::pbrt::build::max_vertices_for_maxdepth;
use mislab::scene::pbrt::{load, scenes_dir};
use mislab::scene::Scene;
use mislab::transport::{render, Estimator, RenderSettings};
use reference::{blur3, failures, mean_of, run_quantities, Noise, Reference, K};

/// Family-wise significance level of each comparison.
const ALPHA: f64 = 0.01;
/// The spectral-versus-RGB allowance as a fraction of the block's
/// chromatic spread (module doc).
const SPECTRAL_ALLOWANCE: f64 = 0.15;
/// The scale of the veach-mis "Glossy" plate's η in the conductor negative
/// control (module doc: the smallest change measured to fail robustly).
const GLOSSY_ETA_CONTROL: f64 = 0.5;
/// Samples per pixel of each of the two renders at the reference's
/// resolution that measure its noise.
const RESIDUAL_SPP: u32 = 8;

/// The pbrt-v4 references folder, or None (and a message) when absent.
fn refs() -> Option<PathBuf> {
    let d = scenes_dir().map(|d| d.join("pbrt-v4-refs"));
    let d = d.filter(|d| d.join("README.md").is_file());
    if d.is_none() {
        println!("skipped: pbrt-v4 references not found (set MISLAB_SCENES or add ../shared/scenes/pbrt-v4-refs)");
    }
    d
}

/// One comparison: a shared scene, its pbrt-v4 reference, our resolution
/// (the reference's divided by an integer), path length and sampling.
struct Case {
    scene: &'static str,
    reference: &'static str,
    size: (u32, u32),
    max_vertices: u32,
    spp: u32,
    runs: u64,
    /// Variance (px², per axis) of the file's pixel filter, which pbrt-v4
    /// importance-samples: Gaussian σ 0.5 of radius 1.5 (pbrt-v4 subtracts
    /// its value at the radius) ≈ 0.23; triangle of radius 1: 1/6.
    filter_variance: f32,
}

/// Variance of mislab's 1-pixel box filter, px² per axis.
const BOX_VARIANCE: f32 = 1.0 / 12.0;

fn load_case(c: &Case, refs: &Path) -> Scene {
    let mut s = load(&refs.join("..").join(c.scene).join("scene-v4.pbrt")).unwrap();
    s.camera = s.camera.with_resolution(c.size.0, c.size.1);
    s
}

/// The common colour of the scene's lights (errors if they differ in
/// chromaticity: the spectral allowance assumes one).
fn light_colour(s: &Scene) -> Rgb {
    let l0 = s.lights.lights[0].radiance;
    for l in &s.lights.lights {
        let r = l.radiance / l.radiance.max_element();
        assert!(
            (r - l0 / l0.max_element()).abs().max_element() < 1e-4,
            "{}: lights of different colours",
            s.name
        );
    }
    l0
}

/// Spectral allowance per block and the image (module doc), from our
/// block means `ours[q]` (mean over runs) and the lights' colour.
fn spectral_allowance(ours: &[Vec<[f64; 3]>], light: Rgb) -> Vec<[f64; 3]> {
    let l = [light.x, light.y, light.z].map(f64::from);
    let mut v: Vec<[f64; 3]> = ours[..(K * K) as usize]
        .iter()
        .map(|runs| {
            let m = [0, 1, 2].map(|c| runs.iter().map(|r| r[c]).sum::<f64>() / runs.len() as f64);
            let a = [0, 1, 2].map(|c| m[c] / l[c]);
            let spread = a.iter().cloned().fold(f64::MIN, f64::max)
                - a.iter().cloned().fold(f64::MAX, f64::min);
            l.map(|lc| SPECTRAL_ALLOWANCE * spread * lc)
        })
        .collect();
    let image = [0, 1, 2].map(|c| mean_of(&v.iter().map(|b| b[c]).collect::<Vec<_>>()));
    v.push(image);
    v
}

/// One balance-heuristic render of `scene` (no non-finite samples).
fn render_one(scene: &Scene, spp: u32, max_vertices: u32, seed: u64) -> Image {
    let est = Estimator::parse("balance").unwrap();
    let out = render(
        scene,
        &est,
        &RenderSettings::new(spp, max_vertices, seed),
        &|_| {},
    );
    assert_eq!(out.nonfinite, 0, "{}: non-finite samples", scene.name);
    out.image
}

/// Number of quantities in which R renders of `scene` (seeds 1..=R)
/// differ from the reference beyond the tolerance.
fn case_failures(tag: &str, c: &Case, scene: &Scene, r: &Reference) -> usize {
    let images: Vec<Image> = (0..c.runs)
        .map(|run| render_one(scene, c.spp, c.max_vertices, 1 + run))
        .collect();
    let ours = run_quantities(&images);
    let allowance = spectral_allowance(&ours, light_colour(scene));
    failures(tag, &ours, r, &allowance, ALPHA)
}

/// `s` with the radiance of the emitters `ks` × `scale` (one pbrt light
/// source is one emitter per triangle or sphere).
fn scale_light(mut s: Scene, ks: &[usize], scale: f32) -> Scene {
    let mut lights = s.lights.lights.clone();
    for &k in ks {
        lights[k].radiance *= scale;
    }
    s.lights = Lights::new(lights, Vec::new()).unwrap();
    s
}

/// Case `c`'s scene with the `rgb eta` of the named material `material`
/// × `scale` (the file's text edited in a temporary copy; the shared
/// scenes have no includes).
fn with_eta(c: &Case, refs: &Path, material: &str, scale: f64) -> Scene {
    let path = refs.join("..").join(c.scene).join("scene-v4.pbrt");
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text
        .find(&format!("MakeNamedMaterial \"{material}\""))
        .unwrap_or_else(|| panic!("{}: no material {material}", path.display()));
    let at = start + text[start..].find("\"rgb eta\"").expect("rgb eta");
    let open = at + text[at..].find('[').unwrap();
    let close = open + text[open..].find(']').unwrap();
    let eta: Vec<String> = text[open + 1..close]
        .split_whitespace()
        .map(|v| format!("{}", v.parse::<f64>().unwrap() * scale))
        .collect();
    let edited = format!(
        "{}[ {} ]{}",
        &text[..open],
        eta.join(" "),
        &text[close + 1..]
    );
    let dir = std::env::temp_dir().join(format!(
        "mislab-eta-{}-{material}-{scale}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scene-v4.pbrt");
    std::fs::write(&file, edited).unwrap();
    let mut s = load(&file).unwrap();
    s.camera = s.camera.with_resolution(c.size.0, c.size.1);
    std::fs::remove_dir_all(&dir).unwrap();
    s
}

/// Runs case `c`: must pass, and fail with the emitters `control` (one
/// light source) 3 % brighter. Returns the references folder and the
/// reference's quantities for further controls (None when skipped).
fn validate(c: &Case, control: &[usize]) -> Option<(PathBuf, Reference)> {
    let refs = refs()?;
    let img = read_exr(&refs.join(c.reference)).unwrap();
    let scene = load_case(c, &refs);
    // The reference's noise from two independent renders of ours at its
    // resolution (`Noise::Residual`), seeds apart from the runs'.
    let full = |seed| {
        let mut s = load_case(c, &refs);
        s.camera = s.camera.with_resolution(img.width, img.height);
        // Blurred to the variance of pbrt's filter, so that edges (a
        // directly visible light) leave little residual.
        let img = render_one(&s, RESIDUAL_SPP, c.max_vertices, seed);
        blur3(&img, (c.filter_variance - BOX_VARIANCE) / 2.0)
    };
    let (a, b) = (full(1001), full(1002));
    let r = Reference::new(&img, c.size.0, c.size.1, Noise::Residual(&a, &b));
    assert_eq!(case_failures(c.scene, c, &scene, &r), 0, "{}", c.scene);
    println!(
        "{}: {} emitters, powers {:?}",
        c.scene,
        scene.lights.lights.len(),
        scene
            .lights
            .lights
            .iter()
            .map(|l| l.power())
            .collect::<Vec<_>>()
    );
    let bright = scale_light(scene, control, 1.03);
    let tag = format!("{}, emitters {control:?} x1.03", c.scene);
    assert!(
        case_failures(&tag, c, &bright, &r) > 0,
        "{tag}: a 3 % brighter light was not detected"
    );
    Some((refs, r))
}

/// The measurement behind the conductor-η control (module doc): with
/// `MISLAB_ETA_SWEEP=0.5,1.03,...` (scales) and optionally
/// `MISLAB_ETA_MATERIALS=Smooth,Glossy` (default: all four plates), prints
/// the number of failing quantities for each plate's η × each scale.
fn eta_sweep(c: &Case, refs: &Path, r: &Reference) {
    let Ok(sweep) = std::env::var("MISLAB_ETA_SWEEP") else {
        return;
    };
    let ms = std::env::var("MISLAB_ETA_MATERIALS")
        .unwrap_or_else(|_| "Smooth,Glossy,Rough,SuperRough".into());
    for m in ms.split(',') {
        for scale in sweep.split(',').map(|v| v.parse::<f64>().unwrap()) {
            let s = with_eta(c, refs, m, scale);
            let tag = format!("{}, {m} eta x{scale}", c.scene);
            println!("SWEEP {tag}: {} failures", case_failures(&tag, c, &s, r));
        }
    }
}

#[test]
fn cornell_box_agrees_with_pbrt_v4_direct_lighting() {
    // pbrt-v4 `path` maxdepth 1 = direct lighting = 3 vertices.
    let _ = validate(
        &Case {
            scene: "cornell-box",
            reference: "cornell-box-path-maxdepth1-128x128-256spp.exr",
            size: (32, 32),
            max_vertices: max_vertices_for_maxdepth(1),
            spp: 16,
            runs: 16,
            filter_variance: 0.23,
        },
        // The box's one light source: its two triangles.
        &[0, 1],
    );
}

#[test]
fn veach_mis_agrees_with_pbrt_v4() {
    let Some(refs) = refs() else { return };
    let c = Case {
        scene: "veach-mis",
        reference: "veach-mis-path-maxdepth3-320x180-512spp.exr",
        size: (64, 36),
        max_vertices: 5,
        spp: 16,
        runs: 32,
        filter_variance: 1.0 / 6.0,
    };
    // The file's own maxdepth 3 is what the reference was rendered with.
    assert_eq!(load_case(&c, &refs).defaults.max_vertices, c.max_vertices);
    // The largest sphere light (radius 1).
    let Some((refs, r)) = validate(&c, &[0]) else {
        return;
    };
    // Conductor control: the "Glossy" plate's η halved (module doc: a 3 %
    // change is below what a comparison with a spectral renderer can see).
    let tag = format!("{}, Glossy eta x{GLOSSY_ETA_CONTROL}", c.scene);
    let s = with_eta(&c, &refs, "Glossy", GLOSSY_ETA_CONTROL);
    assert!(
        case_failures(&tag, &c, &s, &r) > 0,
        "{tag}: the changed conductor was not detected"
    );
    eta_sweep(&c, &refs, &r);
}

/// `mislab compare` reads pbrt-v4's EXRs directly: a render of
/// ours written as EXR against the 128 × 128 pbrt-v4 reference, which is
/// box-downsampled to ours; the image-mean ratio is the one measured in
/// pbrt-v4 comparisons (1.003, 1.003, 1.014 within 2 %).
#[test]
fn compare_reads_pbrt_v4_references() {
    let Some(refs) = refs() else { return };
    let c = Case {
        scene: "cornell-box",
        reference: "cornell-box-path-maxdepth1-128x128-256spp.exr",
        size: (32, 32),
        max_vertices: max_vertices_for_maxdepth(1),
        spp: 16,
        runs: 1,
        filter_variance: 0.23,
    };
    let ours = render_one(&load_case(&c, &refs), c.spp, c.max_vertices, 7);
    let dir = std::env::temp_dir().join(format!("mislab-pbrt-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ours.exr");
    mislab::image::write_exr(&path, &ours).unwrap();
    let cmp = compare::compare_files(&path, &refs.join(c.reference), 4).unwrap();
    println!("{}", compare::text_lines(&cmp).join("\n"));
    assert_eq!((cmp.width, cmp.height, cmp.grid.len()), (32, 32, 16));
    for (r, want) in cmp.ratio.iter().zip([1.003, 1.003, 1.014]) {
        assert!((r.unwrap() / want - 1.0).abs() < 0.02, "{:?}", cmp.ratio);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

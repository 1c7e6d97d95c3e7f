//! References: the image I* every estimator is measured against, rendered
//! once at high spp in B independent batches (so that it carries its own
//! per-pixel variance of the mean, s²_batch / B) and cached under
//! `results/references/<key>/`, keyed by a hash of everything it depends
//! on: scene (name, or file path and contents), resolution, max vertices,
//! camera, estimator, spp, batches, seed and `TRANSPORT_VERSION`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::results::ReferenceInfo;
use super::Spec;
use crate::image::{read_exr, write_bytes_atomically, write_exr};
use crate::rng::{hash_key, hash_str};
use crate::scene::Scene;
use crate::stats::accum::{flat, to_image, PixelStats};
use crate::transport::{render, Estimator, RenderSettings, TRANSPORT_VERSION};

/// A reference image with the variance of its mean, flat RGB f64.
pub struct Reference {
    pub info: ReferenceInfo,
    pub mean: Vec<f64>,
    pub variance: Vec<f64>,
}

/// Everything the reference depends on, as one line (hashed into the key).
pub fn key_text(spec: &Spec, scene_id: &str, scene: &Scene, max_vertices: u32) -> String {
    let c = &scene.camera;
    format!(
        "transport {TRANSPORT_VERSION}|scene {scene_id}|{}x{}|max_vertices {max_vertices}|lens {} focus {}|estimator {}|spp {}|batches {}|seed {}",
        c.width,
        c.height,
        c.lens_radius,
        c.focus_distance,
        Estimator::parse(&spec.reference.estimator).map(|e| e.name()).unwrap_or_default(),
        spec.reference.spp,
        spec.reference.batches,
        spec.seed
    )
}

fn style(what: &str) -> ProgressStyle {
    ProgressStyle::with_template(&format!(
        "{{spinner}} {what} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {{msg}} eta {{eta}}"
    ))
    .expect("valid progress template")
}

/// The reference for `spec`: from the spec's EXR, from the cache, or
/// rendered now (and cached).
#[allow(clippy::too_many_arguments)]
pub fn obtain(
    spec: &Spec,
    spec_dir: Option<&Path>,
    scene_id: &str,
    scene: &Scene,
    max_vertices: u32,
    cache: &Path,
    quiet: bool,
    force: bool,
) -> Result<Reference> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    if let Some(p) = &spec.reference.path {
        let path = spec.resolve(p, spec_dir);
        let img =
            read_exr(&path).with_context(|| format!("reading the reference {}", path.display()))?;
        if (img.width, img.height) != (w, h) {
            anyhow::bail!(
                "reference {} is {}x{}, the experiment renders {w}x{h}",
                path.display(),
                img.width,
                img.height
            );
        }
        let mean = flat(&img);
        let info = ReferenceInfo {
            estimator: "file".into(),
            spp: 0,
            batches: 0,
            key: String::new(),
            source: format!("file:{}", path.display()),
            mean: img.mean(),
        };
        let variance = vec![0.0; mean.len()];
        return Ok(Reference {
            info,
            mean,
            variance,
        });
    }
    let (_, _, dir) = cache_entry(spec, scene_id, scene, max_vertices, cache);
    if !force && dir.join("info.json").is_file() {
        let load = || -> Result<Reference> {
            let info: ReferenceInfo =
                serde_json::from_str(&std::fs::read_to_string(dir.join("info.json"))?)?;
            let mean = flat(&read_exr(&dir.join("mean.exr"))?);
            let variance = flat(&read_exr(&dir.join("variance.exr"))?);
            Ok(Reference {
                info: ReferenceInfo {
                    source: "cached".into(),
                    ..info
                },
                mean,
                variance,
            })
        };
        match load() {
            Ok(r) if r.mean.len() == (w * h * 3) as usize => return Ok(r),
            _ => eprintln!(
                "warning: cached reference {} is unreadable; rendering it again",
                dir.display()
            ),
        }
    }
    let est = Estimator::parse(&spec.reference.estimator)?;
    let b = spec.reference.batches;
    let per = spec.reference.spp / b;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(b as u64).with_style(style("reference"))
    };
    bar.set_message(format!("batches of {per} spp ({})", est.name()));
    let mut stats = PixelStats::new((w * h) as usize);
    let mut nonfinite = 0;
    for k in 0..b {
        let out = render_batch(spec, scene, &est, max_vertices, k);
        nonfinite += out.nonfinite;
        stats.add(&out.image);
        bar.inc(1);
    }
    bar.finish_and_clear();
    store_rendered(
        spec,
        scene,
        &est,
        &cache_entry(spec, scene_id, scene, max_vertices, cache),
        &stats,
        nonfinite,
    )
}

/// Where the reference of `spec` is cached: (key text, key, folder).
pub(crate) fn cache_entry(
    spec: &Spec,
    scene_id: &str,
    scene: &Scene,
    max_vertices: u32,
    cache: &Path,
) -> (String, String, PathBuf) {
    let text = key_text(spec, scene_id, scene, max_vertices);
    let key = format!("{:016x}", hash_key(&[hash_str(&text)]));
    let dir = cache.join(&key);
    (text, key, dir)
}

/// Batch `k` of the reference: spp / batches passes with seed
/// hash(base seed, "reference", k). Batches are folded in order k = 0, 1, …
/// (here, and by `merge` from shards).
pub(crate) fn render_batch(
    spec: &Spec,
    scene: &Scene,
    est: &Estimator,
    max_vertices: u32,
    k: u32,
) -> crate::transport::RenderOutput {
    let per = spec.reference.spp / spec.reference.batches;
    let seed = hash_key(&[spec.seed, hash_str("reference"), k as u64]);
    render(
        scene,
        est,
        &RenderSettings::new(per, max_vertices, seed),
        &|_| {},
    )
}

/// Writes the folded batches into the cache `entry` and returns the
/// reference exactly as the cache holds it.
pub(crate) fn store_rendered(
    spec: &Spec,
    scene: &Scene,
    est: &Estimator,
    entry: &(String, String, PathBuf),
    stats: &PixelStats,
    nonfinite: u64,
) -> Result<Reference> {
    let (text, key, dir) = entry;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let b = spec.reference.batches;
    let per = spec.reference.spp / b;
    if nonfinite > 0 {
        eprintln!("warning: the reference dropped {nonfinite} NaN/Inf contributions");
    }
    let variance: Vec<f64> = stats.variance().iter().map(|v| v / b as f64).collect();
    let mean_img = to_image(w, h, &stats.mean);
    let info = ReferenceInfo {
        estimator: est.name(),
        spp: per * b,
        batches: b,
        key: key.clone(),
        source: "rendered".into(),
        mean: mean_img.mean(),
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write_exr(&dir.join("mean.exr"), &mean_img)?;
    write_exr(&dir.join("variance.exr"), &to_image(w, h, &variance))?;
    write_bytes_atomically(&dir.join("key.txt"), text.as_bytes())?;
    // info.json last: its presence marks a complete cache entry
    write_bytes_atomically(
        &dir.join("info.json"),
        serde_json::to_string_pretty(&info)?.as_bytes(),
    )?;
    // Use exactly what the cache holds (f32), so that a fresh and a cached
    // reference give bit-identical results.
    Ok(Reference {
        info,
        mean: flat(&mean_img),
        variance: flat(&to_image(w, h, &variance)),
    })
}

/// Default cache folder: `results/references`.
pub fn default_cache() -> PathBuf {
    PathBuf::from("results").join("references")
}

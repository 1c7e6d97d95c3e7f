//! References: the image I* every estimator is measured against, rendered
//! once at high spp in B independent batches (so that it carries its own
//! per-pixel variance of the mean, s²_batch / B) and cached under
//! `<cache>/<key>/` ([`cache_for`]: `references/` beside the results
//! folder, or `$MISLAB_CACHE`), keyed by a hash of everything it depends
//! on: scene (name, or file path and contents), resolution, max vertices,
//! camera, estimator, spp, batches, seed and `TRANSPORT_VERSION`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::prepared::Prepared;
use super::results::ReferenceInfo;
use crate::image::{read_exr, write_bytes_atomically, write_exr};
use crate::rng::{hash_key, hash_str};
use crate::stats::accum::{flat, to_image, PixelStats};
use crate::transport::{render, Estimator, RenderSettings, TRANSPORT_VERSION};

/// A reference image with the variance of its mean, flat RGB f64.
pub struct Reference {
    pub info: ReferenceInfo,
    pub mean: Vec<f64>,
    pub variance: Vec<f64>,
    /// With path classes: per class ("other" last), the mean and the
    /// variance of that mean, like `mean` and `variance`; else empty.
    pub classes: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Everything the reference depends on, as one line (hashed into the key).
pub fn key_text(p: &Prepared) -> String {
    let c = &p.scene.camera;
    let r = &p.spec.reference;
    // path classes extend the key only when there are any, so that the
    // keys of the references without them stay what they were
    let classes = match &p.spec.path_classes {
        v if v.is_empty() => String::new(),
        v => format!(
            "|path_classes {}",
            serde_json::to_string(v).unwrap_or_default()
        ),
    };
    let key = format!(
        "transport {TRANSPORT_VERSION}|scene {}|{}x{}|max_vertices {}|lens {} focus {}|estimator {}|spp {}|batches {}|seed {}",
        p.scene_id,
        c.width,
        c.height,
        p.max_vertices(),
        c.lens_radius,
        c.focus_distance,
        Estimator::parse(&r.estimator).map(|e| e.name()).unwrap_or_default(),
        r.spp,
        r.batches,
        p.spec.seed
    );
    key + &classes
}

fn style(what: &str) -> ProgressStyle {
    ProgressStyle::with_template(&format!(
        "{{spinner}} {what} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {{msg}} eta {{eta}}"
    ))
    .expect("valid progress template")
}

/// The reference of the prepared experiment: from the spec's EXR, from
/// the cache folder `cache`, or rendered now (and cached).
pub fn obtain(p: &Prepared, cache: &Path, quiet: bool, force: bool) -> Result<Reference> {
    let spec = &p.spec;
    let (w, h) = p.size();
    if let Some(file) = &spec.reference.path {
        if p.classes.is_some() {
            anyhow::bail!("'path_classes' need a rendered reference (its class images): a reference from a file ('reference.path') has none");
        }
        let path = p.resolve(file);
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
            classes: Vec::new(),
        });
    }
    let entry = cache_entry(p, cache);
    let dir = &entry.2;
    if !force && dir.join("info.json").is_file() {
        let load = || -> Result<Reference> {
            let info: ReferenceInfo =
                serde_json::from_str(&std::fs::read_to_string(dir.join("info.json"))?)?;
            let mean = flat(&read_exr(&dir.join("mean.exr"))?);
            let variance = flat(&read_exr(&dir.join("variance.exr"))?);
            let classes = (0..p.class_count())
                .map(|k| -> Result<(Vec<f64>, Vec<f64>)> {
                    let d = dir.join(class_dir(k));
                    Ok((
                        flat(&read_exr(&d.join("mean.exr"))?),
                        flat(&read_exr(&d.join("variance.exr"))?),
                    ))
                })
                .collect::<Result<Vec<_>>>()?;
            Ok(Reference {
                classes,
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
    let mut class_stats: Vec<PixelStats> = (0..p.class_count())
        .map(|_| PixelStats::new((w * h) as usize))
        .collect();
    let mut nonfinite = 0;
    for k in 0..b {
        if super::interrupt::requested() {
            bar.abandon();
            return Err(super::interrupt::Interrupted(format!(
                "interrupted while rendering the reference ({k} of {b} batches; nothing of it is kept)"
            ))
            .into());
        }
        let out = render_batch(p, &est, k);
        nonfinite += out.nonfinite;
        stats.add(&out.image);
        for (s, img) in class_stats.iter_mut().zip(&out.classes) {
            s.add(img);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    store_rendered(p, &est, &entry, &stats, &class_stats, nonfinite)
}

/// Where the reference of `p` is cached: (key text, key, folder).
pub(crate) fn cache_entry(p: &Prepared, cache: &Path) -> (String, String, PathBuf) {
    let text = key_text(p);
    let key = format!("{:016x}", hash_key(&[hash_str(&text)]));
    let dir = cache.join(&key);
    (text, key, dir)
}

/// Batch `k` of the reference: spp / batches passes with seed
/// hash(base seed, "reference", k). Batches are folded in order k = 0, 1, …
/// (here, and by `merge` from shards).
pub(crate) fn render_batch(
    p: &Prepared,
    est: &Estimator,
    k: u32,
) -> crate::transport::RenderOutput {
    let per = p.spec.reference.spp / p.spec.reference.batches;
    let seed = hash_key(&[p.spec.seed, hash_str("reference"), k as u64]);
    let settings = RenderSettings {
        classes: p.classes.clone(),
        ..RenderSettings::new(per, p.max_vertices(), seed)
    };
    render(&p.scene, est, &settings, &|_| {})
}

/// The folder of path class `k` in a reference's cache entry and in the
/// store: `classes/c<k>`.
pub fn class_dir(k: usize) -> String {
    format!("classes/c{k}")
}

/// Writes the folded batches into the cache `entry` and returns the
/// reference exactly as the cache holds it.
pub(crate) fn store_rendered(
    p: &Prepared,
    est: &Estimator,
    entry: &(String, String, PathBuf),
    stats: &PixelStats,
    class_stats: &[PixelStats],
    nonfinite: u64,
) -> Result<Reference> {
    let (text, key, dir) = entry;
    let (w, h) = p.size();
    let b = p.spec.reference.batches;
    let per = p.spec.reference.spp / b;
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
    let mut classes = Vec::new();
    for (k, s) in class_stats.iter().enumerate() {
        let d = dir.join(class_dir(k));
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        let (m, v) = (
            to_image(w, h, &s.mean),
            to_image(
                w,
                h,
                &s.variance()
                    .iter()
                    .map(|v| v / b as f64)
                    .collect::<Vec<_>>(),
            ),
        );
        write_exr(&d.join("mean.exr"), &m)?;
        write_exr(&d.join("variance.exr"), &v)?;
        classes.push((flat(&m), flat(&v)));
    }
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
        classes,
    })
}

/// Environment variable naming the reference cache folder.
pub const CACHE_ENV: &str = "MISLAB_CACHE";

/// The reference cache of the results folder `out`: `$MISLAB_CACHE` when
/// set and not empty, else `references/` beside `out` (`results/x` →
/// `results/references`, `/data/exp/x` → `/data/exp/references`), never a
/// folder of the working directory that `out` is not in.
pub fn cache_for(out: &Path) -> PathBuf {
    if let Some(c) = std::env::var_os(CACHE_ENV).filter(|c| !c.is_empty()) {
        return PathBuf::from(c);
    }
    match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.join("references"),
        _ => PathBuf::from("references"),
    }
}

/// Checks, before anything is rendered, that the reference of `p` can be
/// stored in `cache` when it has to be rendered: the folder can be
/// created and a file written in it. Nothing to check when the reference
/// is the spec's EXR or already cached.
pub fn check_cache(p: &Prepared, cache: &Path) -> Result<()> {
    let dir = cache_entry(p, cache).2;
    if p.spec.reference.path.is_some() || dir.join("info.json").is_file() {
        return Ok(());
    }
    let hint = format!(
        "the reference is rendered once and cached there; set {CACHE_ENV} to a writable folder"
    );
    std::fs::create_dir_all(cache).with_context(|| {
        format!(
            "the reference cache {} cannot be created ({hint})",
            cache.display()
        )
    })?;
    tempfile::Builder::new()
        .prefix(".mislab-write-test.")
        .suffix(".tmp")
        .tempfile_in(cache)
        .map(drop)
        .with_context(|| {
            format!(
                "the reference cache {} is not writable ({hint})",
                cache.display()
            )
        })
}

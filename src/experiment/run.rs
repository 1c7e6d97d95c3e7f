//! Running an experiment: R independent seeded runs of every estimator,
//! each timed alone, streamed into per-pixel f64 accumulators, measured
//! against the reference, and written to the results store
//! (`experiment::results`).
//!
//! Seeds: run r of estimator e renders with seed hash(base seed, hash of
//! e's canonical name, r): the same spec gives bit-identical results at
//! any thread count. Work in progress lives in `<out>.partial/`, with a
//! checkpoint after every completed run (`--resume` continues from it and
//! gives bit-identical results; only the timings differ); the finished
//! folder is read back and then replaces `<out>` (`outdir::OutDir`: the
//! folder locked for the run, only a mislab store replaced), so a failed
//! run overwrites nothing. `publish` is that last step, shared with
//! `merge`; `render_run` renders one run, shared with the shards.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::checkpoint::{update, Accum};
use super::outdir::OutDir;
use super::prepared::Prepared;
use super::reference;
use super::results::{slug, Results};
use super::store::write_store;
use super::Spec;
use crate::image::write_bytes_atomically;
use crate::rng::{hash_key, hash_str};
#[cfg(feature = "negative-controls")]
use crate::transport::bdpt::Defect;
use crate::transport::{render, RenderSettings};

/// How to run (not part of the spec).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Results folder; default `results/<name>`.
    pub out: Option<PathBuf>,
    /// Replace `out` (or clear `out.partial`) even when it is not a
    /// mislab store (`outdir::OutDir`).
    pub force: bool,
    /// Continue from the last completed run of an interrupted experiment.
    pub resume: bool,
    /// No progress bars and no report lines.
    pub quiet: bool,
    /// Refuse to start when the accumulators would need more (MiB).
    pub max_memory_mib: Option<u64>,
    /// Where references are cached; default `reference::cache_for` the
    /// results folder (`references/` beside it, or `$MISLAB_CACHE`).
    pub references: Option<PathBuf>,
    /// Stop after this many runs in total (tests of `--resume`).
    #[doc(hidden)]
    pub stop_after_runs: Option<u32>,
    /// Test-only injected defect (negative controls); never from a spec.
    #[cfg(feature = "negative-controls")]
    pub defect: Defect,
}

impl RunOptions {
    /// The injected defect's name, which ends the spec hash ("None"
    /// without the feature, as with it).
    pub(crate) fn defect_name(&self) -> String {
        #[cfg(feature = "negative-controls")]
        return format!("{:?}", self.defect);
        #[cfg(not(feature = "negative-controls"))]
        "None".into()
    }

    /// The reference cache folder of `spec`'s run (default
    /// `reference::cache_for` its results folder).
    pub fn reference_cache(&self, spec: &Spec) -> PathBuf {
        self.references.clone().unwrap_or_else(|| {
            reference::cache_for(
                &super::outdir::normalise(&self.out_dir(spec)).unwrap_or(self.out_dir(spec)),
            )
        })
    }

    /// The results folder of `spec`: `out`, or `results/<name>`.
    pub fn out_dir(&self, spec: &Spec) -> PathBuf {
        self.out.clone().unwrap_or_else(|| spec.default_out())
    }
}

/// Memory the accumulators need, in bytes.
pub fn memory_estimate(pixels: usize, estimators: usize, strategies: usize) -> u64 {
    let px = pixels as u64;
    // per estimator: mean, M2, squared error, max (3 × f64 each)
    let est = px * 4 * 24 * estimators as u64;
    // per strategy: three PixelStats (unweighted, weighted, oracle), plus
    // the render's three f64 films
    let pyr = px * (6 * 24 + 3 * 24) * strategies as u64;
    est + pyr + px * 2 * 24
}

/// Memory the per-length images and the in-pass covariance add, in bytes:
/// per length and pixel, for each of `estimators` the length image's mean
/// and M2 (48) and the render's f64 sum and f32 image (36); with the
/// pyramid, the in-pass covariance's sums (96), image (12) and mean and M2
/// (48).
pub fn length_memory_estimate(
    pixels: usize,
    estimators: usize,
    lengths: usize,
    pyramid: bool,
) -> u64 {
    let cov = if pyramid { 96 + 12 + 48 } else { 0 };
    pixels as u64 * lengths as u64 * (84 * estimators as u64 + cov)
}

/// Memory the path classes add, in bytes: per class and pixel, for every
/// estimator the class image's mean, M2, squared error and largest sample
/// (4 × 24 bytes), and once the reference's class mean and variance (2 ×
/// 24; 2 × 24 more while it renders), the render's f64 class sum (24) and
/// its f32 image (12).
pub fn class_memory_estimate(pixels: usize, estimators: usize, classes: usize) -> u64 {
    pixels as u64 * classes as u64 * (96 * estimators as u64 + 4 * 24 + 24 + 12)
}

/// The memory ceiling when `--max-memory` is not given: 80 % of the
/// physical memory (`MemTotal` of `/proc/meminfo`), None where unknown.
pub fn default_memory_limit_mib() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = info
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib / 1024 * 4 / 5)
}

/// Runs `spec` (paths in it relative to `spec_dir`) and returns the
/// results folder.
pub fn run(spec: &Spec, spec_dir: Option<&Path>, opts: &RunOptions) -> Result<PathBuf> {
    let p = Prepared::new(spec, spec_dir)?;
    let dir = OutDir::open(&opts.out_dir(spec), opts.force)?;
    let (out, partial) = (&dir.out, &dir.partial);
    let (scene, max_vertices) = (&p.scene, p.max_vertices());
    let (w, h) = p.size();
    let pixels = p.pixels();
    let (ests, strategies) = (&p.estimators, &p.strategies);
    let classes = p.class_count();
    let class_mem = class_memory_estimate(pixels, ests.len(), classes);
    let length_ests = if p.per_length() { ests.len() } else { 0 };
    let length_mem =
        length_memory_estimate(pixels, length_ests, p.lengths(), !strategies.is_empty());
    let mem = memory_estimate(pixels, ests.len(), strategies.len()) + class_mem + length_mem;
    let mib = mem.div_ceil(1 << 20);
    if !opts.quiet {
        eprintln!(
            "experiment {}: {} ({}x{}, max {} vertices), {} estimators x {} runs x {} spp{}; accumulators need {} MiB",
            spec.name,
            scene.name,
            w,
            h,
            max_vertices,
            ests.len(),
            spec.runs,
            spec.spp,
            if spec.pyramid { format!(", pyramid of {} strategies", strategies.len()) } else { String::new() },
            mib
        );
        if classes > 0 {
            eprintln!(
                "path classes: {classes} ({} and \"other\") x {} estimators, {} MiB of the accumulators",
                spec.path_classes.join(", "),
                ests.len(),
                class_mem.div_ceil(1 << 20)
            );
        }
        if let Some(c) = &p.classes {
            for w in c.warnings(max_vertices) {
                eprintln!("warning: {w}");
            }
        }
    }
    if !opts.quiet {
        for e in ests {
            for n in e.coverage_notes(
                scene.camera.is_pinhole(),
                scene.has_delta_material(),
                scene.lights.has_delta(),
                max_vertices,
            ) {
                eprintln!("note: {n}");
            }
        }
    }
    if let Some(limit) = opts.max_memory_mib {
        if mib > limit {
            bail!("experiment {} needs about {mib} MiB for its accumulators, more than --max-memory {limit} MiB (reduce resolution, estimators or the pyramid)", spec.name);
        }
    } else if let Some(limit) = default_memory_limit_mib() {
        if mib > limit {
            bail!("experiment {} needs about {mib} MiB for its accumulators, more than 80 % of this machine's memory ({limit} MiB; reduce resolution, estimators or the pyramid, or set --max-memory)", spec.name);
        }
    }
    let spec_json = serde_json::to_string_pretty(spec)?;
    let spec_hash = spec_hash(&spec_json, &p.scene_id, &opts.defect_name());
    let cache = opts.reference_cache(spec);
    reference::check_cache(&p, &cache)?;
    dir.start(opts.resume)?;
    let state_dir = partial.join("state");
    std::fs::create_dir_all(&state_dir)
        .with_context(|| format!("cannot create {}", state_dir.display()))?;

    let reference = reference::obtain(&p, &cache, opts.quiet, false)?;
    let lv = &p.levels;
    let total = ests.len() as u64 * spec.runs as u64;
    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        let style = ProgressStyle::with_template(
            "{spinner} runs [{elapsed_precise}] {bar:40} {pos}/{len} {msg} eta {eta}",
        )
        .expect("valid template");
        ProgressBar::new(total).with_style(style)
    };
    let mut accums = Vec::new();
    let mut runs_this_call = 0u32;
    for (k, est) in ests.iter().enumerate() {
        let name = est.name();
        let nstrat = if carries_pyramid(&p, k) {
            strategies.len()
        } else {
            0
        };
        let ckpt = state_dir.join(checkpoint_name(k, &name));
        let mut acc = Accum::new(&spec_hash, pixels, lv.len(), nstrat)
            .with_classes(classes)
            .with_run_blocks(&p)
            .with_covariance(spec.spp >= 2);
        if p.per_length() {
            acc = acc.with_lengths(p.lengths());
        }
        if opts.resume && ckpt.is_file() {
            acc = Accum::load(&ckpt, acc, spec.runs)?;
            if acc.header.spec_hash != spec_hash {
                bail!(
                    "{} belongs to another version of the spec; run without --resume to start over",
                    ckpt.display()
                );
            }
        }
        bar.set_message(name.clone());
        bar.inc(acc.header.runs_done as u64);
        while acc.header.runs_done < spec.runs {
            if super::interrupt::requested() {
                bar.abandon();
                let done: u32 = accums
                    .iter()
                    .map(|a: &Accum| a.header.runs_done)
                    .sum::<u32>()
                    + acc.header.runs_done;
                return Err(super::interrupt::Interrupted(format!(
                    "interrupted after {done} of {total} runs; the checkpoints are in {}",
                    partial.display()
                ))
                .into());
            }
            if opts.stop_after_runs.is_some_and(|s| runs_this_call >= s) {
                bar.abandon();
                bail!("stopped after {runs_this_call} runs as asked (resume with --resume)");
            }
            let r = acc.header.runs_done;
            let (output, dt, pyramid_time) = render_run(&p, k, r, opts);
            if let Some(t) = pyramid_time {
                acc.header.pyramid_times.push(t);
            }
            if r == 0 {
                write_first_run(partial, &name, &output.image)?;
                if let Some(t) = &output.pilot {
                    super::pilot_cost::write_tables(partial, &name, t)?;
                }
            }
            update(&mut acc, &output, &reference, spec.epsilon, dt);
            acc.save(&ckpt)?;
            runs_this_call += 1;
            bar.inc(1);
        }
        accums.push(acc);
    }
    bar.finish_and_clear();
    std::fs::remove_dir_all(&state_dir).ok();
    publish(&p, &dir, &spec_json, &accums, &reference)?;
    Ok(out.clone())
}

/// The checkpoint file of estimator `k` named `name`: `e<k>-<hash of the
/// name>.ckpt`, a short file name whatever the name (`power:β` written out).
pub(crate) fn checkpoint_name(k: usize, name: &str) -> String {
    format!("e{k:02}-{:016x}.ckpt", hash_str(name))
}

/// The checkpoints' and shards' identity of an experiment: a hash of the
/// spec as run and of the scene's identity, and the injected defect's name.
pub(crate) fn spec_hash(spec_json: &str, scene_id: &str, defect: &str) -> String {
    format!(
        "{:016x}|{defect}",
        hash_key(&[hash_str(spec_json), hash_str(scene_id)]),
    )
}

/// Renders run `r` of estimator `k` of `p` (seed hash(base seed, name,
/// r)): the one place a run's settings are made, for `run` and for shards.
/// Returns the render, the time of the estimator's own run alone, and, for
/// the pyramid owner, the time of the pyramid pass (same seed, so the same
/// image, plus every strategy's contribution; timed apart so that the
/// estimator's efficiency is that of the estimator alone; its snapshots
/// carry the times of the run alone).
pub(crate) fn render_run(
    p: &Prepared,
    k: usize,
    r: u32,
    opts: &RunOptions,
) -> (crate::transport::RenderOutput, f64, Option<f64>) {
    let est = &p.estimators[k];
    let seed = hash_key(&[p.spec.seed, hash_str(&est.name()), r as u64]);
    let mut st = RenderSettings::new(p.spec.spp, p.max_vertices(), seed);
    st.snapshots = p.levels.clone();
    st.classes = p.classes.clone();
    st.lengths = p.per_length() && !carries_pyramid(p, k);
    st.pilot_spp = p
        .spec
        .pilot_spp
        .unwrap_or(crate::transport::render::DEFAULT_PILOT_SPP);
    #[cfg(feature = "negative-controls")]
    {
        st.defect = opts.defect;
    }
    #[cfg(not(feature = "negative-controls"))]
    let _ = opts;
    let t0 = Instant::now();
    let mut output = render(&p.scene, est, &st, &|_| {});
    let dt = t0.elapsed().as_secs_f64();
    if !carries_pyramid(p, k) {
        return (output, dt, None);
    }
    let snapshot_times: Vec<f64> = output.snapshots.iter().map(|s| s.2).collect();
    st.pyramid = true;
    st.oracle = true;
    st.covariance = p.spec.spp >= 2;
    let t1 = Instant::now();
    output = render(&p.scene, est, &st, &|_| {});
    let pt = t1.elapsed().as_secs_f64();
    for (s, t) in output.snapshots.iter_mut().zip(snapshot_times) {
        s.2 = t;
    }
    (output, dt, Some(pt))
}

/// Whether estimator `k` renders the strategy pyramid.
pub(crate) fn carries_pyramid(p: &Prepared, k: usize) -> bool {
    p.pyramid_owner == Some(k) && !p.strategies.is_empty()
}

/// The first run's image, for the report's viewer:
/// `estimators/<slug>/run0.exr` of the store being written.
pub(crate) fn write_first_run(
    partial: &Path,
    name: &str,
    image: &crate::image::Image,
) -> Result<()> {
    let first = partial.join("estimators").join(slug(name)).join("run0.exr");
    if let Some(d) = first.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    crate::image::write_exr(&first, image)
}

/// Writes the store of the folded `accums` into `dir.partial` (images,
/// spec.json, summary.json), reads it back, and only then installs it as
/// `dir.out` (a failure at any point replaces nothing). The one way a
/// store is finished, for `run` and for `merge`.
pub(crate) fn publish(
    p: &Prepared,
    dir: &OutDir,
    spec_json: &str,
    accums: &[Accum],
    reference: &reference::Reference,
) -> Result<()> {
    let (out, partial) = (&dir.out, &dir.partial);
    let summary = write_store(p, partial, accums, reference)?;
    write_bytes_atomically(&partial.join("spec.json"), spec_json.as_bytes())?;
    summary.write(partial)?;
    // The new store must read back before it replaces anything.
    Results::load(partial).with_context(|| {
        format!(
            "the new results in {} do not read back; {} is left as it was",
            partial.display(),
            out.display()
        )
    })?;
    dir.install()
}

/// Renders (or finds in the cache) the reference of `spec` alone and
/// returns its cache folder (or the spec's EXR).
pub fn reference_only(
    spec: &Spec,
    spec_dir: Option<&Path>,
    opts: &RunOptions,
    force: bool,
) -> Result<(PathBuf, super::results::ReferenceInfo)> {
    let p = Prepared::new(spec, spec_dir)?;
    let cache = opts.reference_cache(spec);
    let r = reference::obtain(&p, &cache, opts.quiet, force)?;
    let path = if r.info.key.is_empty() {
        PathBuf::from(r.info.source.trim_start_matches("file:"))
    } else {
        cache.join(&r.info.key)
    };
    Ok((path, r.info))
}

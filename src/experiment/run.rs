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
//! folder replaces `<out>` in one rename, so a failed run overwrites
//! nothing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::reference::{self, Reference};
use super::results::slug;
use super::store::write_store;
use super::Spec;
use crate::image::write_bytes_atomically;
use crate::rng::{hash_key, hash_str};
use crate::scene::{load_scene, Scene};
use crate::stats::accum::{from_bytes, to_bytes, ErrorStats, PixelStats};
use crate::transport::bdpt::Defect;
use crate::transport::mis::Combination;
use crate::transport::render::pyramid_strategies;
use crate::transport::{render, Estimator, RenderSettings};

/// How to run (not part of the spec).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Results folder; default `results/<name>`.
    pub out: Option<PathBuf>,
    /// Continue from the last completed run of an interrupted experiment.
    pub resume: bool,
    /// No progress bars and no report lines.
    pub quiet: bool,
    /// Refuse to start when the accumulators would need more (MiB).
    pub max_memory_mib: Option<u64>,
    /// Where references are cached; default `results/references`.
    pub references: Option<PathBuf>,
    /// Stop after this many runs in total (tests of `--resume`).
    #[doc(hidden)]
    pub stop_after_runs: Option<u32>,
    /// Test-only injected defect (negative controls); never from a spec.
    #[doc(hidden)]
    pub defect: Defect,
}

impl RunOptions {
    /// The reference cache folder (default `results/references`).
    pub fn reference_cache(&self) -> PathBuf {
        self.references
            .clone()
            .unwrap_or_else(reference::default_cache)
    }

    /// The reference of `spec` from this run's cache (`reference::obtain`).
    fn reference(
        &self,
        spec: &Spec,
        spec_dir: Option<&Path>,
        scene_id: &str,
        scene: &Scene,
        max_vertices: u32,
        force: bool,
    ) -> Result<Reference> {
        let cache = self.reference_cache();
        reference::obtain(
            spec,
            spec_dir,
            scene_id,
            scene,
            max_vertices,
            &cache,
            self.quiet,
            force,
        )
    }
}

/// The scene of a spec with its overrides applied, and its identity for
/// the reference key.
pub fn prepare_scene(spec: &Spec, spec_dir: Option<&Path>) -> Result<(Scene, String, u32)> {
    let (mut scene, id) = if crate::scene::builtin::is_builtin(&spec.scene) {
        (load_scene(&spec.scene)?, format!("builtin:{}", spec.scene))
    } else {
        let path = spec.resolve(&spec.scene, spec_dir);
        let bytes = std::fs::read(&path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        let scene = load_scene(path.to_str().context("scene path is not UTF-8")?)?;
        (
            scene,
            format!(
                "file:{}#{:016x}",
                path.display(),
                hash_key(&[hash_str(&String::from_utf8_lossy(&bytes))])
            ),
        )
    };
    if let Some([w, h]) = spec.resolution {
        scene.camera = scene.camera.with_resolution(w, h);
    }
    if let Some(a) = spec.camera.aperture {
        scene.camera.lens_radius = a;
    }
    if let Some(f) = spec.camera.focus_distance {
        scene.camera.focus_distance = f;
    }
    let max_vertices = spec.max_vertices.unwrap_or(scene.defaults.max_vertices);
    Ok((scene, id, max_vertices))
}

/// Pass counts of the convergence curve: 1, 2, 4, …, spp.
pub(crate) fn levels(spp: u32) -> Vec<u32> {
    let mut v: Vec<u32> = (0..32)
        .map(|k| 1u32 << k)
        .take_while(|&k| k < spp)
        .collect();
    v.push(spp);
    v
}

/// Which estimator carries the pyramid: `balance` when listed, else the
/// first combination in the list, else the first estimator.
pub(crate) fn pyramid_owner(ests: &[Estimator]) -> usize {
    ests.iter()
        .position(|e| e.rule() == Combination::Balance)
        .or_else(|| ests.iter().position(|e| e.rule() != Combination::Single))
        .unwrap_or(0)
}

/// The accumulators of one estimator and their checkpoint.
#[derive(Serialize, Deserialize)]
pub(crate) struct Header {
    pub spec_hash: String,
    pub runs_done: u32,
    pub times: Vec<f64>,
    pub level_times: Vec<Vec<f64>>,
    pub level_mse: Vec<f64>,
    pub level_rel_mse: Vec<f64>,
    /// Per level, every run's MSE and relMSE (the spread bands of the
    /// convergence chart, the bootstrap of the efficiency chart).
    #[serde(default)]
    pub level_mse_runs: Vec<Vec<f64>>,
    #[serde(default)]
    pub level_rel_mse_runs: Vec<Vec<f64>>,
    /// Per run of the pyramid owner, the time of its pyramid pass (the
    /// estimator plus the accumulation of every strategy), timed apart
    /// from the estimator's own run in `times`.
    #[serde(default)]
    pub pyramid_times: Vec<f64>,
    pub rays: u64,
    pub nonfinite: u64,
    pub notes: Vec<String>,
}

pub(crate) struct Accum {
    pub header: Header,
    pub stats: PixelStats,
    pub err: ErrorStats,
    /// Unweighted and weighted stats per pyramid strategy.
    pub pyramid: Vec<(PixelStats, PixelStats)>,
    /// Per pyramid strategy, the runs' variance-oracle second moments
    /// (`RenderOutput::oracle`; only the mean is used).
    pub oracle: Vec<PixelStats>,
}

impl Accum {
    pub(crate) fn new(spec_hash: &str, pixels: usize, nlevels: usize, strategies: usize) -> Accum {
        Accum {
            header: Header {
                spec_hash: spec_hash.into(),
                runs_done: 0,
                times: Vec::new(),
                level_times: vec![Vec::new(); nlevels],
                level_mse: vec![0.0; nlevels],
                level_rel_mse: vec![0.0; nlevels],
                level_mse_runs: vec![Vec::new(); nlevels],
                level_rel_mse_runs: vec![Vec::new(); nlevels],
                pyramid_times: Vec::new(),
                rays: 0,
                nonfinite: 0,
                notes: Vec::new(),
            },
            stats: PixelStats::new(pixels),
            err: ErrorStats::new(pixels),
            pyramid: (0..strategies)
                .map(|_| (PixelStats::new(pixels), PixelStats::new(pixels)))
                .collect(),
            oracle: (0..strategies).map(|_| PixelStats::new(pixels)).collect(),
        }
    }

    fn arrays(&self) -> Vec<&Vec<f64>> {
        let mut v = vec![
            &self.stats.mean,
            &self.stats.m2,
            &self.err.sq_err,
            &self.err.max,
        ];
        for (u, w) in &self.pyramid {
            v.extend([&u.mean, &u.m2, &w.mean, &w.m2]);
        }
        for o in &self.oracle {
            v.extend([&o.mean, &o.m2]);
        }
        v
    }

    fn save(&self, path: &Path) -> Result<()> {
        let mut bytes = serde_json::to_vec(&self.header)?;
        bytes.push(b'\n');
        for a in self.arrays() {
            bytes.extend(to_bytes(a));
        }
        write_bytes_atomically(path, &bytes)
    }

    fn load(path: &Path, mut fresh: Accum) -> Result<Accum> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read checkpoint {}", path.display()))?;
        let nl = bytes
            .iter()
            .position(|&b| b == b'\n')
            .context("corrupt checkpoint")?;
        let header: Header = serde_json::from_slice(&bytes[..nl])
            .with_context(|| format!("corrupt checkpoint {}", path.display()))?;
        let values = from_bytes(&bytes[nl + 1..]);
        let len = fresh.stats.mean.len();
        if values.len() != len * (4 + 4 * fresh.pyramid.len() + 2 * fresh.oracle.len()) {
            bail!(
                "checkpoint {} does not match the experiment's size",
                path.display()
            );
        }
        let mut chunks = values.chunks_exact(len).map(|c| c.to_vec());
        let mut next = || chunks.next().expect("sized above");
        let n = header.runs_done as u64;
        fresh.stats = PixelStats {
            n,
            mean: next(),
            m2: next(),
        };
        fresh.err = ErrorStats {
            n,
            sq_err: next(),
            max: next(),
        };
        for p in fresh.pyramid.iter_mut() {
            p.0 = PixelStats {
                n,
                mean: next(),
                m2: next(),
            };
            p.1 = PixelStats {
                n,
                mean: next(),
                m2: next(),
            };
        }
        for o in fresh.oracle.iter_mut() {
            *o = PixelStats {
                n,
                mean: next(),
                m2: next(),
            };
        }
        fresh.header = header;
        Ok(fresh)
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

/// Runs `spec` (paths in it relative to `spec_dir`) and returns the
/// results folder.
pub fn run(spec: &Spec, spec_dir: Option<&Path>, opts: &RunOptions) -> Result<PathBuf> {
    spec.validate()?;
    let out = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&spec.name));
    let partial = PathBuf::from(format!("{}.partial", out.display()));
    let (scene, scene_id, max_vertices) = prepare_scene(spec, spec_dir)?;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let pixels = (w * h) as usize;
    let ests = spec.parsed_estimators();
    let owner = spec.pyramid.then(|| pyramid_owner(&ests));
    let strategies = if spec.pyramid {
        pyramid_strategies(max_vertices)
    } else {
        Vec::new()
    };
    let mem = memory_estimate(pixels, ests.len(), strategies.len());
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
    }
    if !opts.quiet {
        for e in &ests {
            for n in e.coverage_notes(
                scene.camera.is_pinhole(),
                scene.has_delta_material(),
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
    }
    let spec_json = serde_json::to_string_pretty(spec)?;
    let spec_hash = spec_hash(&spec_json, &scene_id, opts.defect);
    if partial.exists() && !opts.resume {
        std::fs::remove_dir_all(&partial)
            .with_context(|| format!("cannot clear {}", partial.display()))?;
    }
    let state_dir = partial.join("state");
    std::fs::create_dir_all(&state_dir)
        .with_context(|| format!("cannot create {}", state_dir.display()))?;

    let reference = opts.reference(spec, spec_dir, &scene_id, &scene, max_vertices, false)?;
    let lv = levels(spec.spp);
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
        let nstrat = if owner == Some(k) {
            strategies.len()
        } else {
            0
        };
        let ckpt = state_dir.join(format!("{}.ckpt", slug(&name)));
        let mut acc = Accum::new(&spec_hash, pixels, lv.len(), nstrat);
        if opts.resume && ckpt.is_file() {
            acc = Accum::load(&ckpt, acc)?;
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
            if opts.stop_after_runs.is_some_and(|s| runs_this_call >= s) {
                bar.abandon();
                bail!("stopped after {runs_this_call} runs as asked (resume with --resume)");
            }
            let r = acc.header.runs_done;
            let (output, dt, pyramid_time) = render_run(
                &scene,
                spec,
                est,
                r,
                max_vertices,
                nstrat > 0,
                &lv,
                opts.defect,
            );
            if let Some(t) = pyramid_time {
                acc.header.pyramid_times.push(t);
            }
            if r == 0 {
                write_first_run(&partial, &name, &output.image)?;
            }
            update(&mut acc, &output, &reference, spec.epsilon, dt);
            acc.save(&ckpt)?;
            runs_this_call += 1;
            bar.inc(1);
        }
        accums.push(acc);
    }
    bar.finish_and_clear();

    let summary = write_store(
        spec,
        &partial,
        &scene,
        max_vertices,
        &ests,
        owner,
        &strategies,
        &accums,
        &reference,
        &lv,
    )?;
    std::fs::remove_dir_all(&state_dir).ok();
    publish(&out, &partial, &spec_json, &summary)?;
    Ok(out)
}

/// The checkpoints' and shards' identity of an experiment: a hash of the
/// spec as run and of the scene's identity, and the injected defect.
pub(crate) fn spec_hash(spec_json: &str, scene_id: &str, defect: Defect) -> String {
    format!(
        "{:016x}|{:?}",
        hash_key(&[hash_str(spec_json), hash_str(scene_id)]),
        defect
    )
}

/// Renders run `r` of `est` (seed hash(base seed, name, r)): the one
/// place a run's settings are made, for `run` and for shards. Returns the
/// render, the time of the estimator's own run alone, and, for the pyramid
/// owner, the time of the pyramid pass (same seed, so the same image, plus
/// every strategy's contribution; its snapshots carry the times of the
/// run alone).
#[allow(clippy::too_many_arguments)]
pub(crate) fn render_run(
    scene: &Scene,
    spec: &Spec,
    est: &Estimator,
    r: u32,
    max_vertices: u32,
    pyramid: bool,
    levels: &[u32],
    defect: Defect,
) -> (crate::transport::RenderOutput, f64, Option<f64>) {
    let seed = hash_key(&[spec.seed, hash_str(&est.name()), r as u64]);
    let mut st = RenderSettings::new(spec.spp, max_vertices, seed);
    st.snapshots = levels.to_vec();
    st.defect = defect;
    let t0 = Instant::now();
    let mut output = render(scene, est, &st, &|_| {});
    let dt = t0.elapsed().as_secs_f64();
    if !pyramid {
        return (output, dt, None);
    }
    let snapshot_times: Vec<f64> = output.snapshots.iter().map(|s| s.2).collect();
    st.pyramid = true;
    st.oracle = true;
    let t1 = Instant::now();
    output = render(scene, est, &st, &|_| {});
    let pt = t1.elapsed().as_secs_f64();
    for (s, t) in output.snapshots.iter_mut().zip(snapshot_times) {
        s.2 = t;
    }
    (output, dt, Some(pt))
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

/// Writes spec.json and summary.json into the finished `partial` folder
/// and swaps it in for `out` in one rename (a failure overwrites nothing).
pub(crate) fn publish(
    out: &Path,
    partial: &Path,
    spec_json: &str,
    summary: &super::Summary,
) -> Result<()> {
    write_bytes_atomically(&partial.join("spec.json"), spec_json.as_bytes())?;
    write_bytes_atomically(
        &partial.join("summary.json"),
        serde_json::to_string_pretty(summary)?.as_bytes(),
    )?;
    // Swap the finished folder in.
    let old = PathBuf::from(format!("{}.old", out.display()));
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    if out.exists() {
        std::fs::rename(out, &old)
            .with_context(|| format!("cannot move the previous {} aside", out.display()))?;
    }
    std::fs::rename(partial, out)
        .with_context(|| format!("cannot move {} to {}", partial.display(), out.display()))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).ok();
    }
    Ok(())
}

/// Folds one run into the accumulators. Runs are folded in the canonical
/// order (`shard`'s module docs): estimator by estimator, run 0, 1, …, R−1,
/// whether they were rendered here or read back from shards.
pub(crate) fn update(
    acc: &mut Accum,
    out: &crate::transport::RenderOutput,
    reference: &Reference,
    eps: f64,
    dt: f64,
) {
    acc.stats.add(&out.image);
    acc.err.add(&out.image, &reference.mean);
    for (k, (_, u, w)) in out.pyramid.iter().enumerate() {
        acc.pyramid[k].0.add(u);
        acc.pyramid[k].1.add(w);
    }
    for (k, m2) in out.oracle.iter().enumerate() {
        acc.oracle[k].add(m2);
    }
    let h = &mut acc.header;
    for (l, (_, img, t)) in out.snapshots.iter().enumerate() {
        let (mut mse, mut rel) = (0.0, 0.0);
        for (k, px) in img.data.iter().enumerate() {
            for c in 0..3 {
                let r = reference.mean[3 * k + c];
                let e = px[c] as f64 - r;
                mse += e * e;
                rel += e * e / (r * r + eps);
            }
        }
        let n = (img.data.len() * 3) as f64;
        h.level_mse[l] += mse / n;
        h.level_rel_mse[l] += rel / n;
        if h.level_mse_runs.len() <= l {
            h.level_mse_runs.resize(l + 1, Vec::new());
            h.level_rel_mse_runs.resize(l + 1, Vec::new());
        }
        h.level_mse_runs[l].push(mse / n);
        h.level_rel_mse_runs[l].push(rel / n);
        h.level_times[l].push(*t);
    }
    h.times.push(dt);
    h.rays += out.rays;
    h.nonfinite += out.nonfinite;
    if h.notes.is_empty() {
        h.notes = out.notes.clone();
    }
    h.runs_done += 1;
}

/// Renders (or finds in the cache) the reference of `spec` alone and
/// returns its cache folder (or the spec's EXR).
pub fn reference_only(
    spec: &Spec,
    spec_dir: Option<&Path>,
    opts: &RunOptions,
    force: bool,
) -> Result<(PathBuf, super::results::ReferenceInfo)> {
    spec.validate()?;
    let (scene, scene_id, max_vertices) = prepare_scene(spec, spec_dir)?;
    let cache = opts.reference_cache();
    let r = opts.reference(spec, spec_dir, &scene_id, &scene, max_vertices, force)?;
    let path = if r.info.key.is_empty() {
        PathBuf::from(r.info.source.trim_start_matches("file:"))
    } else {
        cache.join(&r.info.key)
    };
    Ok((path, r.info))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pyramid_rides_on_balance_when_listed() {
        let ests = |names: &[&str]| {
            names
                .iter()
                .map(|n| Estimator::parse(n).unwrap())
                .collect::<Vec<_>>()
        };
        assert_eq!(pyramid_owner(&ests(&["pt", "uniform", "balance"])), 2);
        assert_eq!(pyramid_owner(&ests(&["pt", "uniform", "power"])), 1);
        assert_eq!(pyramid_owner(&ests(&["pt", "nee"])), 0);
        assert_eq!(levels(16), vec![1, 2, 4, 8, 16]);
        assert_eq!(levels(6), vec![1, 2, 4, 6]);
    }
}

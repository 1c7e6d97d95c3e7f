//! `mislab merge <out>`: combines the shards in `<out>.shards/` into the
//! results store `<out>`, bit-identical to `mislab run` on one machine:
//! the units are folded in the canonical order (`shard`'s module docs)
//! with the same `checkpoint::update` and `reference::store_rendered`.
//!
//! Everything is checked before anything is written: every shard's
//! manifest (same N, same spec hash, no shard K ≥ N), every unit present
//! exactly once (a unit claimed by two shards is refused), and the spec
//! still giving the same hash (the scene file unchanged). Missing or
//! unfinished shards are listed with the `sbatch --array=…` line that
//! reruns only those. Checksums are tested as each unit is read; the store
//! is written to `<out>.partial`, read back and only then swapped in
//! (`run::publish`, the same path as `mislab run`: `outdir::OutDir` locks
//! `<out>` and replaces only a mislab store), so an error at any point
//! leaves `<out>` as it was.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::checkpoint::{update, Accum};
use super::outdir::OutDir;
use super::reference::{self, Reference};
use super::run::{
    carries_pyramid, class_memory_estimate, memory_estimate, publish, write_first_run,
};
use super::shard::{shards_dir, Manifest, Plan, Unit};
use super::unit_file;
use super::Spec;
use crate::stats::accum::PixelStats;
#[cfg(feature = "negative-controls")]
use crate::transport::bdpt::Defect;
use crate::transport::Estimator;

/// How to merge (not part of the spec).
#[derive(Clone, Debug, Default)]
pub struct MergeOptions {
    pub quiet: bool,
    /// Where references are cached; default `reference::cache_for(out)`.
    pub references: Option<PathBuf>,
    /// Replace `<out>` even when it is not a mislab store (`outdir::OutDir`).
    pub force: bool,
    /// Test-only injected defect the shards were rendered with.
    #[cfg(feature = "negative-controls")]
    #[doc(hidden)]
    pub defect: Defect,
}

impl MergeOptions {
    /// The injected defect's name, which ends the spec hash.
    fn defect_name(&self) -> String {
        #[cfg(feature = "negative-controls")]
        return format!("{:?}", self.defect);
        #[cfg(not(feature = "negative-controls"))]
        super::shard::NO_DEFECT.into()
    }
}

/// The shards found, checked for consistency.
struct Found {
    plan: Plan,
    shards: u32,
    /// unit → (shard, file)
    files: HashMap<Unit, (u32, PathBuf)>,
}

/// The `sbatch` line that reruns shards `missing` (sorted), given the
/// array script of `<out>.slurm/` when there is one.
pub fn rerun_line(out: &Path, missing: &[u32]) -> String {
    let list = missing
        .iter()
        .map(|k| k.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let script = PathBuf::from(format!("{}.slurm", out.display())).join("array.sbatch");
    format!("sbatch --array={list} {}", script.display())
}

fn find(out: &Path, opts: &MergeOptions) -> Result<Found> {
    let dir = shards_dir(out);
    let entries = std::fs::read_dir(&dir).with_context(|| {
        format!(
            "no shards to merge: cannot read {} (run `mislab run SPEC --shard K/N` first)",
            dir.display()
        )
    })?;
    let mut manifests: BTreeMap<u32, Option<Manifest>> = BTreeMap::new();
    for e in entries {
        let e = e?;
        let name = e.file_name().to_string_lossy().to_string();
        let Ok(k) = name.parse::<u32>() else { continue };
        let path = e.path().join("shard.json");
        manifests.insert(
            k,
            if path.is_file() {
                Some(Manifest::read(&path)?)
            } else {
                None
            },
        );
    }
    let first = manifests
        .values()
        .flatten()
        .next()
        .with_context(|| format!("no shard manifest (K/shard.json) in {}", dir.display()))?
        .clone();
    let n = first.shards;
    for (k, m) in manifests.iter() {
        let Some(m) = m else { continue };
        if m.shards != n {
            bail!(
                "shards made with different N: shard {} says {} shards, shard {k} says {}; rerun every shard with one N (delete {} first)",
                first.shard,
                n,
                m.shards,
                dir.display()
            );
        }
        if m.spec_hash != first.spec_hash {
            bail!(
                "shards of different specs: shard {} has spec hash {}, shard {k} has {}; delete {} and rerun the shards of one spec",
                first.shard,
                first.spec_hash,
                m.spec_hash,
                dir.display()
            );
        }
        if m.shard != *k {
            bail!(
                "{}/{k}/shard.json says it is shard {}",
                dir.display(),
                m.shard
            );
        }
    }
    if let Some(k) = manifests.keys().find(|&&k| k >= n) {
        bail!(
            "{}/{k} is shard {k}, but the shards were made with N = {n} (0..{})",
            dir.display(),
            n - 1
        );
    }
    let spec = Spec::parse(&first.spec, "the shards' spec")?;
    let plan = Plan::new(&spec, first.spec_dir.as_deref(), &opts.defect_name())?;
    if plan.spec_hash != first.spec_hash {
        bail!(
            "the shards have spec hash {}, but their spec now hashes to {} (the scene file or the renderer changed since); rerun the shards",
            first.spec_hash,
            plan.spec_hash
        );
    }
    // Every unit file of every shard, each unit exactly once.
    let mut files: HashMap<Unit, (u32, PathBuf)> = HashMap::new();
    for &k in manifests.keys() {
        let sd = dir.join(k.to_string());
        let mut names: Vec<PathBuf> = std::fs::read_dir(&sd)
            .with_context(|| format!("cannot read {}", sd.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "unit"))
            // `.<name>.<pid>.<n>.tmp.unit`: a write a killed task left behind
            .filter(|p| {
                !p.file_name()
                    .is_some_and(|f| f.to_string_lossy().starts_with('.'))
            })
            .collect();
        names.sort();
        for path in names {
            let h = unit_file::read_header(&path)?;
            if h.spec_hash != plan.spec_hash || h.shards != n {
                bail!(
                    "{} belongs to another spec or N (hash {}, {} shards)",
                    path.display(),
                    h.spec_hash,
                    h.shards
                );
            }
            if let Some((other, _)) = files.get(&h.unit) {
                bail!(
                    "two shards claim the same unit {}: shard {other} and shard {k} (delete the wrong copy)",
                    h.unit.file_name()
                );
            }
            files.insert(h.unit, (k, path));
        }
    }
    let assignment = plan.assignment(n);
    let mut missing: Vec<u32> = (0..n)
        .filter(|k| !matches!(manifests.get(k), Some(Some(m)) if m.complete))
        .collect();
    for (u, &k) in plan.units.iter().zip(&assignment) {
        if !files.contains_key(u) && !missing.contains(&k) {
            missing.push(k);
        }
    }
    missing.sort();
    if !missing.is_empty() {
        let describe = |k: u32| match manifests.get(&k) {
            None => format!("shard {k}: missing (never started)"),
            Some(None) => format!("shard {k}: no manifest (failed at start)"),
            Some(Some(m)) if !m.complete => {
                let done = m
                    .units
                    .iter()
                    .filter(|f| dir.join(k.to_string()).join(f).is_file())
                    .count();
                format!(
                    "shard {k}: incomplete, {done} of {} units (failed or still running)",
                    m.units.len()
                )
            }
            Some(Some(_)) => format!("shard {k}: unit files missing"),
        };
        let list: Vec<String> = missing.iter().map(|&k| describe(k)).collect();
        bail!(
            "cannot merge {}: {} of {n} shards are not complete:\n  {}\nrerun only those (units already written are kept, --resume):\n  {}\nthen merge again",
            out.display(),
            missing.len(),
            list.join("\n  "),
            rerun_line(out, &missing)
        );
    }
    Ok(Found {
        plan,
        shards: n,
        files,
    })
}

/// Reads one unit back (checksum tested): its render and time, or None
/// for a "cached" reference batch.
type Decoded = (crate::transport::RenderOutput, f64, Option<f64>);

fn load(found: &Found, unit: &Unit) -> Result<Option<Decoded>> {
    let (_, path) = &found.files[unit];
    let (h, payload) = unit_file::read(path)?;
    if h.content == "cached" {
        return Ok(None);
    }
    let decoded = unit_file::decode(&payload)
        .with_context(|| format!("{}: corrupt payload", path.display()))?;
    Ok(Some(decoded))
}

/// The reference: the spec's file, the cache, or the shards' batches
/// folded in order b = 0, 1, … and cached.
fn reference_of(out: &Path, found: &Found, opts: &MergeOptions) -> Result<Reference> {
    let p = &found.plan.prepared;
    let cache = opts
        .references
        .clone()
        .unwrap_or_else(|| reference::cache_for(out));
    let entry = reference::cache_entry(p, &cache);
    if p.spec.reference.path.is_some() || entry.2.join("info.json").is_file() {
        return reference::obtain(p, &cache, true, false);
    }
    let mut stats = PixelStats::new(p.pixels());
    let mut class_stats: Vec<PixelStats> = (0..p.class_count())
        .map(|_| PixelStats::new(p.pixels()))
        .collect();
    let mut nonfinite = 0;
    for batch in 0..p.spec.reference.batches {
        let unit = Unit::Reference { batch };
        match load(found, &unit)? {
            Some((out, _, _)) => {
                if out.classes.len() != class_stats.len() {
                    bail!(
                        "{}: {} path class images, the experiment has {}",
                        found.files[&unit].1.display(),
                        out.classes.len(),
                        class_stats.len()
                    );
                }
                nonfinite += out.nonfinite;
                stats.add(&out.image);
                for (s, img) in class_stats.iter_mut().zip(&out.classes) {
                    s.add(img);
                }
            }
            None => bail!(
                "reference batch {batch} was skipped as cached (shard {}), but the cache {} no longer holds it; rerun that shard without --resume",
                found.files[&unit].0,
                entry.2.display()
            ),
        }
    }
    let est = Estimator::parse(&p.spec.reference.estimator)?;
    reference::store_rendered(p, &est, &entry, &stats, &class_stats, nonfinite)
}

/// Merges `<out>.shards/` into `<out>` and returns `<out>`.
pub fn merge(out: &Path, opts: &MergeOptions) -> Result<PathBuf> {
    let found = find(out, opts)?;
    let plan = &found.plan;
    let p = &plan.prepared;
    let (w, h) = p.size();
    let pixels = p.pixels();
    if !opts.quiet {
        let mib = (memory_estimate(pixels, p.estimators.len(), p.strategies.len())
            + class_memory_estimate(pixels, p.estimators.len(), p.class_count()))
        .div_ceil(1 << 20);
        eprintln!(
            "merging {} shards of {} ({} units) into {}; accumulators need {mib} MiB",
            found.shards,
            p.spec.name,
            plan.units.len(),
            out.display()
        );
    }
    // Locked, and refused when `<out>` is not mislab's, before anything is
    // written.
    let dir = OutDir::open(out, opts.force)?;
    let reference = reference_of(out, &found, opts)?;
    dir.start(false)?;
    let mut accums = Vec::new();
    for (e, est) in p.estimators.iter().enumerate() {
        let nstrat = if carries_pyramid(p, e) {
            p.strategies.len()
        } else {
            0
        };
        let mut acc = Accum::new(&plan.spec_hash, pixels, p.levels.len(), nstrat)
            .with_classes(p.class_count())
            .with_run_blocks(p)
            .with_covariance(p.spec.spp >= 2);
        if p.per_length() {
            acc = acc.with_lengths(p.lengths());
        }
        for run in 0..p.spec.runs {
            let unit = Unit::Run {
                estimator: e,
                name: est.name(),
                run,
            };
            let (output, dt, pyramid_time) = load(&found, &unit)?
                .with_context(|| format!("{} holds no render", unit.file_name()))?;
            if output.image.width != w
                || output.pyramid.len() != nstrat
                || output.classes.len() != p.class_count()
            {
                bail!(
                    "{}: {}x{} with {} pyramid strategies and {} path classes, the experiment renders {w}x{h} with {nstrat} and {}",
                    found.files[&unit].1.display(),
                    output.image.width,
                    output.image.height,
                    output.pyramid.len(),
                    output.classes.len(),
                    p.class_count()
                );
            }
            if let Some(t) = pyramid_time {
                acc.header.pyramid_times.push(t);
            }
            if run == 0 {
                write_first_run(&dir.partial, &est.name(), &output.image)?;
            }
            update(&mut acc, &output, &reference, p.spec.epsilon, dt);
        }
        accums.push(acc);
    }
    publish(p, &dir, &plan.spec_json, &accums, &reference)?;
    Ok(dir.out.clone())
}

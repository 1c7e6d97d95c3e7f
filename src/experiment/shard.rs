//! Sharding an experiment: its units of work, their assignment to N
//! shards, and `mislab run SPEC --shard K/N`, which renders shard K's
//! units into `<out>.shards/K/`.
//!
//! **Units.** An experiment is the list, in canonical order, of the
//! reference's batches b = 0..B (when the reference is rendered, not read
//! from a file) followed by, estimator by estimator in spec order, the runs
//! r = 0..R. Every unit is independent: its seed depends only on the spec
//! and the unit (`run::render_run`, `reference::render_batch`).
//!
//! **Assignment** ([`assign`]) is a fixed rule of the spec alone: each
//! unit's expected cost ([`unit_cost`]) is estimated, units are taken in
//! order of decreasing cost (ties: canonical order) and each goes to the
//! shard with the least expected load so far (ties: the lowest K), the
//! "longest processing time first" rule. Every shard and `merge` compute
//! the same assignment.
//!
//! **Canonical accumulation order.** A unit's file holds what it rendered
//! exactly (f32 images, counts, times), not a partial sum. The accumulators
//! are only ever formed by folding units in canonical order, the same
//! Welford updates `checkpoint::update` and `PixelStats::add` apply on one
//! machine: reference batches b = 0, 1, …, then for every estimator runs
//! r = 0, 1, …, R−1. `mislab run` folds each unit right after rendering
//! it; `mislab merge` folds the units read back from the shards. Both give
//! the same bits, whatever N and whichever shard rendered which unit.
//!
//! **Shard folder** `<out>.shards/K/`: `shard.json` (the manifest: format
//! version, spec hash, K, N, the spec itself, its folder, the units of the
//! shard, and whether the shard completed) and one `<unit>.unit` file per
//! finished unit (`unit_file`). `--resume` keeps every unit file that reads
//! back whole (checksum) and renders only the others.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::results::slug;
use super::run::{render_run, spec_hash, RunOptions};
use super::unit_file::{self, UnitHeader};
use super::{reference, Prepared, Spec};
use crate::image::write_bytes_atomically;
use crate::transport::mis::Combination;
use crate::transport::Estimator;

/// The defect name of a spec hash without an injected defect.
pub const NO_DEFECT: &str = "None";

/// Version of the shard manifest format (`shard.json`).
pub const SHARD_FORMAT_VERSION: u32 = 1;
const SHARD_FORMAT: &str = "mislab-shard";

/// One independent unit of work of an experiment.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Unit {
    /// Batch `batch` of the reference.
    Reference { batch: u32 },
    /// Run `run` of the spec's estimator number `estimator` (`name`).
    Run {
        estimator: usize,
        name: String,
        run: u32,
    },
}

impl Unit {
    /// The unit's file name in its shard folder.
    pub fn file_name(&self) -> String {
        match self {
            Unit::Reference { batch } => format!("reference-b{batch:05}.unit"),
            Unit::Run {
                estimator,
                name,
                run,
            } => format!("run-e{estimator:02}-{}-r{run:05}.unit", slug(name)),
        }
    }
}

/// "K/N" from the command line: 0 ≤ K < N.
pub fn parse_shard(text: &str) -> Result<(u32, u32)> {
    let (k, n) = text
        .split_once('/')
        .with_context(|| format!("--shard '{text}': expected K/N, e.g. 0/4"))?;
    let k: u32 = k
        .trim()
        .parse()
        .with_context(|| format!("--shard '{text}': K must be a whole number"))?;
    let n: u32 = n
        .trim()
        .parse()
        .with_context(|| format!("--shard '{text}': N must be a whole number"))?;
    if n == 0 {
        bail!("--shard '{text}': N must be at least 1");
    }
    if k >= n {
        bail!(
            "--shard '{text}': K must be below N (shards are numbered 0..{})",
            n - 1
        );
    }
    Ok((k, n))
}

/// The shards folder of a results folder: `<out>.shards`.
pub fn shards_dir(out: &Path) -> PathBuf {
    PathBuf::from(format!("{}.shards", out.display()))
}

/// An experiment resolved far enough to list, assign and render its units.
pub struct Plan {
    /// The spec's scene and settings, validated (as `mislab run` makes them).
    pub prepared: Prepared,
    pub spec_json: String,
    pub spec_hash: String,
    /// Every unit, in canonical order.
    pub units: Vec<Unit>,
}

impl Plan {
    /// `defect`: the injected defect's name, which ends the spec hash
    /// ([`NO_DEFECT`] outside the negative controls).
    pub fn new(spec: &Spec, spec_dir: Option<&Path>, defect: &str) -> Result<Plan> {
        let prepared = Prepared::new(spec, spec_dir)?;
        let spec_json = serde_json::to_string_pretty(spec)?;
        let mut units = Vec::new();
        if spec.reference.path.is_none() {
            units.extend((0..spec.reference.batches).map(|batch| Unit::Reference { batch }));
        }
        for (e, est) in prepared.estimators.iter().enumerate() {
            units.extend((0..spec.runs).map(|run| Unit::Run {
                estimator: e,
                name: est.name(),
                run,
            }));
        }
        Ok(Plan {
            spec_hash: spec_hash(&spec_json, &prepared.scene_id, defect),
            prepared,
            spec_json,
            units,
        })
    }

    /// The shard of every unit (same order as `units`) for N shards.
    pub fn assignment(&self, n: u32) -> Vec<u32> {
        let costs: Vec<f64> = self.units.iter().map(|u| unit_cost(self, u)).collect();
        assign(&costs, n)
    }
}

/// Expected cost of one sample of `est` in ray-casting units, with M the
/// maximum vertex count: a single technique walks one subpath (pt: M) and
/// connects once per vertex (nee, families, C[i,j]: 2M; light tracing also
/// projects every light vertex: 2M); a combination walks both subpaths and
/// weighs all M(M+1)/2 strategies of every length (2M + M²/2). A rough
/// model, fixed so that every shard computes the same assignment; it only
/// has to rank costs, not predict times.
pub fn sample_cost(est: &Estimator, max_vertices: u32) -> f64 {
    let m = max_vertices as f64;
    match est {
        Estimator::FamilyI(-1) => m,
        Estimator::Nee => 1.5 * m,
        Estimator::Strategy(_) | Estimator::FamilyI(_) | Estimator::FamilyJ(_) => 2.0 * m,
        Estimator::Combined(_) => 2.0 * m + 0.5 * m * m,
    }
}

/// Expected cost of a unit: pixels × passes × the sample cost, the pyramid
/// owner's runs ×1.6 (the pyramid and the variance oracle; measured on
/// quick.json, balance with against without).
pub fn unit_cost(plan: &Plan, unit: &Unit) -> f64 {
    let p = &plan.prepared;
    let pixels = p.pixels() as f64;
    match unit {
        Unit::Reference { .. } => {
            let est = Estimator::parse(&p.spec.reference.estimator)
                .unwrap_or(Estimator::Combined(Combination::Balance));
            let per = (p.spec.reference.spp / p.spec.reference.batches.max(1)) as f64;
            pixels * per * sample_cost(&est, p.max_vertices())
        }
        Unit::Run { estimator, .. } => {
            let factor = if p.pyramid_owner == Some(*estimator) {
                1.6
            } else {
                1.0
            };
            let est = &p.estimators[*estimator];
            pixels * p.spec.spp as f64 * sample_cost(est, p.max_vertices()) * factor
        }
    }
}

/// Longest processing time first: units by decreasing cost (ties in
/// canonical order) each to the least-loaded shard (ties: lowest K).
pub fn assign(costs: &[f64], n: u32) -> Vec<u32> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; n as usize];
    let mut shard = vec![0u32; costs.len()];
    for u in order {
        let k = (0..n as usize)
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .expect("n >= 1");
        load[k] += costs[u];
        shard[u] = k as u32;
    }
    shard
}

/// `<out>.shards/K/shard.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    pub spec_hash: String,
    pub shard: u32,
    pub shards: u32,
    /// The spec as run (JSON text), so that `merge` needs nothing else.
    pub spec: String,
    /// The folder the spec's relative paths start from (absolute).
    pub spec_dir: Option<PathBuf>,
    /// File names of this shard's units, in canonical order.
    pub units: Vec<String>,
    /// True once every unit of the shard is written.
    pub complete: bool,
}

impl Manifest {
    pub fn read(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .with_context(|| format!("{}: corrupt shard manifest", path.display()))?;
        if m.format != SHARD_FORMAT || m.version != SHARD_FORMAT_VERSION {
            bail!(
                "{}: format {} version {}, this mislab reads {SHARD_FORMAT} version {SHARD_FORMAT_VERSION}",
                path.display(),
                m.format,
                m.version
            );
        }
        Ok(m)
    }

    fn write(&self, path: &Path) -> Result<()> {
        write_bytes_atomically(path, serde_json::to_string_pretty(self)?.as_bytes())
    }
}

/// Renders the units of shard `k` of `n` into `<out>.shards/K/` and
/// returns that folder. With `opts.resume`, unit files that read back whole
/// are kept; `opts.stop_after_runs` stops after that many rendered units
/// (tests of resuming).
pub fn run_shard(
    spec: &Spec,
    spec_dir: Option<&Path>,
    opts: &RunOptions,
    k: u32,
    n: u32,
) -> Result<PathBuf> {
    if n == 0 || k >= n {
        bail!("shard {k}/{n}: K must be below N and N at least 1");
    }
    // The spec's folder made absolute, so that the scene's identity (and
    // so the spec hash) is the same for every shard and for `merge`,
    // wherever they run from.
    // (`Path::parent` of a bare file name is "", which `absolute` refuses:
    // the working directory then.)
    let spec_dir = spec_dir
        .map(|d| {
            let d = if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            };
            std::path::absolute(d)
                .with_context(|| format!("cannot make the spec's folder {} absolute", d.display()))
        })
        .transpose()?;
    let plan = Plan::new(spec, spec_dir.as_deref(), &opts.defect_name())?;
    let out = opts.out_dir(spec);
    let dir = shards_dir(&out).join(k.to_string());
    let manifest_path = dir.join("shard.json");
    if opts.resume && manifest_path.is_file() {
        let old = Manifest::read(&manifest_path)?;
        if old.spec_hash != plan.spec_hash || old.shards != n {
            bail!(
                "{} was made for {} shards of spec hash {}, not {n} of {}; run without --resume to start this shard over",
                manifest_path.display(),
                old.shards,
                old.spec_hash,
                plan.spec_hash
            );
        }
    } else if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot clear {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let assignment = plan.assignment(n);
    let mine: Vec<&Unit> = plan
        .units
        .iter()
        .zip(&assignment)
        .filter(|(_, &s)| s == k)
        .map(|(u, _)| u)
        .collect();
    let mut manifest = Manifest {
        format: SHARD_FORMAT.into(),
        version: SHARD_FORMAT_VERSION,
        spec_hash: plan.spec_hash.clone(),
        shard: k,
        shards: n,
        spec: plan.spec_json.clone(),
        spec_dir: spec_dir.clone(),
        units: mine.iter().map(|u| u.file_name()).collect(),
        complete: false,
    };
    manifest.write(&manifest_path)?;
    let cache = opts.reference_cache(spec);
    let p = &plan.prepared;
    let ref_entry = reference::cache_entry(p, &cache);
    let (mut rendered, mut kept) = (0u32, 0u32);
    for unit in &mine {
        let path = dir.join(unit.file_name());
        if opts.resume && path.is_file() {
            if let Ok((h, _)) = unit_file::read(&path) {
                if h.unit == **unit && h.spec_hash == plan.spec_hash && h.shards == n {
                    kept += 1;
                    continue;
                }
            }
        }
        if opts.stop_after_runs.is_some_and(|s| rendered >= s) {
            bail!("stopped after {rendered} units as asked (resume with --resume)");
        }
        let mut header = UnitHeader {
            format: String::new(),
            version: 0,
            spec_hash: plan.spec_hash.clone(),
            shards: n,
            shard: k,
            unit: (*unit).clone(),
            content: "render".into(),
            payload_bytes: 0,
            checksum: String::new(),
        };
        let payload = match unit {
            Unit::Reference { .. } if ref_entry.2.join("info.json").is_file() => {
                header.content = "cached".into();
                Vec::new()
            }
            Unit::Reference { batch } => {
                let est = Estimator::parse(&p.spec.reference.estimator)?;
                let t0 = std::time::Instant::now();
                let out = reference::render_batch(p, &est, *batch);
                unit_file::encode(&out, t0.elapsed().as_secs_f64(), None)
            }
            Unit::Run { estimator, run, .. } => {
                let (out, dt, pt) = render_run(p, *estimator, *run, opts);
                unit_file::encode(&out, dt, pt)
            }
        };
        unit_file::write(&path, header, &payload)?;
        rendered += 1;
    }
    manifest.complete = true;
    manifest.write(&manifest_path)?;
    if !opts.quiet {
        eprintln!(
            "shard {k}/{n} of {}: {} units ({rendered} rendered, {kept} kept from before) in {}",
            spec.name,
            mine.len(),
            dir.display()
        );
    }
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_numbers_are_checked() {
        assert_eq!(parse_shard("2/7").unwrap(), (2, 7));
        assert!(parse_shard("3/3").is_err());
        assert!(parse_shard("0/0").is_err());
        assert!(parse_shard("1").is_err());
        assert!(parse_shard("-1/3").is_err());
    }

    /// Why a canonical order: merging per-shard partial sums (Chan et
    /// al.) gives the same statistics only up to rounding, so a merge of
    /// accumulators could not be bit-identical; folding the same units in
    /// the same order is.
    #[test]
    fn partial_sums_differ_in_the_last_bits_one_fold_order_does_not() {
        use crate::image::Image;
        use crate::stats::accum::PixelStats;
        let mut rng = crate::rng::Sampler::new(&[5]);
        let imgs: Vec<Image> = (0..7)
            .map(|_| Image {
                width: 4,
                height: 1,
                data: (0..4)
                    .map(|_| [rng.next_f32() * 3.0, rng.next_f32(), rng.next_f32() * 0.1])
                    .collect(),
            })
            .collect();
        let fold = |list: &[Image]| {
            let mut st = PixelStats::new(4);
            for i in list {
                st.add(i);
            }
            st
        };
        let all = fold(&imgs);
        assert_eq!(fold(&imgs), all);
        let mut split = fold(&imgs[..3]);
        split.merge(&fold(&imgs[3..]));
        assert!(split.mean != all.mean || split.m2 != all.m2);
        for (a, b) in split.m2.iter().zip(&all.m2) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
        }
    }

    #[test]
    fn assignment_balances_cost_better_than_round_robin() {
        // 4 expensive units and 12 cheap ones, the expensive ones first (as
        // a combination's runs follow a cheap estimator's in a spec)
        let costs: Vec<f64> = (0..16)
            .map(|u| if u % 4 == 0 { 10.0 } else { 1.0 })
            .collect();
        let load = |shards: &[u32]| {
            let mut l = [0.0f64; 4];
            for (u, &s) in shards.iter().enumerate() {
                l[s as usize] += costs[u];
            }
            l.iter().cloned().fold(0.0, f64::max)
        };
        let lpt = assign(&costs, 4);
        let round_robin: Vec<u32> = (0..16).map(|u| u % 4).collect();
        assert_eq!(load(&lpt), 13.0);
        assert_eq!(load(&round_robin), 40.0);
        // every unit assigned exactly once, deterministic
        assert_eq!(lpt, assign(&costs, 4));
        assert!(assign(&costs, 1).iter().all(|&s| s == 0));
    }
}

//! The accumulators of one estimator over its runs ([`Accum`]: per-pixel
//! mean and M2, squared error against the reference, largest sample, the
//! pyramid's and the variance oracle's statistics, the per-run block
//! means of the pyramid for the paired tests of `check`
//! (`check::paired::RunBlocks`), and the per-run figures in [`Header`])
//! and their checkpoint file: the header as one JSON line, then every
//! array as little-endian f64 (the run blocks last), so that `--resume`
//! continues bit-identically.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::prepared::Prepared;
use super::reference::Reference;
use crate::check::paired::RunBlocks;
use crate::check::CheckConfig;
use crate::image::write_bytes_atomically;
use crate::stats::accum::{from_bytes, to_bytes, ErrorStats, PixelStats};
use crate::transport::RenderOutput;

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
    /// Per run, the block means of every pyramid strategy (the pyramid
    /// owner only; `with_run_blocks`).
    pub run_blocks: Option<RunBlocks>,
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
            run_blocks: None,
        }
    }

    /// Also keeps the per-run block means of the pyramid strategies when
    /// it has any, at the block side `check` uses by default for this
    /// experiment (`CheckConfig::block_side`).
    pub(crate) fn with_run_blocks(mut self, p: &Prepared) -> Accum {
        if !self.pyramid.is_empty() {
            let (w, h) = p.size();
            let k = CheckConfig::default().block_side(p.spec.runs, p.spec.spp, w, h);
            self.run_blocks = Some(RunBlocks::new(w, h, k, self.pyramid.len()));
        }
        self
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

    pub(crate) fn save(&self, path: &Path) -> Result<()> {
        let mut bytes = serde_json::to_vec(&self.header)?;
        bytes.push(b'\n');
        for a in self.arrays() {
            bytes.extend(to_bytes(a));
        }
        if let Some(rb) = &self.run_blocks {
            bytes.extend(to_bytes(&rb.values));
        }
        write_bytes_atomically(path, &bytes)
    }

    pub(crate) fn load(path: &Path, mut fresh: Accum) -> Result<Accum> {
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
        let blocks = fresh
            .run_blocks
            .as_ref()
            .map_or(0, |rb| rb.per_run() * header.runs_done as usize);
        if values.len() != len * (4 + 4 * fresh.pyramid.len() + 2 * fresh.oracle.len()) + blocks {
            bail!(
                "checkpoint {} does not match the experiment's size",
                path.display()
            );
        }
        let (arrays, run_blocks) = values.split_at(values.len() - blocks);
        if let Some(rb) = fresh.run_blocks.as_mut() {
            rb.values = run_blocks.to_vec();
            rb.runs = header.runs_done;
        }
        let mut chunks = arrays.chunks_exact(len).map(|c| c.to_vec());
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

/// Folds one run into the accumulators.
pub(crate) fn update(
    acc: &mut Accum,
    out: &RenderOutput,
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
    if let Some(rb) = acc.run_blocks.as_mut() {
        let images: Vec<_> = out.pyramid.iter().map(|(_, u, w)| (u, w)).collect();
        rb.push_run(&images);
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

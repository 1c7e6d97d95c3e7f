//! The accumulators of one estimator over its runs ([`Accum`]: per-pixel
//! mean and M2, squared error against the reference, largest sample, the
//! pyramid's and the variance oracle's statistics, the per-run block
//! means of the pyramid for the paired tests of `check`
//! (`check::paired::RunBlocks`), and the per-run figures in [`Header`])
//! and their checkpoint file: the header as one JSON line, then every
//! array as little-endian f64 (the run blocks last), so that `--resume`
//! continues bit-identically.
//!
//! A checkpoint is validated before it is used ([`Accum::load`]): the
//! header's `checksum` (`unit_file::checksum`, 16 hex digits) must be that
//! of the arrays that follow, their length that of the experiment, every
//! per-run list as long as `runs_done` (at most the spec's runs) and every
//! per-level list as long as the experiment has levels, times and errors
//! finite and non-negative, M2 and squared errors non-negative (M2 up to
//! rounding). Otherwise `--resume` refuses it with the reason, the file
//! and what to do, instead of panicking or folding garbage into the result.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::decomposition::{length_sums, lengths_of};
use super::pilot_cost::PilotRuns;
use super::prepared::Prepared;
use super::reference::Reference;
use super::unit_file::checksum;
use crate::check::paired::RunBlocks;
use crate::check::CheckConfig;
use crate::image::write_bytes_atomically;
use crate::stats::accum::{from_bytes, to_bytes, ErrorStats, PixelStats};
use crate::transport::RenderOutput;

/// The per-run figures of one estimator, the checkpoint's header line.
#[derive(Clone, Serialize, Deserialize)]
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
    /// The pilots of `optimal` / `variance-aware` (their time is in
    /// `times` too).
    #[serde(default, skip_serializing_if = "PilotRuns::is_empty")]
    pub pilot: PilotRuns,
    /// With the in-pass covariance (`Accum::covariance`): per length, every
    /// run's image mean of it (its standard error over the runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub covariance_runs: Vec<Vec<f64>>,
    pub rays: u64,
    pub nonfinite: u64,
    pub notes: Vec<String>,
    /// `unit_file::checksum` of the arrays after the header line, as 16
    /// hex digits (set by [`Accum::save`]; empty in memory).
    #[serde(default)]
    pub checksum: String,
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
    /// Per path class ("other" last): the runs' class images and their
    /// squared error against the reference's class image (`with_classes`).
    pub classes: Vec<(PixelStats, ErrorStats)>,
    /// Per path length n = 2..=max: the stats of the estimator's length-n
    /// image (with the pyramid, the sum of that length's weighted images;
    /// else `RenderOutput::lengths`, `with_lengths`), for the decomposition
    /// and the distance to the optimum per length.
    pub lengths: Vec<PixelStats>,
    /// The pyramid owner's in-pass covariance per length
    /// (`RenderOutput::covariance`; `with_covariance`), over the runs.
    pub covariance: Vec<PixelStats>,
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
                pilot: PilotRuns::default(),
                covariance_runs: Vec::new(),
                rays: 0,
                nonfinite: 0,
                notes: Vec::new(),
                checksum: String::new(),
            },
            stats: PixelStats::new(pixels),
            err: ErrorStats::new(pixels),
            pyramid: (0..strategies)
                .map(|_| (PixelStats::new(pixels), PixelStats::new(pixels)))
                .collect(),
            oracle: (0..strategies).map(|_| PixelStats::new(pixels)).collect(),
            run_blocks: None,
            classes: Vec::new(),
            lengths: (0..lengths_of(strategies))
                .map(|_| PixelStats::new(pixels))
                .collect(),
            covariance: Vec::new(),
        }
    }

    /// The per-length images of an estimator without the pyramid too
    /// (`lengths` lengths n = 2..=lengths + 1; nothing to add when the
    /// pyramid gives them).
    pub(crate) fn with_lengths(mut self, lengths: usize) -> Accum {
        if self.lengths.is_empty() {
            let pixels = self.stats.mean.len() / 3;
            self.lengths = (0..lengths).map(|_| PixelStats::new(pixels)).collect();
        }
        self
    }

    /// The in-pass covariance of the pyramid owner (one per length), when
    /// `on` (runs of at least 2 spp).
    pub(crate) fn with_covariance(mut self, on: bool) -> Accum {
        if on && !self.pyramid.is_empty() {
            let pixels = self.stats.mean.len() / 3;
            self.covariance = (0..self.lengths.len())
                .map(|_| PixelStats::new(pixels))
                .collect();
            self.header.covariance_runs = vec![Vec::new(); self.lengths.len()];
        }
        self
    }

    /// The accumulators of `classes` path classes added.
    pub(crate) fn with_classes(mut self, classes: usize) -> Accum {
        let pixels = self.stats.mean.len() / 3;
        self.classes = (0..classes)
            .map(|_| (PixelStats::new(pixels), ErrorStats::new(pixels)))
            .collect();
        self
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
        for o in self
            .oracle
            .iter()
            .chain(&self.lengths)
            .chain(&self.covariance)
        {
            v.extend([&o.mean, &o.m2]);
        }
        for (s, e) in &self.classes {
            v.extend([&s.mean, &s.m2, &e.sq_err, &e.max]);
        }
        v
    }

    pub(crate) fn save(&self, path: &Path) -> Result<()> {
        let mut payload = Vec::new();
        for a in self.arrays() {
            payload.extend(to_bytes(a));
        }
        if let Some(rb) = &self.run_blocks {
            payload.extend(to_bytes(&rb.values));
        }
        let mut header = self.header.clone();
        header.checksum = format!("{:016x}", checksum(&payload));
        let mut bytes = serde_json::to_vec(&header)?;
        bytes.push(b'\n');
        bytes.extend(payload);
        write_bytes_atomically(path, &bytes)
    }

    /// Reads the checkpoint `path` into `fresh` (the accumulators of the
    /// experiment as [`Accum::new`] makes them, which give the sizes) after
    /// validating it against them and against the spec's `runs`.
    pub(crate) fn load(path: &Path, fresh: Accum, runs: u32) -> Result<Accum> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read checkpoint {}", path.display()))?;
        #[derive(Deserialize)]
        struct Identity {
            spec_hash: String,
        }
        let line = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
        if let Ok(id) = serde_json::from_slice::<Identity>(line) {
            if id.spec_hash != fresh.header.spec_hash {
                bail!(
                    "{} belongs to another version of the spec; run without --resume to start over",
                    path.display()
                );
            }
        }
        Accum::parse(&bytes, fresh, runs).map_err(|e| {
            anyhow::anyhow!(
                "checkpoint {} is corrupt: {e:#}; delete it (that estimator's runs are then redone) or run without --resume to start over",
                path.display()
            )
        })
    }

    fn parse(bytes: &[u8], mut fresh: Accum, runs: u32) -> Result<Accum> {
        let nl = bytes
            .iter()
            .position(|&b| b == b'\n')
            .context("no header line")?;
        let header: Header = serde_json::from_slice(&bytes[..nl]).context("header")?;
        let payload = &bytes[nl + 1..];
        let sum = format!("{:016x}", checksum(payload));
        if header.checksum != sum {
            bail!(
                "checksum {:?} in the header, {sum} of the {} bytes that follow (truncated or altered?)",
                header.checksum,
                payload.len()
            );
        }
        let len = fresh.stats.mean.len();
        let arrays = 4
            + 4 * fresh.pyramid.len()
            + 2 * (fresh.oracle.len() + fresh.lengths.len() + fresh.covariance.len())
            + 4 * fresh.classes.len();
        let blocks =
            (fresh.run_blocks.as_ref()).map_or(0, |rb| rb.per_run() * header.runs_done as usize);
        if payload.len() != 8 * (len * arrays + blocks) {
            bail!(
                "{} bytes of accumulators, the experiment's size needs {}",
                payload.len(),
                8 * (len * arrays + blocks)
            );
        }
        validate_header(
            &header,
            fresh.header.level_mse.len(),
            runs,
            !fresh.pyramid.is_empty(),
        )?;
        if header.covariance_runs.len() != fresh.covariance.len()
            || (header.covariance_runs.iter()).any(|v| v.len() != header.runs_done as usize)
        {
            bail!(
                "covariance_runs has {} lengths (the experiment {}) or not one entry per run",
                header.covariance_runs.len(),
                fresh.covariance.len()
            );
        }
        let values = from_bytes(payload);
        let (values, run_blocks) = values.split_at(len * arrays);
        if let Some(rb) = fresh.run_blocks.as_mut() {
            rb.values = run_blocks.to_vec();
            rb.runs = header.runs_done;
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
        for o in (fresh.oracle.iter_mut())
            .chain(fresh.lengths.iter_mut())
            .chain(fresh.covariance.iter_mut())
        {
            *o = PixelStats {
                n,
                mean: next(),
                m2: next(),
            };
        }
        for (s, e) in fresh.classes.iter_mut() {
            *s = PixelStats {
                n,
                mean: next(),
                m2: next(),
            };
            *e = ErrorStats {
                n,
                sq_err: next(),
                max: next(),
            };
        }
        check_stats("the image", &fresh.stats)?;
        if let Some(x) = fresh
            .err
            .sq_err
            .iter()
            .find(|x| !(x.is_finite() && **x >= 0.0))
        {
            bail!("a squared error of {x}");
        }
        if fresh
            .err
            .max
            .iter()
            .any(|x| x.is_nan() || *x == f64::INFINITY)
        {
            bail!("a largest sample that is NaN or infinite");
        }
        for (k, (u, w)) in fresh.pyramid.iter().enumerate() {
            check_stats(&format!("pyramid strategy {k}"), u)?;
            check_stats(&format!("pyramid strategy {k} (weighted)"), w)?;
        }
        for (k, o) in fresh.oracle.iter().enumerate() {
            check_stats(&format!("the oracle of pyramid strategy {k}"), o)?;
        }
        fresh.header = header;
        Ok(fresh)
    }
}

/// Lengths and ranges of a checkpoint header for `levels` convergence
/// levels and a spec of `runs` runs (`pyramid`: the estimator carries the
/// pyramid, one pass time per run).
fn validate_header(h: &Header, levels: usize, runs: u32, pyramid: bool) -> Result<()> {
    let r = h.runs_done as usize;
    if h.runs_done > runs {
        bail!("runs_done {} but the spec has {runs} runs", h.runs_done);
    }
    let per_run = |what: &str, v: &[f64]| -> Result<()> {
        if v.len() != r {
            bail!("{what} has {} entries for runs_done {r}", v.len());
        }
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            bail!("{what} holds {x}, not a finite non-negative number");
        }
        Ok(())
    };
    per_run("times", &h.times)?;
    if pyramid {
        per_run("pyramid_times", &h.pyramid_times)?;
    } else if !h.pyramid_times.is_empty() {
        bail!("pyramid_times for an estimator without the pyramid");
    }
    let lists: [(&str, &[Vec<f64>]); 3] = [
        ("level_times", &h.level_times),
        ("level_mse_runs", &h.level_mse_runs),
        ("level_rel_mse_runs", &h.level_rel_mse_runs),
    ];
    for (what, v) in lists {
        if v.len() != levels {
            bail!("{what} has {} levels, the experiment {levels}", v.len());
        }
        for (l, x) in v.iter().enumerate() {
            per_run(&format!("{what}[{l}]"), x)?;
        }
    }
    for (what, v) in [
        ("level_mse", &h.level_mse),
        ("level_rel_mse", &h.level_rel_mse),
    ] {
        if v.len() != levels {
            bail!("{what} has {} levels, the experiment {levels}", v.len());
        }
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            bail!("{what} holds {x}, not a finite non-negative number");
        }
    }
    Ok(())
}

/// Finite means and non-negative M2 (up to rounding of Welford's update).
fn check_stats(what: &str, s: &PixelStats) -> Result<()> {
    for (m, m2) in s.mean.iter().zip(&s.m2) {
        if !(m.is_finite() && m2.is_finite() && *m2 >= -1e-9 * (1.0 + m * m)) {
            bail!("{what} has a pixel of mean {m} and M2 {m2}");
        }
    }
    Ok(())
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
    for ((s, e), (img, r)) in acc
        .classes
        .iter_mut()
        .zip(out.classes.iter().zip(&reference.classes))
    {
        s.add(img);
        e.add(img, &r.0);
    }
    if !acc.lengths.is_empty() {
        let sums;
        let images = if out.lengths.is_empty() {
            sums = length_sums(&out.pyramid);
            &sums
        } else {
            &out.lengths
        };
        assert_eq!(images.len(), acc.lengths.len(), "one image per length");
        for (s, img) in acc.lengths.iter_mut().zip(images) {
            s.add(img);
        }
    }
    if !acc.covariance.is_empty() {
        assert_eq!(
            out.covariance.len(),
            acc.covariance.len(),
            "the in-pass covariance"
        );
        for ((s, runs), img) in (acc.covariance.iter_mut())
            .zip(acc.header.covariance_runs.iter_mut())
            .zip(&out.covariance)
        {
            s.add(img);
            let sum: f64 = img.data.iter().flatten().map(|&x| x as f64).sum();
            runs.push(sum / (3 * img.data.len()).max(1) as f64);
        }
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
    if let Some(t) = &out.pilot {
        h.pilot.add(t);
    }
    h.rays += out.rays;
    h.nonfinite += out.nonfinite;
    if h.notes.is_empty() {
        h.notes = out.notes.clone();
    }
    h.runs_done += 1;
}

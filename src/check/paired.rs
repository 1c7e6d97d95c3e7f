//! Paired strategy tests (test 2 with per-run data). Every strategy C_s of
//! path length n and the weighted sum Σ_{s'} w_{s'}·C_{s'} of that length
//! come from the same pyramid pass, so per run r and block b the
//! difference D_{r,b} = Ū_{s,r,b} − Σ_{s'} W̄_{s',r,b} (block means of the
//! unweighted and weighted images of run r) is one draw of a variable with
//! mean 0 when the MIS weights of every path sum to one and C_s is
//! unbiased. Over the R runs, t = D̄ / (s_D/√R) with R − 1 degrees of
//! freedom per block; over the image, the blocks' paired variances summed
//! (`image_paired_t`). The exact variance of the difference, where the unpaired
//! Welch test of `suite::strategies_agree` needs the Cauchy–Schwarz bound
//! (Σ sd)² for the sum and ignores the positive correlation between a
//! strategy and the sum that contains it (both conservative, both cost
//! power). The per-run block means are [`RunBlocks`], accumulated during
//! the runs (`experiment::checkpoint`) and stored as
//! `run_blocks.bin` (results/README.md).

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::data::CheckInput;
use super::suite::{clt_ok, Tally};
use super::welch::{
    block_moment, block_var, blocks, t_of_difference, Block, Estimate, Moment, TTest,
};
use super::{Scope, Test, Unit};
use crate::image::Image;

/// The per-run block means of every pyramid strategy: for run r,
/// strategy s (pyramid order), kind (0 unweighted, 1 weighted), tile t
/// (the `block`×`block` tiles of `welch::blocks` in row-major order, then
/// the whole image) and channel c, `values[(((r·S + s)·2 + kind)·T + t)·3 + c]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunBlocks {
    pub width: u32,
    pub height: u32,
    /// Block side k of the tiles.
    pub block: u32,
    /// Number of strategies S.
    pub strategies: usize,
    /// Completed runs R.
    pub runs: u32,
    #[serde(skip)]
    pub values: Vec<f64>,
}

impl RunBlocks {
    pub fn new(width: u32, height: u32, block: u32, strategies: usize) -> RunBlocks {
        RunBlocks {
            width,
            height,
            block: block.max(1),
            strategies,
            runs: 0,
            values: Vec::new(),
        }
    }

    /// The tiles, then the whole image as the last one.
    pub fn tiles(&self) -> Vec<Block> {
        let mut t = blocks(self.width, self.height, self.block);
        t.push(blocks(self.width, self.height, 0)[0]);
        t
    }

    /// Values per run: S · 2 · T · 3.
    pub fn per_run(&self) -> usize {
        self.strategies * 2 * self.tiles().len() * 3
    }

    /// Appends one run: the (unweighted, weighted) image of every strategy.
    pub fn push_run(&mut self, images: &[(&Image, &Image)]) {
        assert_eq!(images.len(), self.strategies, "one pair per strategy");
        let tiles = self.tiles();
        for (u, w) in images {
            for img in [u, w] {
                for b in &tiles {
                    self.values.extend(block_mean(img, b));
                }
            }
        }
        self.runs += 1;
    }

    /// Block mean of channel c of run r, strategy s, kind (0 unweighted,
    /// 1 weighted), tile t.
    pub fn get(&self, r: usize, s: usize, kind: usize, t: usize, c: usize) -> f64 {
        let nt = self.tiles().len();
        self.values[(((r * self.strategies + s) * 2 + kind) * nt + t) * 3 + c]
    }

    /// The file `run_blocks.bin`: this struct as one JSON line,
    /// then the values as little-endian f64.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = serde_json::to_vec(self).expect("plain struct");
        out.push(b'\n');
        for v in &self.values {
            out.extend(v.to_le_bytes());
        }
        out
    }

    /// Reads what [`to_bytes`](Self::to_bytes) wrote; errors say what is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<RunBlocks> {
        let nl = bytes
            .iter()
            .position(|&b| b == b'\n')
            .context("no header line")?;
        let mut rb: RunBlocks = serde_json::from_slice(&bytes[..nl]).context("corrupt header")?;
        let body = &bytes[nl + 1..];
        let expected = rb.runs as usize * rb.per_run();
        if body.len() != 8 * expected {
            bail!(
                "{} bytes of values, the header says {} runs of {} values",
                body.len(),
                rb.runs,
                rb.per_run()
            );
        }
        rb.values = body
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        Ok(rb)
    }
}

/// Mean over the pixels of `b` of each channel.
fn block_mean(img: &Image, b: &Block) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    for y in b.y..b.y + b.h {
        for x in b.x..b.x + b.w {
            let p = img.data[(y * img.width + x) as usize];
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
    }
    let n = (b.w * b.h).max(1) as f64;
    s.map(|v| v / n)
}

/// The paired t-test of mean(d) = 0 over the R per-run differences `d`:
/// t = d̄ / √(s²_d / R), R − 1 dof, the standard error floored at
/// `REL_SE_FLOOR`·`scale` (the size of the compared means) as in
/// `welch::welch`. None when every difference and the scale are zero.
pub fn paired_t(d: &[f64], scale: f64) -> Option<TTest> {
    if d.len() < 2 {
        return None;
    }
    let r = d.len() as f64;
    let mean = d.iter().sum::<f64>() / r;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (r - 1.0) / r;
    t_of_difference(mean, var, var * var / (r - 1.0), scale.abs())
}

/// Test 2, paired: for every length n and every strategy C_s of that
/// length with a non-zero image, the per-run difference between its
/// unweighted block mean and the sum of the weighted block means of
/// length n, tested by [`paired_t`] per channel of every tile of `rb`
/// (scope block) and of the whole image (scope image). The CLT guard
/// judges the strategy by its runs' variance and its variance oracle, the
/// sum by the variance of its per-run block means, and leaves out blocks
/// where a strategy of the length that contributes somewhere saw nothing
/// (as the unpaired test does).
pub(super) fn agree(tally: &mut Tally, input: &CheckInput, rb: &RunBlocks) {
    let max_rel_se = tally.max_rel_se;
    let all = rb.tiles();
    let runs = rb.runs as usize;
    let last = all.len() - 1;
    for n in 2..=input.max_vertices {
        let idx: Vec<usize> = (0..input.pyramid.len())
            .filter(|&k| input.pyramid[k].n() == n)
            .collect();
        let weighted: Vec<&Estimate> = idx
            .iter()
            .filter_map(|&k| input.pyramid[k].weighted.as_ref())
            .collect();
        if weighted.len() != idx.len() {
            continue;
        }
        let Some(sum) = Estimate::sum_bound(&weighted) else {
            continue;
        };
        let parts: Vec<&Estimate> = idx
            .iter()
            .map(|&k| &input.pyramid[k].unweighted)
            .filter(|u| !u.is_zero())
            .collect();
        let subject = format!("length n={n}");
        for (t, b) in all.iter().enumerate() {
            let scope = if t == last {
                Scope::Image
            } else {
                Scope::Block
            };
            for c in 0..3 {
                let parts_ok = parts.iter().all(|g| {
                    let m = block_moment(g, b, c);
                    m.mean != 0.0 || m.var != 0.0
                });
                // Σ_s' W̄_{s',r} per run, and the exact variance of its mean
                let sums: Vec<f64> = (0..runs)
                    .map(|r| idx.iter().map(|&q| rb.get(r, q, 1, t, c)).sum())
                    .collect();
                let m_sum = sums.iter().sum::<f64>() / runs as f64;
                let v_sum = sums.iter().map(|x| (x - m_sum).powi(2)).sum::<f64>()
                    / (runs as f64 - 1.0)
                    / runs as f64;
                let my = Moment {
                    mean: block_moment(&sum, b, c).mean,
                    var: v_sum,
                    var2_over_dof: 0.0,
                };
                for &s in &idx {
                    let st = &input.pyramid[s];
                    if st.unweighted.is_zero() {
                        continue;
                    }
                    let mx = block_moment(&st.unweighted, b, c);
                    let ox = (st.unweighted.oracle_var.as_ref()).map(|v| block_var(v, b, c));
                    if !(parts_ok
                        && clt_ok(&mx, ox, st.unweighted.dof, max_rel_se)
                        && clt_ok(&my, None, sum.dof, max_rel_se))
                    {
                        if mx.mean != my.mean || mx.var != my.var {
                            tally
                                .untestable
                                .push((Test::Agreement, scope, subject.clone(), *b));
                        }
                        continue;
                    }
                    let scale = mx.mean.abs().max(my.mean.abs());
                    let result = if scope == Scope::Image {
                        image_paired_t(rb, s, &idx, c, scale)
                    } else {
                        let d: Vec<f64> =
                            (0..runs).map(|r| rb.get(r, s, 0, t, c) - sums[r]).collect();
                        paired_t(&d, scale)
                    };
                    if let Some(result) = result {
                        tally.units.push(Unit {
                            test: Test::Agreement,
                            scope,
                            subject: subject.clone(),
                            label: format!("{} vs Σw(n={n}) (paired)", st.name()),
                            block: *b,
                            channel: c,
                            expected: my.mean,
                            result,
                        });
                    }
                }
            }
        }
    }
}

/// The image-scope paired test of strategy `s` against the weighted sum
/// of `length` (its strategies' indices), channel `c`: the image mean of
/// the differences is the pixel-weighted mean of the tiles' (ω_t = pixels
/// of tile t / pixels), its variance Σ ω_t² s²_t/R from every tile's own
/// paired variance s²_t (tiles independent, as the unpaired test assumes
/// of pixels), dof by Welch–Satterthwaite with Σ(ω_t² s²_t/R)²/(R − 1)
/// in the denominator. So the image test keeps the exact paired variance
/// within each tile and about T·(R − 1) degrees of freedom instead of
/// R − 1, whose Student quantile at a multiple-comparison level would
/// cost more power than the pairing gains. The standard error is floored
/// at `REL_SE_FLOOR`·`scale` as in [`paired_t`].
fn image_paired_t(
    rb: &RunBlocks,
    s: usize,
    length: &[usize],
    c: usize,
    scale: f64,
) -> Option<TTest> {
    let tiles = rb.tiles();
    let runs = rb.runs as f64;
    let total = (rb.width * rb.height) as f64;
    let (mut mean, mut var, mut v2) = (0.0, 0.0, 0.0);
    for (t, b) in tiles[..tiles.len() - 1].iter().enumerate() {
        let w = (b.w * b.h) as f64 / total;
        let d: Vec<f64> = (0..rb.runs as usize)
            .map(|r| {
                let sum: f64 = length.iter().map(|&q| rb.get(r, q, 1, t, c)).sum();
                rb.get(r, s, 0, t, c) - sum
            })
            .collect();
        let m = d.iter().sum::<f64>() / runs;
        let a = w * w * d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (runs - 1.0) / runs;
        mean += w * m;
        var += a;
        v2 += a * a / (runs - 1.0);
    }
    t_of_difference(mean, var, v2, scale.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_blocks_round_trip_and_paired_t() {
        let img = |v: f32| Image {
            width: 4,
            height: 2,
            data: (0..8).map(|k| [v + k as f32, v, 0.0]).collect(),
        };
        let mut rb = RunBlocks::new(4, 2, 2, 1);
        rb.push_run(&[(&img(1.0), &img(0.5))]);
        rb.push_run(&[(&img(2.0), &img(1.0))]);
        assert_eq!(rb.tiles().len(), 3);
        // tile 0 = pixels (0,0),(1,0),(0,1),(1,1) → k = 0,1,4,5, mean 2.5 + v
        assert_eq!(rb.get(0, 0, 0, 0, 0), 3.5);
        assert_eq!(rb.get(1, 0, 1, 2, 1), 1.0);
        let back = RunBlocks::from_bytes(&rb.to_bytes()).unwrap();
        assert_eq!(back, rb);
        assert!(RunBlocks::from_bytes(&rb.to_bytes()[..20]).is_err());
        // d = (1, 3): mean 2, s² = 2, se = 1, t = 2 with 1 dof
        let t = paired_t(&[1.0, 3.0], 0.0).unwrap();
        assert!((t.t - 2.0).abs() < 1e-12 && t.dof == 1.0, "{t:?}");
        assert!(paired_t(&[0.0, 0.0], 0.0).is_none());
    }
}

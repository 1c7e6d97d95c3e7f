//! The pilot of the estimators `optimal` and `variance-aware`
//! (docs/estimators.md): `pilot_spp` passes of BDPT before the render,
//! whose contributions (every strategy of every length, with the balance
//! shares q_k = p_k / Σ_u p_u of its path) are folded into per-pixel,
//! per-length moments, then solved into the tables the render weighs with
//! (`optimal` for the formulas).
//!
//! Per pixel P (where the contribution lands: its own pixel, or the
//! splat's) and path length n, with N = pilot_spp, a contribution of
//! strategy t with unweighted value F adds (balance-mixture estimates of
//! the integrals of `optimal`, one sample per strategy per pixel sample):
//!   A_ik += q_i q_k / N,  c_i += q_i / N,  b_i += F q_t q_i / N
//! for the unknowns i, k < n − 1 (the strategies with j ≥ 1, which stay in
//! their pixel; the splatted C[n−2,0] and C[n−1,−1] reach a pixel as a sum
//! of many rare samples, whose E[·]² term of the variance is 1/pixels of
//! the others: they get α = 0), and, for every strategy m able to produce
//! the path (F̄ the mean over the colour channels),
//!   M_m += F̄² q_t (q_t/q_m) / N,  I_m += F̄ q_t / N
//! (the variance oracle's second moment of C_m alone, and its mean).
//! `optimal` solves (A + diag(1 − c)) α = b per channel; it falls back to
//! balance (α = 0) where the pilot saw fewer than [`MIN_PATHS`]
//! contributions of that length in that pixel or the system is not
//! positive definite. `variance-aware` takes v_m = M_m / V_m with V_m =
//! M_m − I_m² (V_m = M_m for the splatted strategies, for the same
//! reason), v = 1 below `MIN_PATHS`.
//!
//! Seeds: the pilot's streams are `Sampler::new(&[hash(seed, PILOT),
//! pass, pixel])`, independent of the render's `[seed, pass, pixel]`.
//! `optimal:reused` uses the render's own seed: its pilot is exactly the
//! first `pilot_spp` passes of the render, the negative control of a
//! pilot that is not independent of the samples it weights.
//! `optimal:progressive` starts from the independent pilot and, before
//! passes 1, 2, 4, 8, … of the render, folds the run's earlier passes into
//! the same moments ([`Moments::add_passes`], re-tracing them with the
//! run's own streams, which gives the very same paths) and solves again:
//! α then depends on samples the estimate also contains, slightly biased.
//! Deterministic: tiles in parallel, folded in tile order.

use rayon::prelude::*;

use super::bdpt::{sample_pixel, Plan, Scratch, Sink};
use super::mis::Combination;
use super::optimal::{balance_shares, contribution, variance_aware_weight, variance_factor};
use super::strategy::Strategy;
use super::Estimator;
use crate::image::Image;
use crate::math::Rgb;
use crate::rng::{hash_key, Sampler};
use crate::scene::Scene;

/// Fewest pilot contributions of one length in one pixel for which the
/// pilot's moments are used (else balance).
pub const MIN_PATHS: f64 = 4.0;

/// Stream tag of the pilot's seeds.
const PILOT_STREAM: u64 = 0x70_696c_6f74;

/// What a weight rule with a pilot returns for one contribution.
pub enum Weighted {
    /// One weight for every channel (`variance-aware`).
    Scalar(f64),
    /// The weighted contribution per channel (`optimal`).
    Rgb(Rgb),
}

/// Offsets of one length's moments within a pixel's block.
#[derive(Clone, Copy, Debug)]
struct LengthBlock {
    /// Start of the block; A (m²), c (m), b (3m, [i][channel]), count (1),
    /// M (n+1), I (n+1) follow, m = n − 1.
    start: usize,
    /// Start of α (3m, [channel][i]) and v (n+1) in the tables.
    table: usize,
}

/// The layout of the per-pixel moments and tables, lengths 2..=max.
#[derive(Clone, Debug)]
struct Layout {
    blocks: Vec<LengthBlock>,
    stats: usize,
    table: usize,
}

impl Layout {
    fn new(max_vertices: usize) -> Layout {
        let (mut stats, mut table) = (0, 0);
        let blocks = (0..=max_vertices)
            .map(|n| {
                let b = LengthBlock {
                    start: stats,
                    table,
                };
                if n >= 2 {
                    let m = n - 1;
                    stats += m * m + 4 * m + 1 + 2 * (n + 1);
                    table += 3 * m + n + 1;
                }
                b
            })
            .collect();
        Layout {
            blocks,
            stats,
            table,
        }
    }
}

/// The solved pilot: α (optimal) and v (variance-aware) per pixel and
/// length, and what the report shows about it.
pub struct PilotTables {
    rule: Combination,
    layout: Layout,
    values: Vec<f64>,
    /// Seconds the pilot took (render and solve).
    pub seconds: f64,
    pub spp: u32,
    /// (pixel, length) pairs solved / fallen back to balance.
    pub solved: u64,
    pub fallbacks: u64,
    pub nonfinite: u64,
    width: u32,
    height: u32,
    max_vertices: usize,
}

impl PilotTables {
    /// The weight of a contribution of `st` landing in `pixel` with
    /// unweighted `value`, densities p_s and producibility `ok`.
    pub fn weigh(&self, st: Strategy, pixel: u32, value: Rgb, p: &[f64], ok: &[bool]) -> Weighted {
        let n = st.n();
        let t = st.s();
        let base = pixel as usize * self.layout.table + self.layout.blocks[n].table;
        let m = n - 1;
        let mut q = [0.0f64; 66]; // p.len() = n + 1 ≤ 65
        if !ok[t] || !balance_shares(p, ok, &mut q[..p.len()]) {
            return Weighted::Scalar(0.0);
        }
        match self.rule {
            Combination::VarianceAware => {
                let v = &self.values[base + 3 * m..base + 3 * m + n + 1];
                Weighted::Scalar(variance_aware_weight(t, p, ok, v))
            }
            _ => {
                let v = value.to_array();
                let c = |k: usize| {
                    let alpha = &self.values[base + k * m..base + (k + 1) * m];
                    contribution(alpha, t, v[k] as f64, &q[..p.len()]) as f32
                };
                Weighted::Rgb(Rgb::new(c(0), c(1), c(2)))
            }
        }
    }

    /// The tables as images: for `optimal` α of every unknown strategy
    /// (name `alpha.n{n}.C[i,j]`, RGB = channels), for `variance-aware`
    /// the factors v (`factor.n{n}.C[i,j]`, grey).
    pub fn images(&self) -> Vec<(String, Image)> {
        let npix = (self.width * self.height) as usize;
        let mut out = Vec::new();
        for n in 2..=self.max_vertices {
            let m = n - 1;
            let b = self.layout.blocks[n].table;
            let optimal = self.rule != Combination::VarianceAware;
            let count = if optimal { m } else { n + 1 };
            for s in 0..count {
                let st = Strategy::from_s(s, n);
                let mut img = Image::new(self.width, self.height);
                for (px, d) in img.data.iter_mut().enumerate().take(npix) {
                    let v = &self.values[px * self.layout.table + b..];
                    *d = if optimal {
                        [v[s] as f32, v[m + s] as f32, v[2 * m + s] as f32]
                    } else {
                        [v[3 * m + s] as f32; 3]
                    };
                }
                let kind = if optimal { "alpha" } else { "factor" };
                out.push((format!("{kind}.n{n}.{st}"), img));
            }
        }
        out
    }
}

/// Why the estimator named `name` is biased by construction (None: it is
/// not), for `check`: a pass of the statistical tests does not make it
/// unbiased.
pub fn biased_by_construction(name: &str) -> Option<&'static str> {
    match Estimator::parse(name).ok()?.rule()? {
        Combination::Optimal { reused: true, .. } => Some(
            "biased by construction: its pilot is the run's own first passes, so α depends on the samples it weighs (a negative control); a pass of the tests below only bounds the bias",
        ),
        Combination::Optimal { progressive: true, .. } => Some(
            "slightly biased by construction: α is re-solved from the run's earlier passes, so the later passes' weights depend on samples the estimate contains; a pass of the tests below only bounds the bias (the report's optimum is `optimal`, independent pilot)",
        ),
        _ => None,
    }
}

/// Does this rule weigh with a pilot?
pub fn needs_pilot(rule: Option<Combination>) -> bool {
    matches!(
        rule,
        Some(Combination::Optimal { .. }) | Some(Combination::VarianceAware)
    )
}

/// One pilot contribution: landing pixel, length, strategy, value, and
/// where its shares q are in the tile's arena.
struct Record {
    pixel: u32,
    st: Strategy,
    value: Rgb,
    q: usize,
}

/// The sink of a pilot tile: records every contribution.
#[derive(Default)]
struct PilotSink {
    records: Vec<Record>,
    q: Vec<f64>,
    nonfinite: u64,
}

impl Sink for PilotSink {
    fn add(&mut self, _st: Strategy, _splat: Option<u32>, _value: Rgb, _weight: f64) {}

    fn path(&mut self, st: Strategy, pixel: u32, value: Rgb, p: &[f64], ok: &[bool]) {
        if !value.is_finite() {
            self.nonfinite += 1;
            return;
        }
        let start = self.q.len();
        self.q.resize(start + p.len(), 0.0);
        if !ok[st.s()] || !balance_shares(p, ok, &mut self.q[start..]) {
            self.q.truncate(start);
            return;
        }
        self.records.push(Record {
            pixel,
            st,
            value,
            q: start,
        });
    }
}

/// Runs the pilot of `estimator` (a rule with a pilot) and solves it.
/// `seed`: the render's; `spp`: passes.
pub fn run(
    scene: &Scene,
    estimator: &Estimator,
    max_vertices: u32,
    seed: u64,
    spp: u32,
) -> PilotTables {
    run_keeping(scene, estimator, max_vertices, seed, spp).0
}

/// `run`, also returning the moments (`optimal:progressive` adds the
/// run's passes to them).
pub fn run_keeping(
    scene: &Scene,
    estimator: &Estimator,
    max_vertices: u32,
    seed: u64,
    spp: u32,
) -> (PilotTables, Moments) {
    let start = std::time::Instant::now();
    let rule = estimator.rule().expect("a combination");
    let pilot_seed = match rule {
        Combination::Optimal { reused: true, .. } => seed,
        _ => hash_key(&[seed, PILOT_STREAM]),
    };
    let mut m = Moments::new(scene, max_vertices);
    m.add_passes(scene, estimator, pilot_seed, 0..spp);
    let mut t = m.solve(rule);
    t.seconds = start.elapsed().as_secs_f64();
    t.spp = spp;
    (t, m)
}

/// The pilot's per-pixel, per-length sums (module doc) over `passes`
/// passes.
pub struct Moments {
    layout: Layout,
    stats: Vec<f64>,
    passes: u32,
    nonfinite: u64,
    width: u32,
    height: u32,
    max_vertices: usize,
}

impl Moments {
    pub fn new(scene: &Scene, max_vertices: u32) -> Moments {
        let cam = &scene.camera;
        let layout = Layout::new(max_vertices as usize);
        Moments {
            stats: vec![0.0f64; cam.pixel_count() * layout.stats],
            layout,
            passes: 0,
            nonfinite: 0,
            width: cam.width,
            height: cam.height,
            max_vertices: max_vertices as usize,
        }
    }

    /// Traces passes `passes` of the streams `[seed, pass, pixel]` and
    /// folds every contribution (deterministic: rows in parallel, folded
    /// in row order).
    pub fn add_passes(
        &mut self,
        scene: &Scene,
        estimator: &Estimator,
        seed: u64,
        passes: std::ops::Range<u32>,
    ) {
        let plan = Plan::new(scene, estimator, self.max_vertices as u32, false);
        let (w, h) = (self.width, self.height);
        let mut sinks: Vec<(Scratch, PilotSink)> = (0..h).map(|_| Default::default()).collect();
        for pass in passes {
            sinks
                .par_iter_mut()
                .enumerate()
                .for_each(|(py, (sc, sink))| {
                    sink.records.clear();
                    sink.q.clear();
                    for px in 0..w {
                        let pixel = py as u32 * w + px;
                        let mut sampler = Sampler::new(&[seed, pass as u64, pixel as u64]);
                        sample_pixel(&plan, &mut sampler, px, py as u32, sc, sink);
                    }
                });
            for (_, sink) in &sinks {
                self.nonfinite += sink.nonfinite;
                for r in &sink.records {
                    fold(&mut self.stats, &self.layout, r, &sink.q);
                }
            }
            for (_, sink) in sinks.iter_mut() {
                sink.nonfinite = 0;
            }
            self.passes += 1;
        }
    }

    /// The tables of `rule` from the moments so far (`seconds` and `spp`
    /// left to the caller).
    pub fn solve(&self, rule: Combination) -> PilotTables {
        let maxv = self.max_vertices;
        let (values, solved, fallbacks) =
            solve_all(&self.stats, &self.layout, maxv, self.passes.max(1) as f64);
        PilotTables {
            rule,
            layout: self.layout.clone(),
            values,
            seconds: 0.0,
            spp: self.passes,
            solved,
            fallbacks,
            nonfinite: self.nonfinite,
            width: self.width,
            height: self.height,
            max_vertices: maxv,
        }
    }
}

/// Adds one contribution's terms (module doc) to its pixel's moments.
fn fold(stats: &mut [f64], layout: &Layout, r: &Record, arena: &[f64]) {
    let n = r.st.n();
    let (m, t) = (n - 1, r.st.s());
    let q = &arena[r.q..r.q + n + 1];
    let base = r.pixel as usize * layout.stats + layout.blocks[n].start;
    let blk = &mut stats[base..base + m * m + 4 * m + 1 + 2 * (n + 1)];
    let f = r.value.to_array().map(|v| v as f64);
    let fbar = (f[0] + f[1] + f[2]) / 3.0;
    for i in 0..m {
        for k in 0..m {
            blk[i * m + k] += q[i] * q[k];
        }
        blk[m * m + i] += q[i];
        for c in 0..3 {
            blk[m * m + m + 3 * i + c] += f[c] * q[t] * q[i];
        }
    }
    blk[m * m + 4 * m] += 1.0;
    let moments = m * m + 4 * m + 1;
    for u in 0..=n {
        if q[u] > 0.0 {
            blk[moments + u] += fbar * fbar * q[t] * (q[t] / q[u]);
            blk[moments + n + 1 + u] += fbar * q[t];
        }
    }
}

/// α and v of every pixel and length from the moments (sums over
/// `passes` passes). Returns the tables and the (pixel, length) pairs
/// solved and fallen back to balance.
fn solve_all(stats: &[f64], layout: &Layout, maxv: usize, passes: f64) -> (Vec<f64>, u64, u64) {
    let npix = stats.len() / layout.stats.max(1);
    let mut values = vec![0.0; npix * layout.table];
    let counts: Vec<(u64, u64)> = values
        .par_chunks_mut(layout.table.max(1))
        .zip(stats.par_chunks(layout.stats.max(1)))
        .map(|(tab, st)| {
            let (mut solved, mut fell) = (0, 0);
            for n in 2..=maxv {
                let m = n - 1;
                let b = layout.blocks[n];
                let blk: Vec<f64> = st[b.start..b.start + m * m + 4 * m + 1 + 2 * (n + 1)]
                    .iter()
                    .map(|v| v / passes)
                    .collect();
                let tab = &mut tab[b.table..b.table + 3 * m + n + 1];
                let count = blk[m * m + 4 * m] * passes;
                let enough = count >= MIN_PATHS;
                let mut alpha = vec![0.0; 3 * m];
                let (a, c, rhs) = (
                    &blk[..m * m],
                    &blk[m * m..m * m + m],
                    &blk[m * m + m..m * m + 4 * m],
                );
                if enough && super::optimal::solve(a, c, rhs, m, 3, &mut alpha) {
                    solved += 1;
                } else {
                    alpha.iter_mut().for_each(|x| *x = 0.0);
                    fell += 1;
                }
                // [i][channel] → [channel][i]
                for i in 0..m {
                    for ch in 0..3 {
                        tab[ch * m + i] = alpha[i * 3 + ch];
                    }
                }
                let moments = m * m + 4 * m + 1;
                for u in 0..=n {
                    let (m2, mean) = (blk[moments + u], blk[moments + n + 1 + u]);
                    let var = if u + 2 <= n { m2 - mean * mean } else { m2 };
                    tab[3 * m + u] = if enough {
                        variance_factor(m2, var)
                    } else {
                        1.0
                    };
                }
            }
            (solved, fell)
        })
        .collect();
    let solved = counts.iter().map(|c| c.0).sum();
    let fell = counts.iter().map(|c| c.1).sum();
    (values, solved, fell)
}

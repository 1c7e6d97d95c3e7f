//! Chi-square goodness-of-fit test of a sampler against its density, in
//! the manner of pbrt-v4 and Mitsuba: a fine histogram of samples, the
//! expected count of every cell by numerical integration of the density,
//! cells with expected count < 5 pooled, an extra cell for samples the
//! sampler failed to produce (mass 1 − ∫pdf), Pearson's statistic and its
//! p-value (statrs' chi-square distribution).
//!
//! Details fixed here:
//! - Expected counts: adaptive quadtree cubature of every cell with 3×3
//!   Gauss–Legendre rules (directions: in (θ, φ) with the Jacobian sin θ),
//!   refined until the count is accurate to ~2 % of its standard deviation.
//! - The "missing" cell holds the `None` samples, expected n·max(0, 1 − ∫pdf).
//! - Invalid samples (non-finite, non-unit directions, points outside the
//!   square) are counted as observations with expected count zero, i.e.
//!   they go to the pooled cell, and are reported in `invalid_samples`.
//! - All cells with expected < 5 (including the missing cell when its
//!   expectation is that small) form one pooled cell; if the pool's own
//!   expectation is still below 5 it is merged into the regular cell with
//!   the smallest expectation.
//! - Density values that are negative or not finite count as zero.
//! - Pearson's X² = Σ (O − E)²/E over the remaining cells, dof = cells − 1,
//!   p = P(χ²_dof ≥ X²).

use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::math::{Vec2, Vec3};
use crate::rng::Sampler;

/// Minimum expected count of a cell in Pearson's statistic.
pub const MIN_EXPECTED: f64 = 5.0;

/// Deepest quadtree refinement of a cell in the adaptive integration.
pub const MAX_DEPTH: u32 = 12;

/// The outcome of one goodness-of-fit test.
#[derive(Clone, Debug)]
pub struct GofResult {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Cells merged into the pooled cell (expected count < 5).
    pub pooled_cells: usize,
    /// Samples that were neither `None` nor a valid point of the domain.
    pub invalid_samples: usize,
    /// ∫pdf over the domain by the numerical integration (1 for a sampler
    /// that never fails).
    pub integral: f64,
}

impl GofResult {
    /// Accept the null hypothesis (sampler matches pdf) at level `alpha`.
    pub fn passes(&self, alpha: f64) -> bool {
        self.p_value >= alpha
    }
}

/// Šidák-corrected per-test level for `m` tests at family-wise level
/// `alpha` (`stats::sidak::level`, re-exported for the samplers' tests).
pub use super::sidak::level as sidak;

/// 3-point Gauss–Legendre nodes and weights on [−1, 1].
const GL_X: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
const GL_W: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];

/// ∫∫ g over [x0,x1]×[y0,y1] by the 3×3 Gauss–Legendre product rule. Its
/// nodes are interior, so a density that jumps on a cell edge (a horizon at
/// θ = π/2, the border of the square) is never sampled on the wrong side.
fn gauss_2d(x0: f64, x1: f64, y0: f64, y1: f64, g: &dyn Fn(f64, f64) -> f64) -> f64 {
    let (cx, hx) = (0.5 * (x0 + x1), 0.5 * (x1 - x0));
    let (cy, hy) = (0.5 * (y0 + y1), 0.5 * (y1 - y0));
    let mut acc = 0.0;
    for (xi, wi) in GL_X.iter().zip(GL_W) {
        let x = cx + hx * xi;
        for (yj, wj) in GL_X.iter().zip(GL_W) {
            acc += wi * wj * g(x, cy + hy * yj);
        }
    }
    acc * hx * hy
}

/// 3×3 Simpson rule whose edge nodes are moved inside the cell by 1e-7 of
/// its width, so that each node lies on the cell's side of a jump on the edge.
fn simpson_2d(x0: f64, x1: f64, y0: f64, y1: f64, g: &dyn Fn(f64, f64) -> f64) -> f64 {
    const T: [f64; 3] = [1e-7, 0.5, 1.0 - 1e-7];
    const W: [f64; 3] = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0];
    let mut acc = 0.0;
    for (ti, wi) in T.iter().zip(W) {
        let x = x0 + (x1 - x0) * ti;
        for (tj, wj) in T.iter().zip(W) {
            acc += wi * wj * g(x, y0 + (y1 - y0) * tj);
        }
    }
    acc * (x1 - x0) * (y1 - y0)
}

/// Adaptive quadtree cubature: the rectangle's 3×3 Gauss estimate `whole`
/// is compared with the sum over its four quadrants and with an edge-inclusive
/// Simpson estimate; when either differs by more than `tol`, each quadrant is refined with tolerance `tol/2` (down to
/// [`MAX_DEPTH`]). Handles steps of the density inside a cell (a cone's
/// rim, the disk's border) and narrow lobes.
#[allow(clippy::too_many_arguments)]
fn adaptive_2d(
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    g: &dyn Fn(f64, f64) -> f64,
) -> f64 {
    let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let quads = [
        (x0, xm, y0, ym),
        (xm, x1, y0, ym),
        (x0, xm, ym, y1),
        (xm, x1, ym, y1),
    ];
    let parts = quads.map(|(a, b, c, d)| gauss_2d(a, b, c, d, g));
    let refined: f64 = parts.iter().sum();
    // Gauss nodes of both levels miss a band of ~11 % at the cell's edges,
    // where a step of the density would go unnoticed: the edge-inclusive
    // Simpson rule is a second witness.
    let simpson = simpson_2d(x0, x1, y0, y1, g);
    let err = (refined - whole).abs().max((refined - simpson).abs());
    if depth >= MAX_DEPTH || err <= tol {
        return refined;
    }
    quads
        .iter()
        .zip(parts)
        .map(|(&(a, b, c, d), w)| adaptive_2d(a, b, c, d, w, 0.5 * tol, depth + 1, g))
        .sum()
}

/// Probability mass of one histogram cell, to an accuracy (in counts) of
/// about 2 % of the cell's Poisson standard deviation, so that integration
/// error adds well under 0.01 per cell to Pearson's statistic.
/// Expected counts of a `rows × cols` grid of equal cells over
/// [0, row_extent] × [0, col_extent] (row-major), from the probability
/// `mass(r0, r1, c0, c1)` of each cell, and the total probability.
fn expected_counts(
    rows: usize,
    cols: usize,
    row_extent: f64,
    col_extent: f64,
    n: usize,
    mass: &dyn Fn(f64, f64, f64, f64) -> f64,
) -> (Vec<f64>, f64) {
    let (dr, dc) = (row_extent / rows as f64, col_extent / cols as f64);
    let mut expected = vec![0.0f64; rows * cols];
    let mut integral = 0.0;
    for r in 0..rows {
        for c in 0..cols {
            let (r0, c0) = (dr * r as f64, dc * c as f64);
            let m = mass(r0, r0 + dr, c0, c0 + dc);
            integral += m;
            expected[r * cols + c] = m * n as f64;
        }
    }
    (expected, integral)
}

fn cell_mass(x0: f64, x1: f64, y0: f64, y1: f64, n: usize, g: &dyn Fn(f64, f64) -> f64) -> f64 {
    let coarse = gauss_2d(x0, x1, y0, y1, g);
    let count = (coarse * n as f64).max(1.0);
    let tol = 0.02 * count.sqrt() / (n.max(1) as f64);
    adaptive_2d(x0, x1, y0, y1, coarse, tol, 0, g)
}

/// Pearson's test from observed counts, expected counts (same length), the
/// missing cell (expected n·(1 − ∫pdf) of the `n` samples: the mass the
/// density leaves outside the domain), and the invalid samples (expected
/// zero).
fn pearson(
    observed: &[u64],
    expected: &[f64],
    missing_obs: u64,
    n: usize,
    invalid: u64,
    integral: f64,
) -> GofResult {
    let missing_exp = n as f64 * (1.0 - integral).max(0.0);
    let mut cells: Vec<(f64, f64)> = Vec::with_capacity(observed.len() + 1);
    let mut pool = (invalid as f64, 0.0f64);
    let mut pooled_cells = 0usize;
    let all = observed
        .iter()
        .zip(expected)
        .map(|(&o, &e)| (o as f64, e))
        .chain(std::iter::once((missing_obs as f64, missing_exp)));
    for (o, e) in all {
        if e < MIN_EXPECTED {
            pool.0 += o;
            pool.1 += e;
            pooled_cells += 1;
        } else {
            cells.push((o, e));
        }
    }
    if pool.1 >= MIN_EXPECTED {
        cells.push(pool);
    } else if pool.0 > 0.0 || pool.1 > 0.0 {
        match cells
            .iter_mut()
            .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
        {
            Some(c) => {
                c.0 += pool.0;
                c.1 += pool.1;
            }
            None => cells.push(pool),
        }
    }
    let statistic: f64 = cells
        .iter()
        .map(|&(o, e)| {
            if e > 0.0 {
                (o - e) * (o - e) / e
            } else {
                f64::INFINITY
            }
        })
        .sum();
    let dof = cells.len().saturating_sub(1);
    let p_value = if !statistic.is_finite() {
        0.0
    } else if dof == 0 {
        // A single cell carries no information about the shape.
        1.0
    } else {
        ChiSquared::new(dof as f64)
            .map(|d| d.sf(statistic))
            .unwrap_or(0.0)
    };
    GofResult {
        statistic,
        dof,
        p_value,
        pooled_cells,
        invalid_samples: invalid as usize,
        integral,
    }
}

/// Directions on the unit sphere: histogram over θ ∈ [0, π] × φ ∈ [0, 2π)
/// with `theta_bins × phi_bins` cells; `sample` returns `None` when the
/// sampler produces nothing; `pdf` is the claimed solid-angle density.
pub fn direction_gof<S, P>(
    n: usize,
    theta_bins: usize,
    phi_bins: usize,
    seed: u64,
    mut sample: S,
    pdf: P,
) -> GofResult
where
    S: FnMut(&mut Sampler) -> Option<Vec3>,
    P: Fn(Vec3) -> f64,
{
    assert!(
        theta_bins > 0 && phi_bins > 0,
        "direction_gof: empty histogram"
    );
    use std::f64::consts::PI;
    let mut rng = Sampler::new(&[0x0063_6869_3264_6972, seed]);
    let mut observed = vec![0u64; theta_bins * phi_bins];
    let (mut missing, mut invalid) = (0u64, 0u64);
    for _ in 0..n {
        match sample(&mut rng) {
            None => missing += 1,
            Some(w) => {
                let len2 = w.length_squared();
                if !w.is_finite() || (len2 - 1.0).abs() > 1e-3 {
                    invalid += 1;
                    continue;
                }
                let w = w.as_dvec3() / (len2 as f64).sqrt();
                let theta = w.z.clamp(-1.0, 1.0).acos();
                let mut phi = w.y.atan2(w.x);
                if phi < 0.0 {
                    phi += 2.0 * PI;
                }
                let ti = ((theta / PI * theta_bins as f64) as usize).min(theta_bins - 1);
                let pj = ((phi / (2.0 * PI) * phi_bins as f64) as usize).min(phi_bins - 1);
                observed[ti * phi_bins + pj] += 1;
            }
        }
    }
    let g = |theta: f64, phi: f64| {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let w = Vec3::new((st * cp) as f32, (st * sp) as f32, ct as f32);
        let p = pdf(w);
        if p.is_finite() && p > 0.0 {
            p * st
        } else {
            0.0
        }
    };
    // rows: θ over [0, π], columns: φ over [0, 2π); g takes (θ, φ)
    let (expected, integral) =
        expected_counts(theta_bins, phi_bins, PI, 2.0 * PI, n, &|r0, r1, c0, c1| {
            cell_mass(r0, r1, c0, c1, n, &g)
        });
    pearson(&observed, &expected, missing, n, invalid, integral)
}

/// Points in the unit square [0,1)²: histogram with `bins_x × bins_y`
/// cells; `pdf` is the claimed density on the square.
pub fn square_gof<S, P>(
    n: usize,
    bins_x: usize,
    bins_y: usize,
    seed: u64,
    mut sample: S,
    pdf: P,
) -> GofResult
where
    S: FnMut(&mut Sampler) -> Option<Vec2>,
    P: Fn(Vec2) -> f64,
{
    assert!(bins_x > 0 && bins_y > 0, "square_gof: empty histogram");
    let mut rng = Sampler::new(&[0x0063_6869_3273_7172, seed]);
    let mut observed = vec![0u64; bins_x * bins_y];
    let (mut missing, mut invalid) = (0u64, 0u64);
    for _ in 0..n {
        match sample(&mut rng) {
            None => missing += 1,
            Some(p) => {
                if !p.is_finite() || p.x < 0.0 || p.y < 0.0 || p.x >= 1.0 || p.y >= 1.0 {
                    invalid += 1;
                    continue;
                }
                let i = ((p.x as f64 * bins_x as f64) as usize).min(bins_x - 1);
                let j = ((p.y as f64 * bins_y as f64) as usize).min(bins_y - 1);
                observed[j * bins_x + i] += 1;
            }
        }
    }
    let g = |x: f64, y: f64| {
        let p = pdf(Vec2::new(x as f32, y as f32));
        if p.is_finite() && p > 0.0 {
            p
        } else {
            0.0
        }
    };
    // rows: y, columns: x, both over [0, 1); g takes (x, y)
    let (expected, integral) = expected_counts(bins_y, bins_x, 1.0, 1.0, n, &|r0, r1, c0, c1| {
        cell_mass(c0, c1, r0, r1, n, &g)
    });
    pearson(&observed, &expected, missing, n, invalid, integral)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Significance level 0.01; fixed seeds.
    #[test]
    fn uniform_square_passes_and_skewed_pdf_fails() {
        let ok = square_gof(100_000, 20, 20, 1, |r| Some(r.next_2d()), |_| 1.0);
        assert!(ok.passes(0.01), "{ok:?}");
        // Negative control: density 2x on [0,1) claimed for uniform points.
        let bad = square_gof(
            100_000,
            20,
            20,
            1,
            |r| Some(r.next_2d()),
            |p| 2.0 * p.x as f64,
        );
        assert!(!bad.passes(0.01), "{bad:?}");
    }
}

//! Chi-square goodness-of-fit test of a sampler against its density, in
//! the manner of pbrt-v4 and Mitsuba: a fine histogram of samples, the
//! expected count of every cell by numerical integration of the density,
//! cells with expected count < 5 pooled, an extra cell for samples the
//! sampler failed to produce (mass 1 − ∫pdf), Pearson's statistic and its
//! p-value (statrs' chi-square distribution).

use crate::math::{Vec2, Vec3};
use crate::rng::Sampler;

/// The outcome of one goodness-of-fit test.
#[derive(Clone, Debug)]
pub struct GofResult {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Cells merged into the pooled cell (expected count < 5).
    pub pooled_cells: usize,
}

impl GofResult {
    /// Accept the null hypothesis (sampler matches pdf) at level `alpha`.
    pub fn passes(&self, alpha: f64) -> bool {
        self.p_value >= alpha
    }
}

/// Šidák-corrected per-test level for `m` tests at family-wise level `alpha`.
pub fn sidak(alpha: f64, m: usize) -> f64 {
    1.0 - (1.0 - alpha).powf(1.0 / m as f64)
}

/// Directions on the unit sphere: histogram over θ ∈ [0, π] × φ ∈ [0, 2π)
/// with `theta_bins × phi_bins` cells; `sample` returns `None` when the
/// sampler produces nothing; `pdf` is the claimed solid-angle density.
pub fn direction_gof<S, P>(
    n: usize,
    theta_bins: usize,
    phi_bins: usize,
    seed: u64,
    sample: S,
    pdf: P,
) -> GofResult
where
    S: FnMut(&mut Sampler) -> Option<Vec3>,
    P: Fn(Vec3) -> f64,
{
    let _ = (n, theta_bins, phi_bins, seed, sample, pdf);
    todo!("sampling helper")
}

/// Points in the unit square [0,1)²: histogram with `bins_x × bins_y`
/// cells; `pdf` is the claimed density on the square.
pub fn square_gof<S, P>(
    n: usize,
    bins_x: usize,
    bins_y: usize,
    seed: u64,
    sample: S,
    pdf: P,
) -> GofResult
where
    S: FnMut(&mut Sampler) -> Option<Vec2>,
    P: Fn(Vec2) -> f64,
{
    let _ = (n, bins_x, bins_y, seed, sample, pdf);
    todo!("sampling helper")
}

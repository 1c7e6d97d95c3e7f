//! The statistics of `check`: estimates with the variance of their mean,
//! aggregation over k×k blocks, Welch's two-sample t-test with
//! Welch–Satterthwaite degrees of freedom, and the conversion of a t-statistic to a standard-normal z-score with the same
//! tail probability (for the histogram and Q–Q plot).

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};

use crate::image::Image;

/// Relative floor on a standard error: float32 storage and rounding make
/// nominally deterministic pixels (a furnace pixel of C[-1,1]) differ from
/// their expectation by ~1e-7 relative; a bias below 1e-5 relative is
/// below anything the check is meant to see.
pub const REL_SE_FLOOR: f64 = 1e-5;

/// Largest |z| reported (a p-value of 0 in double precision).
pub const Z_CAP: f64 = 40.0;

/// An image of means with the variance of each mean and its degrees of
/// freedom: for R runs, `var_mean` = s²_p / R with R − 1 dof; for a
/// reference of B batches, its variance image with B − 1 dof; for an
/// analytic answer, zero variance (dof = ∞ is represented by `dof` = 0 and
/// zero variance).
#[derive(Clone, Debug)]
pub struct Estimate {
    pub mean: Image,
    pub var_mean: Image,
    pub dof: f64,
    /// The variance oracle's variance of the mean (`CheckInput::apply_oracle`),
    /// which only the CLT guard uses; None where there is none.
    pub oracle_var: Option<Image>,
}

impl Estimate {
    /// From a run mean and the variance of ONE run's estimate over `runs` runs.
    pub fn from_runs(mean: Image, one_run_variance: &Image, runs: u32) -> Estimate {
        let r = runs.max(1) as f32;
        let var_mean = Image {
            width: one_run_variance.width,
            height: one_run_variance.height,
            data: one_run_variance
                .data
                .iter()
                .map(|v| [v[0] / r, v[1] / r, v[2] / r])
                .collect(),
        };
        Estimate {
            mean,
            var_mean,
            dof: runs.saturating_sub(1) as f64,
            oracle_var: None,
        }
    }

    /// A known constant image (zero variance).
    pub fn constant(width: u32, height: u32, value: f64) -> Estimate {
        let v = value as f32;
        Estimate {
            mean: Image {
                width,
                height,
                data: vec![[v; 3]; (width * height) as usize],
            },
            var_mean: Image::new(width, height),
            dof: 0.0,
            oracle_var: None,
        }
    }

    /// The per-pixel sum of several estimates of the same runs (e.g. the
    /// weighted strategy images of one path length). Their covariances are
    /// unknown, so the variance is the Cauchy–Schwarz bound
    /// Var(Σ X_k) ≤ (Σ_k sd(X_k))², with the smallest dof of the parts:
    /// conservative.
    pub fn sum_bound(parts: &[&Estimate]) -> Option<Estimate> {
        let first = parts.first()?;
        let (w, h) = (first.mean.width, first.mean.height);
        let mut mean = Image::new(w, h);
        let mut sd = vec![[0.0f64; 3]; mean.data.len()];
        for p in parts {
            for (k, (m, v)) in p.mean.data.iter().zip(&p.var_mean.data).enumerate() {
                for c in 0..3 {
                    mean.data[k][c] += m[c];
                    sd[k][c] += (v[c].max(0.0) as f64).sqrt();
                }
            }
        }
        let var_mean = Image {
            width: w,
            height: h,
            data: sd
                .iter()
                .map(|s| {
                    [
                        (s[0] * s[0]) as f32,
                        (s[1] * s[1]) as f32,
                        (s[2] * s[2]) as f32,
                    ]
                })
                .collect(),
        };
        let dof = parts.iter().map(|p| p.dof).fold(f64::INFINITY, f64::min);
        Some(Estimate {
            mean,
            var_mean,
            dof,
            oracle_var: None,
        })
    }

    /// Is every pixel exactly zero, variance included (a strategy that
    /// cannot produce any path of the scene)?
    pub fn is_zero(&self) -> bool {
        self.mean.data.iter().all(|p| p.iter().all(|&c| c == 0.0))
            && self
                .var_mean
                .data
                .iter()
                .all(|p| p.iter().all(|&c| c == 0.0))
    }
}

/// One channel of one block: the mean of the pixel means, the variance of
/// that mean (pixels assumed independent: exact for estimators whose
/// contributions stay in their own pixel, and for single strategies, whose
/// light subpaths each splat to one pixel; second order for combinations
/// that splat one light path to several pixels of the same block), and
/// Σ a²/ν of the Welch–Satterthwaite formula.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moment {
    pub mean: f64,
    pub var: f64,
    pub var2_over_dof: f64,
}

/// A rectangle of pixels: origin and size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Block {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

impl Block {
    /// The pixel in the middle, for "worst pixel" columns.
    pub fn centre(&self) -> (u32, u32) {
        (self.x + self.w / 2, self.y + self.h / 2)
    }
}

/// k×k blocks covering a width × height image in row-major order (the
/// last row/column of blocks is smaller when k does not divide the size).
/// k = 0 means one block, the whole image.
pub fn blocks(width: u32, height: u32, k: u32) -> Vec<Block> {
    if k == 0 {
        return vec![Block {
            x: 0,
            y: 0,
            w: width,
            h: height,
        }];
    }
    let mut v = Vec::new();
    for y in (0..height).step_by(k as usize) {
        for x in (0..width).step_by(k as usize) {
            v.push(Block {
                x,
                y,
                w: k.min(width - x),
                h: k.min(height - y),
            });
        }
    }
    v
}

/// Block mean of channel `c`: m_b = (1/n) Σ m_p, Var = (1/n²) Σ v_p,
/// Σ a²/ν = Σ (v_p/n²)²/ν (Welch–Satterthwaite).
pub fn block_moment(e: &Estimate, b: &Block, c: usize) -> Moment {
    let n = (b.w * b.h) as f64;
    let w = e.mean.width;
    let (mut s, mut v, mut v2) = (0.0, 0.0, 0.0);
    for y in b.y..b.y + b.h {
        for x in b.x..b.x + b.w {
            let k = (y * w + x) as usize;
            s += e.mean.data[k][c] as f64;
            let a = (e.var_mean.data[k][c].max(0.0) as f64) / (n * n);
            v += a;
            if e.dof > 0.0 {
                v2 += a * a / e.dof;
            }
        }
    }
    Moment {
        mean: s / n,
        var: v,
        var2_over_dof: v2,
    }
}

/// Block variance of the mean of channel `c` of a per-pixel variance
/// image (as in [`block_moment`]).
pub fn block_var(var: &Image, b: &Block, c: usize) -> f64 {
    let n = (b.w * b.h) as f64;
    let mut v = 0.0;
    for y in b.y..b.y + b.h {
        for x in b.x..b.x + b.w {
            v += var.data[(y * var.width + x) as usize][c].max(0.0) as f64;
        }
    }
    v / (n * n)
}

/// The outcome of one two-sample comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TTest {
    /// (x − y) / se.
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom (∞ when no variance is estimated).
    pub dof: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Standard-normal score with the same two-sided tail, signed like t.
    pub z: f64,
    /// x − y.
    pub diff: f64,
    /// The standard error of x − y the statistic divides by (floor
    /// included); what the minimum detectable bias is computed from
    /// (`check::power`).
    pub se: f64,
}

/// Welch's t-test of mean(x) = mean(y):
/// t = (x̄ − ȳ) / √(V_x + V_y), ν = (V_x + V_y)² / (Σ a²/ν)_x+y
/// (Welch–Satterthwaite), p = 2·P(T_ν > |t|). The standard error has the
/// floor `REL_SE_FLOOR`·max(|x̄|, |ȳ|). Returns None when both sides are
/// exactly zero with zero variance (nothing to test: a black pixel).
pub fn welch(x: &Moment, y: &Moment) -> Option<TTest> {
    t_of_difference(
        x.mean - y.mean,
        x.var + y.var,
        x.var2_over_dof + y.var2_over_dof,
        x.mean.abs().max(y.mean.abs()),
    )
}

/// The t-test of a difference `diff` = 0 with variance `var` and
/// Welch–Satterthwaite denominator `var2_over_dof` (Σ a²/ν; ν = var²/that,
/// ∞ when 0): the standard error √var floored at `REL_SE_FLOOR`·`scale`
/// (the size of the compared means). A zero standard error with a
/// difference, or a non-finite input, is a certain failure; None when
/// difference, variance and scale are all zero. Shared by [`welch`] and
/// the paired tests (`check::paired`).
pub fn t_of_difference(diff: f64, var: f64, var2_over_dof: f64, scale: f64) -> Option<TTest> {
    if var == 0.0 && diff == 0.0 && scale == 0.0 {
        return None;
    }
    let floor = REL_SE_FLOOR * scale;
    let se = (var + floor * floor).sqrt();
    if se.is_nan() || se <= 0.0 || !se.is_finite() || !diff.is_finite() {
        return Some(TTest {
            t: f64::INFINITY,
            dof: f64::INFINITY,
            p: 0.0,
            z: Z_CAP,
            diff,
            se: 0.0,
        });
    }
    let t = diff / se;
    let dof = if var2_over_dof > 0.0 {
        var * var / var2_over_dof
    } else {
        f64::INFINITY
    };
    let p = two_sided_p(t, dof);
    Some(TTest {
        t,
        dof,
        p,
        z: z_of_p(p, t),
        diff,
        se,
    })
}

/// 2·P(T_ν > |t|) (Student's t, statrs; the normal law for ν = ∞ or ν > 1e6).
pub fn two_sided_p(t: f64, dof: f64) -> f64 {
    let a = t.abs();
    let p = if !(dof.is_finite()) || dof > 1e6 {
        2.0 * Normal::new(0.0, 1.0).unwrap().sf(a)
    } else {
        // ν below 1 happens only with degenerate variance estimates; clamp
        let nu = dof.max(1.0);
        2.0 * StudentsT::new(0.0, 1.0, nu).unwrap().sf(a)
    };
    p.clamp(0.0, 1.0)
}

/// z with P(|Z| > |z|) = p, signed like t; capped at ±`Z_CAP`.
pub fn z_of_p(p: f64, t: f64) -> f64 {
    let z = if p <= 0.0 {
        Z_CAP
    } else if p >= 1.0 {
        0.0
    } else {
        (-Normal::new(0.0, 1.0).unwrap().inverse_cdf(p / 2.0)).min(Z_CAP)
    };
    if t < 0.0 {
        -z
    } else {
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(mean: f64, var: f64, dof: f64) -> Moment {
        Moment {
            mean,
            var,
            var2_over_dof: var * var / dof,
        }
    }

    #[test]
    fn welch_matches_hand_computation() {
        // x̄ = 1.0, V = 0.01 (9 dof), ȳ = 0.8, V = 0.04 (4 dof)
        let r = welch(&m(1.0, 0.01, 9.0), &m(0.8, 0.04, 4.0)).unwrap();
        assert!((r.t - 0.2 / 0.05f64.sqrt()).abs() < 1e-6);
        let nu = 0.05f64.powi(2) / (0.01f64.powi(2) / 9.0 + 0.04f64.powi(2) / 4.0);
        assert!((r.dof - nu).abs() < 1e-9);
        // a large t has a tiny p and z close to t for many dof
        let r = welch(&m(10.0, 1.0, 1e9), &m(0.0, 0.0, 1.0)).unwrap();
        assert!((r.z - 10.0).abs() < 1e-3 && r.p < 1e-20, "{r:?}");
        assert!(welch(&m(0.0, 0.0, 1.0), &m(0.0, 0.0, 1.0)).is_none());
        let r = welch(&m(1.0, 0.0, 1.0), &m(0.5, 0.0, 1.0)).unwrap();
        assert_eq!(r.p, 0.0);
        // p of z-scores agrees with the normal law
        assert!((two_sided_p(1.959964, f64::INFINITY) - 0.05).abs() < 1e-6);
        assert!((z_of_p(0.05, -1.0) + 1.959964).abs() < 1e-5);
    }

    #[test]
    fn blocks_cover_the_image() {
        let b = blocks(10, 7, 4);
        assert_eq!(b.len(), 3 * 2);
        assert_eq!(b.iter().map(|b| b.w * b.h).sum::<u32>(), 70);
        assert_eq!(blocks(10, 7, 0).len(), 1);
    }
}

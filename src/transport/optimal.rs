//! Optimal MIS weights (Kondapaneni, Vévoda, Grittmann, Škřivan,
//! Slusallek, Křivánek, "Optimal Multiple Importance Sampling", ACM TOG
//! 38(4), 2019) and the variance-aware balance heuristic (Grittmann,
//! Georgiev, Slusallek, Křivánek, "Variance-Aware Multiple Importance
//! Sampling", ACM TOG 38(6), 2019): the formulas, free of the renderer
//! (docs/estimators.md). The pilot that measures their inputs is
//! `pilot`.
//!
//! **Optimal weights.** For techniques p_1..p_m, one sample each, and
//! q_k = p_k / Σ_u p_u (the balance weights), the weights
//!   w_t(x) = α_t p_t(x)/f(x) + q_t(x) · (1 − Σ_k α_k p_k(x)/f(x))
//! sum to 1 wherever f ≠ 0, for any α: the estimator is unbiased whenever
//! α does not depend on the samples it weights. The weighted contribution
//! of a sample x of technique t (unweighted F_t = f/p_t) is
//!   w_t F_t = α_t + F_t q_t − Σ_k α_k q_k                 ([`contribution`]).
//! The variance Σ_t (∫ w_t² f²/p_t − (∫ w_t f)²) of m independent
//! techniques is minimal for α_t = ∫ w_t f, i.e. for the solution of
//!   (A + diag(1 − c)) α = b,
//!   A_tk = ∫ p_t p_k / Σ_u p_u,  b_t = ∫ f p_t / Σ_u p_u,  c_t = ∫ p_t,
//! all integrals over the paths with f ≠ 0 (the only samples a renderer
//! evaluates). With normalized densities on the whole domain (c = 1) this
//! is the paper's A α = b. A Tikhonov term `RIDGE`·tr/m pulls α towards 0,
//! which is the balance heuristic ([`solve`]).
//!
//! **Variance-aware weights.** Grittmann et al. scale each technique's
//! density in the balance heuristic by a factor from its variance:
//!   w_t = v_t p_t / Σ_k v_k p_k,   v_k = M_k / V_k,
//! with M_k = E[F_k²] and V_k = E[F_k²] − E[F_k]² the second moment and
//! the variance of technique k used alone (their "variance factors",
//! moment over variance, as in the paper's per-pixel estimate).
//! [`variance_aware_weight`]; the factors are clamped to [1, `VA_MAX`].

/// Tikhonov regularisation of [`solve`], relative to the mean diagonal.
pub const RIDGE: f64 = 1e-6;

/// Largest variance-aware factor M/V (a pilot that saw an almost constant
/// technique would otherwise give it an unbounded factor).
pub const VA_MAX: f64 = 1e3;

/// q_k = p_k / Σ_{u ok} p_u for the strategies that can produce the path
/// (0 for the others), written to `q`; returns false when Σ p is not
/// positive and finite.
pub fn balance_shares(p: &[f64], ok: &[bool], q: &mut [f64]) -> bool {
    let sum: f64 = (0..p.len()).filter(|&k| ok[k]).map(|k| p[k]).sum();
    if !(sum > 0.0 && sum.is_finite()) {
        return false;
    }
    for k in 0..p.len() {
        q[k] = if ok[k] { p[k] / sum } else { 0.0 };
    }
    true
}

/// The optimal weighted contribution of one channel: α_t + F q_t − Σ_k α_k
/// q_k, with α_k = 0 for k ≥ `alpha.len()` (strategies without an
/// unknown). `q` from [`balance_shares`].
#[inline]
pub fn contribution(alpha: &[f64], t: usize, value: f64, q: &[f64]) -> f64 {
    let at = alpha.get(t).copied().unwrap_or(0.0);
    let aq: f64 = alpha.iter().zip(q).map(|(a, q)| a * q).sum();
    at + value * q[t] - aq
}

/// The optimal weights w_t = α_t p_t/f + q_t (1 − Σ_k α_k p_k/f) of every
/// strategy of a path with contribution f ≠ 0 (0 for those that cannot
/// produce it). For tests and inspection; the renderer uses
/// [`contribution`].
pub fn weights(alpha: &[f64], f: f64, p: &[f64], ok: &[bool]) -> Vec<f64> {
    let mut q = vec![0.0; p.len()];
    if !balance_shares(p, ok, &mut q) {
        return q;
    }
    let a = |k: usize| alpha.get(k).copied().unwrap_or(0.0);
    let ap: f64 = (0..p.len()).filter(|&k| ok[k]).map(|k| a(k) * p[k]).sum();
    (0..p.len())
        .map(|t| {
            if ok[t] {
                a(t) * p[t] / f + q[t] * (1.0 - ap / f)
            } else {
                0.0
            }
        })
        .collect()
}

/// Solves (A + diag(1 − c) + ridge·I) α = b for the m unknowns (A row-major
/// m × m, symmetric; b and α with `ch` right-hand sides each, α[k·ch + c])
/// by Cholesky. Returns false (α untouched) when the matrix is not
/// positive definite or the result is not finite: the caller falls back
/// to balance (α = 0).
pub fn solve(a: &[f64], c: &[f64], b: &[f64], m: usize, ch: usize, alpha: &mut [f64]) -> bool {
    let mut l = vec![0.0; m * m];
    let trace: f64 = (0..m).map(|i| a[i * m + i] + (1.0 - c[i]).max(0.0)).sum();
    if !(trace > 0.0 && trace.is_finite()) {
        return false;
    }
    let ridge = RIDGE * trace / m as f64;
    for i in 0..m {
        for k in 0..=i {
            let mut s = a[i * m + k];
            if i == k {
                s += (1.0 - c[i]).max(0.0) + ridge;
            }
            for u in 0..k {
                s -= l[i * m + u] * l[k * m + u];
            }
            if i == k {
                if !(s > 0.0) {
                    return false;
                }
                l[i * m + i] = s.sqrt();
            } else {
                l[i * m + k] = s / l[k * m + k];
            }
        }
    }
    let mut x = vec![0.0; m * ch];
    for c in 0..ch {
        // L y = b, then Lᵀ x = y.
        let mut y = vec![0.0; m];
        for i in 0..m {
            let s: f64 = (0..i).map(|u| l[i * m + u] * y[u]).sum();
            y[i] = (b[i * ch + c] - s) / l[i * m + i];
        }
        for i in (0..m).rev() {
            let s: f64 = (i + 1..m).map(|u| l[u * m + i] * x[u * ch + c]).sum();
            x[i * ch + c] = (y[i] - s) / l[i * m + i];
        }
    }
    if !x.iter().all(|v| v.is_finite()) {
        return false;
    }
    alpha[..m * ch].copy_from_slice(&x);
    true
}

/// The variance-aware factor v = M/V of a technique from its second
/// moment M and variance V (1 where they say nothing), clamped to
/// [1, `VA_MAX`].
pub fn variance_factor(m2: f64, var: f64) -> f64 {
    if m2 > 0.0 && var > 0.0 && m2.is_finite() {
        (m2 / var).clamp(1.0, VA_MAX)
    } else if m2 > 0.0 && var <= 0.0 {
        VA_MAX
    } else {
        1.0
    }
}

/// w_t = v_t p_t / Σ_k v_k p_k over the strategies able to produce the path.
pub fn variance_aware_weight(t: usize, p: &[f64], ok: &[bool], v: &[f64]) -> f64 {
    if !ok[t] {
        return 0.0;
    }
    let own = v[t] * p[t];
    let sum: f64 = (0..p.len())
        .filter(|&k| ok[k])
        .map(|k| v[k] * p[k] / own)
        .sum();
    1.0 / sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_matches_a_known_system() {
        // A = [[2,1],[1,3]], c = 1: x = A⁻¹ b for b = (1, 2) is (0.2, 0.6).
        let (a, c, b) = ([2.0, 1.0, 1.0, 3.0], [1.0, 1.0], [1.0, 2.0]);
        let mut x = [0.0; 2];
        assert!(solve(&a, &c, &b, 2, 1, &mut x));
        assert!(
            (x[0] - 0.2).abs() < 1e-5 && (x[1] - 0.6).abs() < 1e-5,
            "{x:?}"
        );
        // singular and zero: no solution, α untouched
        let mut y = [7.0; 2];
        assert!(!solve(&[0.0; 4], &[1.0, 1.0], &b, 2, 1, &mut y));
        assert_eq!(y, [7.0; 2]);
    }

    #[test]
    fn contribution_is_weight_times_value() {
        let p = [3.0, 1.0, 0.5, 2.0];
        let ok = [true, true, false, true];
        let alpha = [0.7, -1.2];
        let f = 0.9;
        let w = weights(&alpha, f, &p, &ok);
        let mut q = [0.0; 4];
        assert!(balance_shares(&p, &ok, &mut q));
        for t in [0, 1, 3] {
            let c = contribution(&alpha, t, f / p[t], &q);
            assert!((c - w[t] * f / p[t]).abs() < 1e-12, "{t}");
        }
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(variance_aware_weight(2, &p, &ok, &[1.0; 4]) == 0.0);
    }
}

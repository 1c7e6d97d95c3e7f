//! Sum of non-delta lobes (e.g. diffuse + Phong floor, diffuse + glossy
//! plates): f = Σ f_k, sampled by choosing a lobe with probability
//! proportional to its albedo (max channel), pdf = the mixture density.
//!
//! Lobe k is chosen with probability q_k = max_channel(a_k(wo)) / Σ_j
//! max_channel(a_j(wo)) (uniform when all albedos are zero); the returned
//! density is the mixture Σ_k q_k p_k(wi) and the value the full Σ_k f_k.
//!
//! Its vertex class (`Bsdf::class_at`) is that of the lobe with the
//! largest value for the path's directions.
use super::{Bsdf, BsdfSample, Mode, VertexClass};
use crate::math::{max_channel, Rgb, Vec2, Vec3};

#[derive(Debug)]
pub struct Sum {
    pub lobes: Vec<Box<dyn Bsdf>>,
}

impl Sum {
    /// Panics when a lobe is a delta BSDF (a mixture density with a delta
    /// part cannot be expressed by one solid-angle pdf).
    pub fn new(lobes: Vec<Box<dyn Bsdf>>) -> Sum {
        assert!(
            lobes.iter().all(|l| !l.is_delta()),
            "Sum: delta lobes are not supported"
        );
        Sum { lobes }
    }

    /// Unnormalised selection weight of lobe `k`: max_channel(a_k(wo)),
    /// zero when not positive and finite.
    fn weight(&self, k: usize, wo: Vec3) -> f32 {
        weight_of(self.lobes[k].albedo(wo))
    }

    /// Calls `f` with the selection weights of all lobes for `wo` (on the
    /// stack for up to [`INLINE_LOBES`] lobes).
    #[inline]
    fn with_weights<R>(&self, wo: Vec3, f: impl FnOnce(&[f32]) -> R) -> R {
        let n = self.lobes.len();
        if n <= INLINE_LOBES {
            let mut w = [0.0f32; INLINE_LOBES];
            for (k, w) in w[..n].iter_mut().enumerate() {
                *w = self.weight(k, wo);
            }
            f(&w[..n])
        } else {
            f(&(0..n).map(|k| self.weight(k, wo)).collect::<Vec<_>>())
        }
    }

    /// The mixture density of `pdf` from the selection weights `w` and the
    /// lobe densities `p(k)` (asked only for lobes of positive weight).
    #[inline]
    fn mixture_pdf(&self, w: &[f32], wo: Vec3, wi: Vec3, mut p: impl FnMut(usize) -> f32) -> f32 {
        let mut total = 0.0f32;
        let mut weighted = 0.0f32;
        for (k, &a) in w.iter().enumerate() {
            if a > 0.0 {
                total += a;
                weighted += a * p(k);
            }
        }
        if total > 0.0 {
            weighted / total
        } else {
            let n = self.lobes.len().max(1) as f32;
            self.lobes.iter().map(|l| l.pdf(wo, wi)).sum::<f32>() / n
        }
    }

    /// `eval` and `pdf` at once from the selection weights `w` for `wo`:
    /// each lobe's value and density from one `eval_pdf` call.
    fn eval_pdf_with(&self, w: &[f32], wo: Vec3, wi: Vec3, mode: Mode) -> (Rgb, f32) {
        let n = self.lobes.len();
        let mut f = Rgb::ZERO;
        let mut p = [0.0f32; INLINE_LOBES];
        if n > INLINE_LOBES {
            return (
                self.eval(wo, wi, mode),
                self.mixture_pdf(w, wo, wi, |k| self.lobes[k].pdf(wo, wi)),
            );
        }
        for (k, l) in self.lobes.iter().enumerate() {
            let (fk, pk) = l.eval_pdf(wo, wi, mode);
            f += fk;
            p[k] = pk;
        }
        (f, self.mixture_pdf(w, wo, wi, |k| p[k]))
    }

    /// Lobe-selection probability q_k of a lobe of selection weight `a`
    /// given the weight total (uniform when the total is zero).
    fn prob(&self, a: f32, total: f32) -> f32 {
        if total > 0.0 {
            a / total
        } else {
            1.0 / self.lobes.len() as f32
        }
    }

    /// `sample` with the selection weights `w` for `wo` at hand.
    fn sample_with(&self, w: &[f32], wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        let total = w.iter().sum();
        let nl = self.lobes.len();
        // Choose lobe k by inverting the CDF of q; remap uc for the lobe.
        let mut acc = 0.0f32;
        let mut chosen = None;
        let mut last_positive = None;
        for k in 0..nl {
            let qk = self.prob(w[k], total);
            if qk > 0.0 {
                last_positive = Some(k);
            }
            if qk > 0.0 && (uc < acc + qk || k + 1 == nl) {
                chosen = Some((k, ((uc - acc) / qk).clamp(0.0, 0.999_999_94)));
                break;
            }
            acc += qk;
        }
        let (k, uc_lobe) = match chosen {
            Some(c) => c,
            // Rounding left uc beyond the last positive lobe: take that lobe.
            None => (last_positive?, 0.5),
        };
        let s = self.lobes[k].sample(wo, uc_lobe, u, mode)?;
        let (f, pdf) = self.eval_pdf_with(w, wo, s.wi, mode);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi: s.wi,
            f,
            pdf,
            delta: false,
        })
    }

    /// Lobe-selection probabilities q_k for `wo`.
    pub fn lobe_probabilities(&self, wo: Vec3) -> Vec<f32> {
        self.with_weights(wo, |w| {
            let total = w.iter().sum();
            w.iter().map(|&a| self.prob(a, total)).collect()
        })
    }
}

/// Lobes whose selection weights `Sum` keeps on the stack.
const INLINE_LOBES: usize = 4;

/// The selection weight of a lobe of albedo `a`: max_channel(a), zero
/// when not positive and finite.
#[inline]
fn weight_of(a: Rgb) -> f32 {
    let a = max_channel(a);
    if a.is_finite() && a > 0.0 {
        a
    } else {
        0.0
    }
}

impl Bsdf for Sum {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: Mode) -> Rgb {
        self.lobes.iter().map(|l| l.eval(wo, wi, mode)).sum()
    }

    /// Mixture density Σ_k q_k p_k(wi), as (Σ_k a_k p_k(wi)) / Σ_k a_k with
    /// the selection weights a_k = max_channel(albedo_k(wo)) evaluated once
    /// (uniform Σ_k p_k(wi) / K when every a_k is zero).
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.with_weights(wo, |w| {
            self.mixture_pdf(w, wo, wi, |k| self.lobes[k].pdf(wo, wi))
        })
    }

    /// The lobe albedos once: their sum is the albedo, their max channels
    /// the selection weights of the density.
    fn pdf_albedo(&self, wo: Vec3, wi: Vec3) -> (f32, Rgb) {
        let n = self.lobes.len();
        if n > INLINE_LOBES {
            return (self.pdf(wo, wi), self.albedo(wo));
        }
        let mut albedo = Rgb::ZERO;
        let mut w = [0.0f32; INLINE_LOBES];
        for (k, l) in self.lobes.iter().enumerate() {
            let a = l.albedo(wo);
            albedo += a;
            w[k] = weight_of(a);
        }
        let pdf = self.mixture_pdf(&w[..n], wo, wi, |k| self.lobes[k].pdf(wo, wi));
        (pdf, albedo)
    }

    /// The selection weights once, each lobe's value and density from one
    /// call.
    fn eval_pdf(&self, wo: Vec3, wi: Vec3, mode: Mode) -> (Rgb, f32) {
        self.with_weights(wo, |w| self.eval_pdf_with(w, wo, wi, mode))
    }

    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if self.lobes.is_empty() {
            return None;
        }
        self.with_weights(wo, |w| self.sample_with(w, wo, uc, u, mode))
    }

    fn albedo(&self, wo: Vec3) -> Rgb {
        self.lobes.iter().map(|l| l.albedo(wo)).sum()
    }
    fn is_delta(&self) -> bool {
        false
    }

    /// The class of the lobe with the largest value max_c f_k(wo, wi) for
    /// the path's own directions (the first such lobe on a tie; the first
    /// lobe when every value is zero). A function of the path alone, not of
    /// how it was sampled: every strategy that produces the path gives it
    /// the same class, so every estimator estimates the same class integral
    /// and the classes stay a partition (README "Path classes").
    fn class_at(&self, wo: Vec3, wi: Vec3) -> VertexClass {
        let mut best = (f32::NEG_INFINITY, 0);
        for (k, l) in self.lobes.iter().enumerate() {
            let f = max_channel(l.eval(wo, wi, Mode::Radiance));
            if f > best.0 {
                best = (f, k);
            }
        }
        let k = if best.0 > 0.0 { best.1 } else { 0 };
        self.lobes[k].class_at(wo, wi)
    }
    fn class_depends_on_directions(&self) -> bool {
        true
    }
    fn name(&self) -> &'static str {
        "sum"
    }
}

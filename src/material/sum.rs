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
        let a = max_channel(self.lobes[k].albedo(wo));
        if a.is_finite() && a > 0.0 {
            a
        } else {
            0.0
        }
    }

    /// Lobe-selection probability q_k for `wo` given the weight total
    /// (uniform when the total is zero).
    fn prob(&self, k: usize, wo: Vec3, total: f32) -> f32 {
        if total > 0.0 {
            self.weight(k, wo) / total
        } else {
            1.0 / self.lobes.len() as f32
        }
    }

    fn total_weight(&self, wo: Vec3) -> f32 {
        (0..self.lobes.len()).map(|k| self.weight(k, wo)).sum()
    }

    /// Lobe-selection probabilities q_k for `wo`.
    pub fn lobe_probabilities(&self, wo: Vec3) -> Vec<f32> {
        let total = self.total_weight(wo);
        (0..self.lobes.len())
            .map(|k| self.prob(k, wo, total))
            .collect()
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
        let mut total = 0.0f32;
        let mut weighted = 0.0f32;
        for k in 0..self.lobes.len() {
            let a = self.weight(k, wo);
            if a > 0.0 {
                total += a;
                weighted += a * self.lobes[k].pdf(wo, wi);
            }
        }
        if total > 0.0 {
            weighted / total
        } else {
            let n = self.lobes.len().max(1) as f32;
            self.lobes.iter().map(|l| l.pdf(wo, wi)).sum::<f32>() / n
        }
    }

    fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: Mode) -> Option<BsdfSample> {
        if self.lobes.is_empty() {
            return None;
        }
        let total = self.total_weight(wo);
        let nl = self.lobes.len();
        // Choose lobe k by inverting the CDF of q; remap uc for the lobe.
        let mut acc = 0.0f32;
        let mut chosen = None;
        let mut last_positive = None;
        for k in 0..nl {
            let qk = self.prob(k, wo, total);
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
        let pdf = self.pdf(wo, s.wi);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        Some(BsdfSample {
            wi: s.wi,
            f: self.eval(wo, s.wi, mode),
            pdf,
            delta: false,
        })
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

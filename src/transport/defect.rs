//! Fault injection for the negative controls of the statistical tests: a
//! test that cannot fail is a defect, so the tests render with deliberate
//! errors ([`Defect`]) and assert that the checks catch them.
//!
//! All of it exists only with the cargo feature `negative-controls`, which
//! the test suite enables (a dev-dependency of the crate on itself): the
//! hooks below are the identity without it, so the shipped binary has no
//! defect branches, and no spec or flag can set a defect.

use crate::material::VertexClass;
use crate::math::Rgb;

use super::plan::Plan;
use super::strategy::Strategy;

/// Deliberate defects. Only Rust code can set them (`RenderSettings::defect`).
#[cfg(feature = "negative-controls")]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Defect {
    #[default]
    None,
    /// Multiply the contribution of C_{i,j} by `factor`.
    ScaleStrategy { st: Strategy, factor: f32 },
    /// Forget the eye-side cosine of the connection C_{i,j}.
    DropConnectionCosine(Strategy),
    /// Multiply every MIS weight of the paths with n vertices by `factor`.
    ScaleWeights { n: usize, factor: f64 },
    /// Forget to divide by the Russian-roulette probability P_j.
    DropRussianRoulette,
    /// Variance oracle without the density ratio p_t/p_m (`oracle_terms`).
    OracleWithoutRatio,
    /// Recursive weights of C_{i,j}, i ≥ 1, with the walk's stale p←(x_{i−1})
    /// instead of the one the connection to y_j gives (`recursive`).
    StaleReverseDensity,
    /// Path classes: a specular (S) vertex counted as diffuse (D)
    /// (`classes::classify`).
    ClassSpecularAsDiffuse,
    /// The in-pass covariance (`render::covariance`) divided by N instead
    /// of N − 1 (the sample covariance without Bessel's correction).
    CovarianceWithoutBessel,
    /// The emission-direction density of a point or spot light multiplied
    /// by `factor` in the light walk's throughput (`bdpt::sample_pixel`).
    DeltaLightDirectionPdf(f32),
    /// The environment light's direction density p(d) multiplied by
    /// `factor` in x_0's throughput 1/p(y) (`bdpt::sample_pixel`): every
    /// strategy that takes x_0 from the light side is off by 1/factor.
    EnvDirectionPdf(f32),
}

impl Plan<'_> {
    /// The contribution and weight of C_{i,j} as emitted
    /// (`ScaleStrategy`, `ScaleWeights`).
    #[inline(always)]
    pub(super) fn injected(&self, _st: Strategy, value: Rgb, weight: f64) -> (Rgb, f64) {
        #[cfg(feature = "negative-controls")]
        match self.defect {
            Defect::ScaleStrategy { st, factor } if st == _st => return (value * factor, weight),
            Defect::ScaleWeights { n, factor } if n == _st.n() => return (value, weight * factor),
            _ => {}
        }
        (value, weight)
    }

    /// The eye-side cosine of the connection C_{i,j} (`DropConnectionCosine`).
    #[inline(always)]
    pub(super) fn connection_cosine(&self, _st: Strategy, cos: f32) -> f32 {
        #[cfg(feature = "negative-controls")]
        if self.defect == Defect::DropConnectionCosine(_st) {
            return 1.0;
        }
        cos
    }

    /// Do the walks divide by P_j (not under `DropRussianRoulette`)?
    #[inline(always)]
    pub(super) fn divides_by_continuation(&self) -> bool {
        #[cfg(feature = "negative-controls")]
        if self.defect == Defect::DropRussianRoulette {
            return false;
        }
        true
    }

    /// p←(x_{i−1}) in the recursive weight of a connection: `fresh`, or the
    /// walk's `stale` one under `StaleReverseDensity`.
    #[inline(always)]
    pub(super) fn reverse_density(&self, fresh: f64, _stale: f32) -> f64 {
        #[cfg(feature = "negative-controls")]
        if self.defect == Defect::StaleReverseDensity {
            return _stale as f64;
        }
        fresh
    }

    /// The emission-direction density of the light walk's first edge
    /// as its throughput divides by it (`DeltaLightDirectionPdf`, for a
    /// delta light).
    #[inline(always)]
    pub(super) fn emission_pdf(&self, pdf: f32, _delta_light: bool) -> f32 {
        #[cfg(feature = "negative-controls")]
        if let (Defect::DeltaLightDirectionPdf(f), true) = (self.defect, _delta_light) {
            return pdf * f;
        }
        pdf
    }

    /// p(y) of x_0 as its throughput 1/p(y) divides by it
    /// (`EnvDirectionPdf`, for the environment light).
    #[inline(always)]
    pub(super) fn env_point_pdf(&self, pdf: f32, _light: u32) -> f32 {
        #[cfg(feature = "negative-controls")]
        if let Defect::EnvDirectionPdf(f) = self.defect {
            if self.scene.lights.is_infinite(_light) {
                return pdf * f;
            }
        }
        pdf
    }

    /// Does the oracle keep the ratio p_t/p_m (not under `OracleWithoutRatio`)?
    #[inline(always)]
    pub(super) fn oracle_keeps_ratio(&self) -> bool {
        #[cfg(feature = "negative-controls")]
        if self.defect == Defect::OracleWithoutRatio {
            return false;
        }
        true
    }

    /// The class of a scattering vertex as the path classes see it
    /// (`ClassSpecularAsDiffuse`).
    #[inline(always)]
    pub(super) fn injected_class(&self, class: VertexClass) -> VertexClass {
        #[cfg(feature = "negative-controls")]
        if self.defect == Defect::ClassSpecularAsDiffuse && class == VertexClass::S {
            return VertexClass::D;
        }
        class
    }
}

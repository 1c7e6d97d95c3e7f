//! What one render tells the strategies (src/transport/bdpt.rs): the
//! [`Plan`] (which C_{i,j} to evaluate, with which rule, what to report),
//! the [`Sink`] the contributions go to, and the deliberate [`Defect`]s of
//! the negative-control tests.

use crate::math::Rgb;
use crate::scene::Scene;

use super::estimator::Estimator;
use super::mis::Combination;
use super::vertex::Vertex;

/// Where contributions go. `splat` is the pixel of a light-side strategy
/// (j ≤ 0); `None` means the sample's own pixel. `value` is the unweighted
/// contribution of C_{i,j}, `weight` the estimator's weight for it.
pub trait Sink {
    fn add(&mut self, i: i32, j: i32, splat: Option<u32>, value: Rgb, weight: f64);

    /// Called only when `Plan::audit` is set (tests): the full path
    /// z_0..z_{n−1} of a contribution of strategy `s`, with the per-vertex
    /// densities the strategies computed incrementally.
    fn audit(&mut self, _z: &[Vertex], _fwd: &[f64], _rev: &[f64], _delta: &[bool], _s: usize) {}

    /// Called only when `Plan::oracle` is set: one term of the
    /// balance-mixture estimate of E(X²) of strategy C_{i,j} alone, from a
    /// sample of another (or the same) strategy landing in pixel `splat`
    /// (None: the sample's own pixel). See `bdpt::oracle_terms`.
    fn second_moment(&mut self, _i: i32, _j: i32, _splat: Option<u32>, _m2: [f64; 3]) {}
}

/// Deliberate defects for the negative controls of the statistical tests.
/// Only Rust code can set them (`RenderSettings::defect`); no spec can.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Defect {
    #[default]
    None,
    /// Multiply the contribution of C_{i,j} by `factor`.
    ScaleStrategy { i: i32, j: i32, factor: f32 },
    /// Forget the eye-side cosine of the connection C_{i,j}.
    DropConnectionCosine { i: i32, j: i32 },
    /// Multiply every MIS weight of the paths with n vertices by `factor`.
    ScaleWeights { n: usize, factor: f64 },
    /// Forget to divide by the Russian-roulette probability P_j.
    DropRussianRoulette,
    /// Variance oracle without the density ratio p_t/p_m (`oracle_terms`).
    OracleWithoutRatio,
}

/// What one render needs to know about the estimator, precomputed.
pub struct Plan<'a> {
    pub scene: &'a Scene,
    pub estimator: &'a Estimator,
    pub rule: Combination,
    pub max_vertices: usize,
    /// Evaluate every strategy (for the pyramid), not only the estimator's.
    pub all: bool,
    pub light_len: usize,
    pub eye_len: usize,
    pub lens_hittable: bool,
    /// Report every path to `Sink::audit` (tests only).
    pub audit: bool,
    /// Report the balance-mixture second-moment terms of every strategy
    /// to `Sink::second_moment` (`RenderSettings::oracle`).
    pub oracle: bool,
    pub defect: Defect,
}

impl<'a> Plan<'a> {
    pub fn new(
        scene: &'a Scene,
        estimator: &'a Estimator,
        max_vertices: u32,
        all: bool,
    ) -> Plan<'a> {
        let mut p = Plan {
            scene,
            estimator,
            rule: estimator.rule(),
            max_vertices: max_vertices as usize,
            all,
            light_len: 0,
            eye_len: 0,
            lens_hittable: !scene.camera.is_pinhole(),
            audit: false,
            oracle: false,
            defect: Defect::None,
        };
        for n in 2..=p.max_vertices as i32 {
            for i in -1..n {
                let j = n - 2 - i;
                if p.needs(i, j) {
                    p.light_len = p.light_len.max((i + 1) as usize);
                    p.eye_len = p.eye_len.max((j + 1) as usize);
                }
            }
        }
        p
    }

    /// Is C_{i,j} evaluated?
    #[inline]
    pub fn needs(&self, i: i32, j: i32) -> bool {
        let n = i + j + 2;
        if n < 2 || n > self.max_vertices as i32 || (j == -1 && !self.lens_hittable) {
            return false;
        }
        self.all || self.estimator.uses(i, j)
    }
}

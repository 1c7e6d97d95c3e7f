//! What one render tells the strategies (src/transport/bdpt.rs): the
//! [`Plan`] (which C_{i,j} to evaluate, with which rule, what to report)
//! and the [`Sink`] the contributions go to. The deliberate defects of the
//! negative-control tests are in `defect` (feature `negative-controls`).

use crate::lpe::PathClasses;
use crate::math::Rgb;
use crate::scene::Scene;

#[cfg(feature = "negative-controls")]
use super::defect::Defect;
use super::estimator::Estimator;
use super::mis::Combination;
#[cfg(feature = "negative-controls")]
use super::mis::PathDensities;
use super::pilot::PilotTables;
use super::recursive::Heuristic;
use super::strategy::Strategy;
#[cfg(feature = "negative-controls")]
use super::vertex::Vertex;

/// Where contributions go. `splat` is the pixel of a light-side strategy
/// (j ≤ 0); `None` means the sample's own pixel. `value` is the unweighted
/// contribution of C_{i,j}, `weight` the estimator's weight for it.
pub trait Sink {
    fn add(&mut self, st: Strategy, splat: Option<u32>, value: Rgb, weight: f64);

    /// Called only when `Plan::audit` is set (tests, feature
    /// `negative-controls`): the full path z_0..z_{n−1} of a contribution
    /// of strategy `st`, with the per-vertex densities the strategies
    /// computed incrementally and the weight `w` given to `add`.
    #[cfg(feature = "negative-controls")]
    fn audit(&mut self, _z: &[Vertex], _d: &PathDensities, _st: Strategy, _w: f64) {}

    /// Called only when `Plan::oracle` is set: one term of the
    /// balance-mixture estimate of E(X²) of strategy C_{i,j} alone, from a
    /// sample of another (or the same) strategy landing in pixel `splat`
    /// (None: the sample's own pixel). See `bdpt::oracle_terms`.
    fn second_moment(&mut self, _st: Strategy, _splat: Option<u32>, _m2: [f64; 3]) {}

    /// Instead of `add` when `Plan::classes` is set: the same contribution,
    /// of path class `class` (`classes::classify`).
    fn add_in_class(
        &mut self,
        _class: usize,
        st: Strategy,
        splat: Option<u32>,
        value: Rgb,
        weight: f64,
    ) {
        self.add(st, splat, value, weight)
    }
    /// A contribution of a pilot-based rule (`optimal`) whose weight
    /// differs per channel: `weighted` is w·value per channel. The default
    /// adds it as an unweighted value of weight 1.
    fn add_rgb(&mut self, st: Strategy, splat: Option<u32>, _value: Rgb, weighted: Rgb) {
        self.add(st, splat, weighted, 1.0);
    }

    /// The pilot of a pilot-based rule (`pilot`, when `Plan::pilot` is
    /// None): one contribution landing in `pixel`, with the densities p_s
    /// and producibility of its path, instead of `add`.
    fn path(&mut self, _st: Strategy, _pixel: u32, _value: Rgb, _p: &[f64], _ok: &[bool]) {}
}

/// What one render needs to know about the estimator, precomputed.
pub struct Plan<'a> {
    pub scene: &'a Scene,
    pub estimator: &'a Estimator,
    /// The combination rule; None: one strategy per path length
    /// (`Estimator::chosen`), weight 1.
    pub rule: Option<Combination>,
    /// The rule's O(1) recursive form (balance, power), used instead of
    /// the per-vertex densities of the whole path.
    pub heuristic: Option<Heuristic>,
    pub max_vertices: usize,
    /// Evaluate every strategy (for the pyramid), not only the estimator's.
    pub all: bool,
    pub light_len: usize,
    pub eye_len: usize,
    pub lens_hittable: bool,
    /// Can the eye walk hit an emitter (the scene has area lights)? If
    /// not (only delta-position lights), C_{−1,j} produces nothing and is
    /// not evaluated: its pyramid images stay zero.
    pub emitters_hittable: bool,
    /// Report every path to `Sink::audit` (tests only).
    #[cfg(feature = "negative-controls")]
    pub audit: bool,
    /// Report the balance-mixture second-moment terms of every strategy
    /// to `Sink::second_moment` (`RenderSettings::oracle`).
    pub oracle: bool,
    /// A deliberate defect (negative-control tests only).
    #[cfg(feature = "negative-controls")]
    pub defect: Defect,
    /// Split every contribution by path class (`Sink::add_in_class`).
    pub classes: Option<&'a PathClasses>,
    /// The solved pilot of a pilot-based rule (`optimal`,
    /// `variance-aware`); None for such a rule: this render is the pilot.
    pub pilot: Option<&'a PilotTables>,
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
            heuristic: Heuristic::of(estimator.rule()),
            max_vertices: max_vertices as usize,
            all,
            light_len: 0,
            eye_len: 0,
            lens_hittable: !scene.camera.is_pinhole(),
            emitters_hittable: scene.lights.hittable(),
            #[cfg(feature = "negative-controls")]
            audit: false,
            oracle: false,
            #[cfg(feature = "negative-controls")]
            defect: Defect::None,
            classes: None,
            pilot: None,
        };
        for st in Strategy::up_to(p.max_vertices) {
            if p.needs(st) {
                p.light_len = p.light_len.max(st.s());
                p.eye_len = p.eye_len.max(st.t());
            }
        }
        p
    }

    /// Does a contribution need the densities of its whole path
    /// (`PathDensities`): for a weight rule without recursive form, the
    /// oracle and the audit. Single techniques and the recursive rules do
    /// not.
    #[inline]
    pub fn needs_densities(&self) -> bool {
        #[cfg(feature = "negative-controls")]
        if self.audit {
            return true;
        }
        self.oracle || (self.rule.is_some() && self.heuristic.is_none())
    }

    /// Is C_{i,j} evaluated?
    #[inline]
    pub fn needs(&self, st: Strategy) -> bool {
        if st.n() > self.max_vertices
            || (st.j() == -1 && !self.lens_hittable)
            || (st.i() == -1 && !self.emitters_hittable)
        {
            return false;
        }
        self.all || self.estimator.uses(st)
    }
}

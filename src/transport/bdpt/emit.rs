//! From one contribution of a strategy C_{i,j} to the sink: its MIS
//! weight (the recursive balance/power weight, the one-pass ratio form,
//! or every strategy density p_s and the generic rule of `mis`), the
//! injected defects and the path audit (tests only), the variance
//! oracle's second-moment terms and the path class. The strategies in
//! `bdpt` build the contribution and its path densities; this is the one
//! place that weighs and hands it on.

use crate::math::Rgb;

use super::super::classes::classify;
use super::super::mis::{can_produce, strategy_densities, weight, weight_ratio};
use super::super::pilot;
use super::super::strategy::Strategy;
use super::super::vertex::Vertex;
use super::{Densities, Plan, Scratch, Sink};

/// Weight of strategy `st` for the path whose densities are in `d`: the
/// recursive weight `rec` of balance and power when given, 1 or 0 for
/// single-technique estimators, the one-pass ratio form
/// (`mis::weight_ratio`) for uniform, else the strategy densities p_s and
/// `mis::weight`.
pub(super) fn weigh(plan: &Plan, d: &mut Densities, st: Strategy, rec: Option<f64>) -> f64 {
    if let Some(w) = rec {
        return w;
    }
    let Some(rule) = plan.rule else {
        return if plan.estimator.chosen(st.n()) == Some(st) {
            1.0
        } else {
            0.0
        };
    };
    if let Some(w) = weight_ratio(rule, st.s(), &d.path, plan.lens_hittable) {
        return w;
    }
    all_strategies(plan, d);
    weight(rule, st.s(), &d.p, &d.ok)
}

/// Fills `d.p` with p_s for s = 0..=n and `d.ok` with which strategies
/// can produce the path (`mis::strategy_densities`, `mis::can_produce`).
pub(super) fn all_strategies(plan: &Plan, d: &mut Densities) {
    let n = d.path.len();
    d.p.resize(n + 1, 0.0);
    d.ok.resize(n + 1, false);
    strategy_densities(&d.path, &mut d.p);
    can_produce(&d.p, &d.path, plan.lens_hittable, &mut d.ok);
}

/// One contribution of strategy C_{i,j}: its unweighted value F = f/p
/// (an RGB throughput), the pixel it splats to (`None`: the eye subpath's
/// own pixel) and the recursive MIS weight when the plan has a heuristic.
pub(super) struct Contribution {
    pub(super) st: Strategy,
    pub(super) splat: Option<u32>,
    pub(super) value: Rgb,
    pub(super) rec: Option<f64>,
}

/// Hands one contribution to the sink: its weight (from the densities in
/// `sc.mis` when `plan.needs_densities()`, else `c.rec`), the injected
/// defects and the path audit (tests only), the oracle terms, the path
/// class (`Plan::classes`). `lens` is the lens vertex of a light walk that
/// crossed it (C_{i,−1}). Always inlined: a call passed the
/// contribution and the optional lens vertex through memory.
#[inline(always)]
pub(super) fn emit(
    plan: &Plan,
    sc: &mut Scratch,
    c: Contribution,
    lens: Option<Vertex>,
    sink: &mut impl Sink,
) {
    let Contribution {
        st,
        splat,
        value,
        rec,
    } = c;
    let d = &mut sc.mis;
    let w = weigh(plan, d, st, rec);
    let (value, w) = plan.injected(st, value, w);
    #[cfg(feature = "negative-controls")]
    if plan.audit {
        let mut z: Vec<Vertex> = Vec::with_capacity(st.n());
        // a lens hit is x_i itself: the light vertices are x_0..x_{i-1}
        let light_count = if lens.is_some() {
            st.i()
        } else {
            st.s() as i32
        };
        z.extend_from_slice(&sc.light[..light_count.max(0) as usize]);
        z.extend(lens);
        z.extend(sc.eye[..st.t()].iter().rev());
        sink.audit(&z, &d.path, st, w);
    }
    if plan.oracle {
        oracle_terms(plan, d, st.s(), splat, value, sink);
    }
    let d = &sc.mis;
    let pilot_weight = if pilot::needs_pilot(plan.rule) {
        // `weigh` filled d.p and d.ok (the rule has no ratio form).
        let pixel = splat.unwrap_or(d.pixel);
        let Some(t) = plan.pilot else {
            return sink.path(st, pixel, value, &d.p, &d.ok);
        };
        Some(t.weigh(st, pixel, value, &d.p, &d.ok))
    } else {
        None
    };
    let class = plan
        .classes
        .map(|c| classify(plan, c, &sc.light, &sc.eye, st, lens.as_ref()));
    let (value, w) = match pilot_weight {
        None => (value, w),
        Some(pilot::Weighted::Scalar(pw)) => (value, pw),
        Some(pilot::Weighted::Rgb(v)) if class.is_none() => {
            return sink.add_rgb(st, splat, value, v);
        }
        // per-channel weights into a class film: the weighted value, weight 1
        Some(pilot::Weighted::Rgb(v)) => (v, 1.0),
    };
    match class {
        Some(k) => sink.add_in_class(k, st, splat, value, w),
        None => sink.add(st, splat, value, w),
    }
}

/// The variance oracle of `check` (src/check/mod.rs): the sample x_t of
/// strategy t with unweighted contribution F_t = f/p_t gives, for every
/// strategy m able to produce the same path, the term
///   f² / (p_m · Σ_u p_u) = F_t² · (p_t / Σ_u p_u) · (p_t / p_m).
/// Summed over the samples of all strategies (one per strategy per pixel
/// sample, as BDPT draws them) this is the balance heuristic's estimate of
/// ∫ f²/p_m, the second moment of C_m used alone, and it is reliable where
/// C_m itself is not: in the paths that C_m samples rarely and that other
/// strategies sample well. Densities from `strategy_densities` (the
/// pyramid's strategies, Russian roulette included), whatever the
/// estimator's own rule.
fn oracle_terms(
    plan: &Plan,
    d: &mut Densities,
    t: usize,
    splat: Option<u32>,
    value: Rgb,
    sink: &mut impl Sink,
) {
    let n = d.path.len();
    all_strategies(plan, d);
    if !d.ok[t] {
        return;
    }
    let f2 = [
        (value.x as f64).powi(2),
        (value.y as f64).powi(2),
        (value.z as f64).powi(2),
    ];
    if f2 == [0.0; 3] {
        return;
    }
    let sum: f64 = (0..=n).filter(|&m| d.ok[m]).map(|m| d.p[m]).sum();
    let share = d.p[t] / sum;
    let ratio = plan.oracle_keeps_ratio();
    for m in (0..=n).filter(|&m| d.ok[m]) {
        let k = if ratio {
            share * (d.p[t] / d.p[m])
        } else {
            share
        };
        if !k.is_finite() {
            continue;
        }
        let m2 = [f2[0] * k, f2[1] * k, f2[2] * k];
        sink.second_moment(Strategy::from_s(m, n), splat, m2);
    }
}

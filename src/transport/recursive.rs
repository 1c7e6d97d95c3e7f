//! Balance and power weights in O(1) per strategy, from one sum carried
//! along each subpath: the idea of Georgiev's "Implementing Vertex
//! Connection and Merging" (2012, its dVC quantity, here without the
//! merging terms), written in the area densities of `mis`.
//!
//! For strategy t of a path z_0..z_{n−1} (module doc of `mis`) the weight
//! is w_t = 1 / Σ_m r_m^β over the strategies m that can produce the path,
//! r_m = p_m / p_t (β = 1: balance, else power). The strategies split into
//! those with fewer light vertices (m < t) and those with more (m > t):
//!   w_t = 1 / (1 + L + E),
//!   L = Σ_{m<t} valid_m Π_{k=m}^{t−1} (p←(z_k)/p→(z_k))^β,
//!   E = Σ_{m>t} valid_m Π_{k=t}^{m−1} (p→(z_k)/p←(z_k))^β.
//! Seen from one subpath v_0, v_1, … (x_0.. for L, y_0.. for E) both are
//! the same sum. With q(v) = (p_other(v) / p_own(v))^β, the density of v
//! from the other side's walk over the density of its own walk (for either
//! subpath: `pdf_rev / pdf_fwd` of the vertex), and the strategy that takes
//! v_0..v_{c−1} from this side and the rest from the other,
//!   S_{e+1} = Σ_{c=0}^{e} valid_c Π_{l=c}^{e} q(v_l)
//! is L (or E) of the strategy whose subpath ends at v_e. valid_c is the
//! structural validity of that strategy: for c = 0 an emitter point taken
//! by the eye walk (always possible: area emitters) on the light side and
//! a hittable lens on the eye side, else v_{c−1} and v_c both non-delta.
//! The sum obeys
//!   S_{c+1} = q(v_c) · (valid_c + S_c),   S_0 = 0     ([`step`]).
//! The other side's density p_other(v_l) is fixed by the walk itself for
//! l ≤ e − 2 (it depends on v_{l+1} and v_{l+2} only), so the walk stores
//! S_{e−1} at v_e (`Vertex::ratio_sum`), and a strategy takes the last
//! steps, with the densities that its own connection changes: p_other of
//! v_e and v_{e−1} (and of v_{e−2} for a light walk through the lens,
//! whose end v_e is no vertex of the walk).
//!
//! A strategy with p_m = 0 adds r_m = 0 to the sum either way, so unlike
//! the product form no producibility test is needed. The result equals
//! `mis::weight` up to rounding (tests/it/mis_weights/: within 1e-9).

use super::mis::Combination;

/// The exponent β of the heuristic: 1 for balance, β for power.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heuristic {
    beta: f64,
}

impl Heuristic {
    /// The recursive form of `rule`, if it has one (balance and power).
    pub fn of(rule: Option<Combination>) -> Option<Heuristic> {
        match rule? {
            Combination::Balance => Some(Heuristic { beta: 1.0 }),
            Combination::Power(beta) => Some(Heuristic { beta }),
            _ => None,
        }
    }

    /// q(v) = (p_other / p_own)^β.
    #[inline(always)]
    pub fn ratio(self, other: f64, own: f64) -> f64 {
        let r = other / own;
        if self.beta == 1.0 {
            r
        } else if self.beta == 2.0 {
            r * r
        } else {
            r.powf(self.beta)
        }
    }
}

/// S_{c+1} = q(v_c) · (valid_c + S_c).
#[inline(always)]
pub fn step(sum: f64, q: f64, valid: bool) -> f64 {
    q * (sum + valid as u8 as f64)
}

/// w_t = 1 / (1 + L + E). A NaN (a 0·∞ of a path with a zero own
/// density, which the strategy could not have sampled) is weight 0, as in
/// the product form (p_t = 0).
#[inline(always)]
pub fn weight(light: f64, eye: f64) -> f64 {
    let w = 1.0 / (1.0 + light + eye);
    if w.is_nan() {
        0.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::mis::{product_form, uniform_stream, PathDensities};

    /// The recurrence, run over a whole path, against the product form.
    #[test]
    fn recurrence_matches_product_form_on_random_densities() {
        let mut next = uniform_stream(0x2545_f491_4f6c_dd1d);
        let mut checked = 0;
        for _ in 0..2000 {
            let n = 2 + (next() * 8.0) as usize;
            let fwd: Vec<f64> = (0..n).map(|_| (8.0 * next() - 4.0).exp()).collect();
            let rev: Vec<f64> = (0..n).map(|_| (8.0 * next() - 4.0).exp()).collect();
            let delta: Vec<bool> = (0..n).map(|k| k > 0 && k < n - 1 && next() < 0.2).collect();
            let lens = next() < 0.5;
            let d = PathDensities::new(&fwd, &rev, &delta);
            let (p, ok) = product_form(&d, lens);
            for rule in [
                Combination::Balance,
                Combination::Power(2.0),
                Combination::Power(0.7),
            ] {
                let h = Heuristic::of(Some(rule)).unwrap();
                for t in (0..=n).filter(|&t| ok[t]) {
                    // light side v_c = z_c (c < t), eye side v_c = z_{n−1−c}
                    let mut l = 0.0;
                    for c in 0..t {
                        let valid = c == 0 || !(delta[c - 1] | delta[c]);
                        l = step(l, h.ratio(rev[c], fwd[c]), valid);
                    }
                    let mut e = 0.0;
                    for c in 0..n - t {
                        let z = n - 1 - c;
                        let valid = if c == 0 {
                            lens
                        } else {
                            !(delta[z + 1] | delta[z])
                        };
                        e = step(e, h.ratio(fwd[z], rev[z]), valid);
                    }
                    let a = crate::transport::mis::weight(rule, t, &p, &ok);
                    let b = weight(l, e);
                    assert!(
                        (a - b).abs() <= 1e-12 * a,
                        "{rule:?} t={t}: {a} vs {b} ({d:?})"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 10_000, "{checked}");
    }
}

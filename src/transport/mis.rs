//! Densities of one path under every strategy, and the weight functions
//! that combine strategies (docs/notation.md#path-densities and
//! #combining-strategies).
//!
//! A path z_0 … z_{n−1} runs from the light (z_0) to the lens (z_{n−1}).
//! Strategy s ∈ 0..=n takes z_0..z_{s−1} from the light subpath and
//! z_s..z_{n−1} from the eye subpath; in the lecture's notation it is
//! C_{i,j} with i = s − 1, j = n − 1 − s (pbrt's (s, t) = (s, n − s)).
//! With p→(z_k) the area density of z_k sampled from the light side and
//! p←(z_k) from the eye side (both including Russian roulette), strategy s
//! produces the path with density
//!   p_s = Π_{k<s} p→(z_k) · Π_{k≥s} p←(z_k).
//! A delta vertex (mirror, glass) enters as its discrete lobe probability
//! with the geometric factors kept: every strategy able to produce the
//! path carries exactly one such δ per delta vertex, so they cancel in the
//! weights. Strategy s can produce the path iff its connection edge
//! z_{s−1}—z_s touches no delta vertex (s = 0 needs z_0 on an area
//! emitter: a delta-position light, `PathDensities::delta_light`, cannot
//! be hit; s = n needs a lens of finite area) and p_s > 0. A delta light
//! z_0 is no obstacle to the connection of s = 1: its emission direction
//! has a density (`light::point`); its own p→(z_0) is its selection
//! probability and p←(z_0) = 0.

/// Relative tolerance within which the maximum heuristic treats densities
/// as tied.
const TIE: f64 = 1e-4;

/// p→(z_k), p←(z_k) and the delta flag of one path vertex z_k.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VertexDensity {
    /// p→(z_k): area density of z_k sampled from the light side.
    pub fwd: f64,
    /// p←(z_k): area density of z_k sampled from the eye side.
    pub rev: f64,
    /// z_k scattered with a delta lobe (its densities are the lobe
    /// probability with the geometric factors).
    pub delta: bool,
}

/// The per-vertex densities of one path z_0..z_{n−1}: what every weight
/// rule needs, one [`VertexDensity`] per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathDensities {
    z: Vec<VertexDensity>,
    /// z_0 is a delta-position light (`point`, `spot`): strategy s = 0,
    /// C_{−1,n−1}, cannot produce the path.
    delta_light: bool,
}

impl PathDensities {
    /// From the three per-vertex sequences p→, p←, delta (equal lengths).
    pub fn new(fwd: &[f64], rev: &[f64], delta: &[bool]) -> PathDensities {
        assert!(fwd.len() == rev.len() && rev.len() == delta.len());
        let z = (fwd.iter().zip(rev).zip(delta))
            .map(|((&fwd, &rev), &delta)| VertexDensity { fwd, rev, delta })
            .collect();
        PathDensities {
            z,
            delta_light: false,
        }
    }

    /// The same path with z_0 marked as a delta-position light (or not).
    pub fn with_delta_light(mut self, delta_light: bool) -> PathDensities {
        self.delta_light = delta_light;
        self
    }

    /// Marks z_0 as a delta-position light (or not).
    #[inline]
    pub fn set_delta_light(&mut self, delta_light: bool) {
        self.delta_light = delta_light;
    }

    /// Is z_0 a delta-position light?
    #[inline]
    pub fn delta_light(&self) -> bool {
        self.delta_light
    }

    /// n, the number of path vertices.
    #[inline]
    pub fn len(&self) -> usize {
        self.z.len()
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }

    /// Sizes the path to n vertices; entries already present keep their
    /// (stale) values, so a caller writes all n of them.
    #[inline]
    pub fn resize(&mut self, n: usize) {
        self.z.resize(n, VertexDensity::default());
    }

    /// The vertices z_0..z_{n−1}.
    #[inline]
    pub fn vertices(&self) -> &[VertexDensity] {
        &self.z
    }

    /// p→(z_k) for k = 0..n.
    pub fn fwd(&self) -> impl Iterator<Item = f64> + '_ {
        self.z.iter().map(|v| v.fwd)
    }

    /// p←(z_k) for k = 0..n.
    pub fn rev(&self) -> impl Iterator<Item = f64> + '_ {
        self.z.iter().map(|v| v.rev)
    }

    /// Does the path have a delta vertex?
    pub fn has_delta(&self) -> bool {
        self.z.iter().any(|v| v.delta)
    }
}

impl std::ops::Index<usize> for PathDensities {
    type Output = VertexDensity;
    #[inline]
    fn index(&self, k: usize) -> &VertexDensity {
        &self.z[k]
    }
}

impl std::ops::IndexMut<usize> for PathDensities {
    #[inline]
    fn index_mut(&mut self, k: usize) -> &mut VertexDensity {
        &mut self.z[k]
    }
}

/// p_s for s = 0..=n from the per-vertex densities, written to `out`
/// (length n + 1).
pub fn strategy_densities(d: &PathDensities, out: &mut [f64]) {
    let z = d.vertices();
    let n = z.len();
    debug_assert!(out.len() == n + 1);
    // out[s] = prefix_fwd(s) * suffix_rev(s)
    let mut suffix = 1.0;
    out[n] = 1.0;
    for s in (0..n).rev() {
        suffix *= z[s].rev;
        out[s] = suffix;
    }
    let mut prefix = 1.0;
    for s in 0..=n {
        out[s] *= prefix;
        if s < n {
            prefix *= z[s].fwd;
        }
    }
}

/// Structural validity of strategy s for a path with the delta flags of
/// `d` (see the module doc).
#[inline]
pub fn structurally_valid(s: usize, d: &PathDensities, lens_hittable: bool) -> bool {
    let n = d.len();
    if s == 0 {
        !d.delta_light
    } else if s == n {
        lens_hittable
    } else {
        !d[s - 1].delta && !d[s].delta
    }
}

/// Which strategies can produce the path: structurally valid and p_s > 0.
pub fn can_produce(p: &[f64], d: &PathDensities, lens_hittable: bool, out: &mut [bool]) {
    for s in 0..p.len() {
        out[s] = p[s] > 0.0 && p[s].is_finite() && structurally_valid(s, d, lens_hittable);
    }
}

/// A combination rule: the weight of strategy `s` for a path whose
/// strategy densities are `p` and producibility `ok` (both length n + 1).
/// (The single-technique estimators have no rule: `Estimator::chosen`.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Combination {
    /// w = 1 / #{strategies able to produce the path}.
    Uniform,
    /// w_s = p_s / Σ p_m.
    Balance,
    /// w_s = p_s^β / Σ p_m^β.
    Power(f64),
    /// w_s = 1 for the largest p_s (ties within a relative 1e-4: lowest
    /// s), else 0.
    Maximum,
    /// Strategies with p_m < α·max p dropped, balance among the rest.
    Cutoff(f64),
    /// Optimal MIS from a pilot (`transport::optimal`, `pilot`);
    /// `reused`: the pilot is the render's own first passes (a negative
    /// control, biased by construction); `progressive`: α re-solved
    /// during the render from the pilot and the run's earlier passes
    /// (slightly biased). Without its tables: balance.
    Optimal { reused: bool, progressive: bool },
    /// Variance-aware balance from a pilot (`transport::optimal`).
    /// Without its tables: balance.
    VarianceAware,
}

/// Weight of strategy `s` under `rule`.
pub fn weight(rule: Combination, s: usize, p: &[f64], ok: &[bool]) -> f64 {
    if !ok[s] {
        return 0.0;
    }
    let ps = p[s];
    match rule {
        Combination::Uniform => 1.0 / ok.iter().filter(|&&b| b).count() as f64,
        Combination::Balance | Combination::Optimal { .. } | Combination::VarianceAware => {
            // Σ (p_m / p_s) is better conditioned than dividing sums.
            let sum: f64 = (0..p.len()).filter(|&m| ok[m]).map(|m| p[m] / ps).sum();
            1.0 / sum
        }
        Combination::Power(beta) => {
            let sum: f64 = (0..p.len())
                .filter(|&m| ok[m])
                .map(|m| (p[m] / ps).powf(beta))
                .sum();
            1.0 / sum
        }
        Combination::Maximum => {
            // Densities of the same path computed along different
            // strategies differ by rounding, and exact ties are common
            // (in the furnace every area density is the same): values
            // within a relative 1e-4 of the maximum count as tied, and the
            // lowest tied s takes the path, consistently for every s.
            let pmax = (0..p.len())
                .filter(|&m| ok[m])
                .map(|m| p[m])
                .fold(0.0, f64::max);
            let best = (0..p.len()).find(|&m| ok[m] && p[m] >= pmax * (1.0 - TIE));
            if best == Some(s) {
                1.0
            } else {
                0.0
            }
        }
        Combination::Cutoff(alpha) => {
            let pmax = (0..p.len())
                .filter(|&m| ok[m])
                .map(|m| p[m])
                .fold(0.0, f64::max);
            let keep = |m: usize| ok[m] && p[m] >= alpha * pmax;
            if !keep(s) {
                return 0.0;
            }
            let sum: f64 = (0..p.len()).filter(|&m| keep(m)).map(|m| p[m] / ps).sum();
            1.0 / sum
        }
    }
}

/// Weight of strategy `t` under `Uniform`, `Balance` or `Power(β)` straight
/// from the per-vertex densities, in one pass and without the products
/// p_s: with the ratios r_s = p_s / p_t, r_t = 1 and (from the product
/// form in the module doc)
///   r_{s+1} = r_s · p→(z_s) / p←(z_s),   r_{s−1} = r_s · p←(z_{s−1}) / p→(z_{s−1}),
/// balance is w_t = 1 / Σ_m r_m and power w_t = 1 / Σ_m r_m^β over the
/// strategies m that can produce the path (structurally valid and
/// 0 < r_m < ∞, i.e. p_m > 0); uniform counts them. Equal to [`weight`]
/// up to rounding. `None` for the other rules. The renderer uses it for
/// uniform; balance and power take the O(1) form of `recursive`.
pub fn weight_ratio(
    rule: Combination,
    t: usize,
    d: &PathDensities,
    lens_hittable: bool,
) -> Option<f64> {
    match rule {
        Combination::Uniform => Some(ratio_sum(t, d, lens_hittable, |_| 1.0)),
        Combination::Balance => Some(ratio_sum(t, d, lens_hittable, |r| r)),
        Combination::Power(2.0) => Some(ratio_sum(t, d, lens_hittable, |r| r * r)),
        Combination::Power(b) => Some(ratio_sum(t, d, lens_hittable, |r| r.powf(b))),
        _ => None,
    }
}

/// 1 / Σ_m term(r_m) of [`weight_ratio`]; 0 when p_t = Π_{k<t} p→(z_k) ·
/// Π_{k≥t} p←(z_k) is not positive and finite. Otherwise each of those
/// factors, which are exactly the divisors of the two passes, is.
#[inline(always)]
fn ratio_sum(t: usize, d: &PathDensities, lens_hittable: bool, term: impl Fn(f64) -> f64) -> f64 {
    let z = d.vertices();
    let n = z.len();
    assert!(t <= n);
    // 0 < x < ∞ (false for NaN).
    let usable = |x: f64| x > 0.0 && x < f64::INFINITY;
    // Strategy s is structurally valid iff s = 0 and z_0 is no delta light,
    // or s = n and the lens is hittable, or z_{s−1}, z_s are both non-delta.
    let pt = z[..t].iter().map(|v| v.fwd).product::<f64>()
        * z[t..].iter().map(|v| v.rev).product::<f64>();
    if !usable(pt) || !structurally_valid(t, d, lens_hittable) {
        return 0.0;
    }
    let mut sum = term(1.0);
    // Upwards: s = k + 1 for k = t..n−1.
    let mut r = 1.0;
    for k in t..n {
        r *= z[k].fwd / z[k].rev;
        let valid = if k + 1 == n {
            lens_hittable
        } else {
            !(z[k].delta | z[k + 1].delta)
        };
        if valid && usable(r) {
            sum += term(r);
        }
    }
    // Downwards: s = k for k = t−1..0.
    r = 1.0;
    for k in (0..t).rev() {
        r *= z[k].rev / z[k].fwd;
        let valid = if k == 0 {
            !d.delta_light
        } else {
            !(z[k - 1].delta | z[k].delta)
        };
        if valid && usable(r) {
            sum += term(r);
        }
    }
    1.0 / sum
}

/// A deterministic stream of uniform numbers in [0, 1) (xorshift64) for
/// the unit tests of the weights.
#[cfg(test)]
pub(crate) fn uniform_stream(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// p_s and producibility of every strategy s = 0..=n, for the unit tests.
#[cfg(test)]
pub(crate) fn product_form(d: &PathDensities, lens_hittable: bool) -> (Vec<f64>, Vec<bool>) {
    let n = d.len();
    let (mut p, mut ok) = (vec![0.0; n + 1], vec![false; n + 1]);
    strategy_densities(d, &mut p);
    can_produce(&p, d, lens_hittable, &mut ok);
    (p, ok)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn densities_are_prefix_times_suffix() {
        let d = PathDensities::new(&[2.0, 3.0, 5.0], &[7.0, 11.0, 13.0], &[false; 3]);
        let mut p = [0.0; 4];
        strategy_densities(&d, &mut p);
        assert_eq!(
            p,
            [
                7.0 * 11.0 * 13.0,
                2.0 * 11.0 * 13.0,
                2.0 * 3.0 * 13.0,
                2.0 * 3.0 * 5.0
            ]
        );
    }

    #[test]
    fn validity_excludes_delta_connections_and_pinhole() {
        // z_0 light, z_1 mirror, z_2 diffuse, z_3 lens
        let d = PathDensities::new(&[1.0; 4], &[1.0; 4], &[false, true, false, false]);
        let v: Vec<bool> = (0..=4).map(|s| structurally_valid(s, &d, false)).collect();
        assert_eq!(v, vec![true, false, false, true, false]);
        assert!(structurally_valid(4, &d, true));
    }

    /// A path from a delta light (z_0 flagged, p←(z_0) = 0 as the
    /// renderer computes it): s = 0 is excluded, the others keep weights
    /// that sum to 1, in the product and the ratio form alike, while the
    /// flag alone (with a p←(z_0) that is not 0) also excludes s = 0.
    #[test]
    fn delta_light_excludes_only_the_strategy_that_hits_it() {
        let mut next = uniform_stream(0x5eed_1e55_0000_0001);
        for _ in 0..500 {
            let n = 2 + (next() * 6.0) as usize;
            let fwd: Vec<f64> = (0..n).map(|_| (8.0 * next() - 4.0).exp()).collect();
            let mut rev: Vec<f64> = (0..n).map(|_| (8.0 * next() - 4.0).exp()).collect();
            if next() < 0.5 {
                rev[0] = 0.0;
            }
            let delta: Vec<bool> = (0..n).map(|k| k > 0 && k < n - 1 && next() < 0.2).collect();
            let lens = next() < 0.5;
            let d = PathDensities::new(&fwd, &rev, &delta).with_delta_light(true);
            let (p, ok) = product_form(&d, lens);
            assert!(!ok[0] && !structurally_valid(0, &d, lens));
            // s = 1 connects to the light itself: valid unless z_1 is delta
            assert_eq!(structurally_valid(1, &d, lens), n == 1 || !delta[1]);
            for rule in [
                Combination::Balance,
                Combination::Power(2.0),
                Combination::Uniform,
            ] {
                let w: Vec<f64> = (0..=n).map(|t| weight(rule, t, &p, &ok)).collect();
                let sum: f64 = w.iter().sum();
                if ok.iter().any(|&b| b) {
                    assert!((sum - 1.0).abs() < 1e-9, "{rule:?}: {w:?}");
                }
                assert_eq!(w[0], 0.0);
                for t in 0..=n {
                    let b = weight_ratio(rule, t, &d, lens).unwrap();
                    assert!(
                        (w[t] - b).abs() <= 1e-9 * w[t].max(1e-300),
                        "{rule:?} t={t}"
                    );
                }
            }
        }
    }

    #[test]
    fn ratio_weights_match_product_weights() {
        // Deterministic pseudo-random densities with zeros and delta flags.
        let mut next = uniform_stream(0x9e37_79b9_7f4a_7c15);
        let rules = [
            Combination::Uniform,
            Combination::Balance,
            Combination::Power(2.0),
            Combination::Power(1.5),
        ];
        let mut checked = 0;
        for _ in 0..2000 {
            let n = 2 + (next() * 8.0) as usize;
            let mut dens = || {
                let u = next();
                if u < 0.05 {
                    0.0
                } else {
                    (20.0 * u - 10.0).exp()
                }
            };
            let fwd: Vec<f64> = (0..n).map(|_| dens()).collect();
            let rev: Vec<f64> = (0..n).map(|_| dens()).collect();
            let delta: Vec<bool> = (0..n).map(|k| k > 0 && next() < 0.15).collect();
            let lens = next() < 0.5;
            let d = PathDensities::new(&fwd, &rev, &delta);
            let (p, ok) = product_form(&d, lens);
            for rule in rules {
                for t in 0..=n {
                    let a = weight(rule, t, &p, &ok);
                    let b = weight_ratio(rule, t, &d, lens).unwrap();
                    assert!(
                        (a - b).abs() <= 1e-9 * a.abs().max(1e-300),
                        "{rule:?} t={t}: {a} vs {b} ({d:?})"
                    );
                    checked += (a > 0.0) as usize;
                }
            }
        }
        assert!(
            checked > 1000,
            "too few positive weights compared: {checked}"
        );
        let one = PathDensities::new(&[1.0], &[1.0], &[false]);
        assert_eq!(weight_ratio(Combination::Maximum, 0, &one, false), None);
    }
}

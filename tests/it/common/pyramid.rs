//! Furnace-style tests of a scene with a closed form per path length:
//! R seeded renders with the pyramid, each render's image mean of every
//! strategy C_{i,j} (unweighted), of every length's weighted sum and of
//! the estimator's image is one sample of a one-sample t-test against the
//! closed form (tests/it/furnace.rs, tests/it/point_light.rs).

use super::{image_mean, t_test};
use mislab::scene::Scene;
use mislab::transport::bdpt::Defect;
use mislab::transport::render::pyramid_strategies;
use mislab::transport::Strategy;
use mislab::transport::{render, Estimator, RenderSettings};

/// Per-run image means of every pyramid strategy (unweighted), every
/// per-length weighted sum, and the weighted image.
pub struct PyramidRuns {
    pub strategies: Vec<Strategy>,
    pub unweighted: Vec<Vec<f64>>,
    pub per_length_weighted: Vec<Vec<f64>>,
    pub image: Vec<f64>,
    pub nmax: u32,
}

/// `runs` renders of `scene` with estimator `est` and the pyramid, `spp`
/// samples per pixel, at most `nmax` vertices, seeds `seed0 + run`.
pub fn pyramid_runs(
    scene: &Scene,
    est: &str,
    defect: Defect,
    nmax: u32,
    runs: u64,
    spp: u32,
    seed0: u64,
) -> PyramidRuns {
    let est = Estimator::parse(est).unwrap();
    let strategies = pyramid_strategies(nmax);
    let mut r = PyramidRuns {
        unweighted: vec![Vec::new(); strategies.len()],
        per_length_weighted: vec![Vec::new(); nmax as usize + 1],
        image: Vec::new(),
        strategies,
        nmax,
    };
    for run in 0..runs {
        let mut st = RenderSettings::new(spp, nmax, seed0 + run);
        st.pyramid = true;
        st.defect = defect;
        let out = render(scene, &est, &st, &|_| {});
        assert_eq!(out.nonfinite, 0);
        let mut per_len = vec![0.0; nmax as usize + 1];
        for (k, (_, u, w)) in out.pyramid.iter().enumerate() {
            r.unweighted[k].push(image_mean(u));
            per_len[r.strategies[k].n()] += image_mean(w);
        }
        for n in 2..=nmax as usize {
            r.per_length_weighted[n].push(per_len[n]);
        }
        r.image.push(image_mean(&out.image));
    }
    r
}

/// Every check of a pyramid render at per-test level `level`: each
/// strategy unweighted against `expected(st)` (the closed form of its
/// length, or 0 where it cannot produce the paths), each length's
/// weighted sum against `per_length(n)`, the image against the sum of
/// `per_length`; `name` names the estimator. `rounding`: a relative
/// allowance for f32 rounding, for strategies whose estimate has (almost)
/// no variance (NEE from a point light at a sphere's centre is exact up to
/// rounding): a mean within `rounding`·|expected| passes whatever its
/// p-value. Returns the failures.
pub fn pyramid_failures(
    r: &PyramidRuns,
    name: &str,
    expected: &dyn Fn(Strategy) -> f64,
    per_length: &dyn Fn(u32) -> f64,
    level: f64,
    rounding: f64,
    print: bool,
) -> Vec<String> {
    let mut fails = Vec::new();
    let mut check = |what: String, x: &[f64], mu: f64| {
        let (t, p) = t_test(x, mu);
        let m = x.iter().sum::<f64>() / x.len() as f64;
        if print {
            println!("{what:>22}: mean {m:.5} expected {mu:.5} t {t:+.2} p {p:.3}");
        }
        if p < level && (m - mu).abs() > rounding * mu.abs() {
            fails.push(format!(
                "{what}: mean {m} expected {mu} (t = {t:.2}, p = {p:.2e})"
            ));
        }
    };
    for (k, &st) in r.strategies.iter().enumerate() {
        check(format!("{st} unweighted"), &r.unweighted[k], expected(st));
    }
    for n in 2..=r.nmax {
        check(
            format!("{name} n={n}"),
            &r.per_length_weighted[n as usize],
            per_length(n),
        );
    }
    let total: f64 = (2..=r.nmax).map(per_length).sum();
    check(format!("{name} image"), &r.image, total);
    fails
}

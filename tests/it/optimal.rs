//! Optimal MIS (src/transport/optimal.rs) on toy integrands with known
//! answers, and the partition of unity of its weights on random paths.
//!
//! Toy: ∫_0^1 f, techniques p_1 = 1 and p_2 = 2x, one sample each (the
//! normalized case c = 1 of the module doc, so the system is A α = b).
//! - f = 0.3·p_1 + 0.7·p_2 lies in the span of the techniques: α = (0.3,
//!   0.7) exactly, from any pilot (b̂ = Â α holds sample by sample), and the
//!   optimal estimator has zero variance.
//! - f = x³: A and b in closed form (L = ln 3 / 2: A = [[L, 1−L], [1−L, L]],
//!   b_1 = (8/3 − ln 3)/16, b_2 = 1/4 − b_1); α solved from a quadrature of
//!   A and b matches A⁻¹b within 1e-3 (α_1 < 0: negative weights). Over
//!   100 000 seeded estimates the optimal estimator's variance is below
//!   balance's, and a deliberately wrong α (negative control) is still
//!   unbiased (|mean − 1/4| < 4 standard errors, fixed seed: a 6e-5
//!   false-failure rate) with a larger variance than the optimum.
//!
//! Weights: on 2000 random paths (random per-vertex densities with zeros
//! and delta vertices, random α with both signs) the optimal weights of
//! the strategies able to produce the path sum to 1 within 1e-9, and
//! some of them are negative.

use mislab::rng::Sampler;
use mislab::transport::mis::{can_produce, strategy_densities, PathDensities};
use mislab::transport::optimal::{balance_shares, contribution, solve, weights};

use crate::common::mean_se;

const L: f64 = 0.549_306_144_334_054_8; // ln 3 / 2

fn p(x: f64) -> [f64; 2] {
    [1.0, 2.0 * x]
}

/// One estimate of ∫f: a sample of each technique, weighted by `alpha`
/// (α = 0 is balance).
fn estimate(f: &impl Fn(f64) -> f64, alpha: &[f64], s: &mut Sampler) -> f64 {
    let xs = [s.next_f32() as f64, (s.next_f32() as f64).sqrt()];
    let ok = [true, true];
    let mut q = [0.0; 2];
    let mut sum = 0.0;
    for (t, &x) in xs.iter().enumerate() {
        let d = p(x);
        if !balance_shares(&d, &ok, &mut q) {
            continue;
        }
        sum += contribution(alpha, t, f(x) / d[t], &q);
    }
    sum
}

/// α from A and b estimated by the midpoint rule with `k` points (c = 1).
fn alpha_by_quadrature(f: &impl Fn(f64) -> f64, k: usize) -> [f64; 2] {
    let (mut a, mut b) = ([0.0; 4], [0.0; 2]);
    for u in 0..k {
        let x = (u as f64 + 0.5) / k as f64;
        let d = p(x);
        let s = d[0] + d[1];
        for i in 0..2 {
            for j in 0..2 {
                a[i * 2 + j] += d[i] * d[j] / s / k as f64;
            }
            b[i] += f(x) * d[i] / s / k as f64;
        }
    }
    let mut alpha = [0.0; 2];
    assert!(solve(&a, &[1.0, 1.0], &b, 2, 1, &mut alpha));
    alpha
}

fn variance(f: &impl Fn(f64) -> f64, alpha: &[f64], seed: u64) -> (f64, f64, f64) {
    let mut s = Sampler::new(&[seed]);
    let xs: Vec<f64> = (0..100_000).map(|_| estimate(f, alpha, &mut s)).collect();
    let (m, se) = mean_se(&xs);
    let var = se * se * xs.len() as f64;
    (m, se, var)
}

#[test]
fn integrand_in_the_span_gives_its_coefficients_and_zero_variance() {
    let f = |x: f64| 0.3 + 0.7 * 2.0 * x;
    // A pilot of 200 samples per technique (the renderer's fold).
    let mut s = Sampler::new(&[11]);
    let (mut a, mut b) = ([0.0; 4], [0.0; 2]);
    for _ in 0..200 {
        for x in [s.next_f32() as f64, (s.next_f32() as f64).sqrt()] {
            let d = p(x);
            let sum = d[0] + d[1];
            for i in 0..2 {
                for j in 0..2 {
                    a[i * 2 + j] += d[i] * d[j] / (sum * sum) / 200.0;
                }
                b[i] += f(x) * d[i] / (sum * sum) / 200.0;
            }
        }
    }
    let mut alpha = [0.0; 2];
    assert!(solve(&a, &[1.0, 1.0], &b, 2, 1, &mut alpha));
    assert!(
        (alpha[0] - 0.3).abs() < 1e-3 && (alpha[1] - 0.7).abs() < 1e-3,
        "{alpha:?}"
    );
    let (m, _, var) = variance(&f, &alpha, 5);
    assert!(
        (m - 1.0).abs() < 1e-4 && var < 1e-6,
        "mean {m}, variance {var}"
    );
}

#[test]
fn solved_alpha_matches_closed_form_and_beats_balance() {
    let f = |x: f64| x * x * x;
    let b1 = (8.0 / 3.0 - 3f64.ln()) / 16.0;
    let b2 = 0.25 - b1;
    let det = L * L - (1.0 - L) * (1.0 - L);
    let exact = [
        (L * b1 - (1.0 - L) * b2) / det,
        (L * b2 - (1.0 - L) * b1) / det,
    ];
    let alpha = alpha_by_quadrature(&f, 100_000);
    for k in 0..2 {
        assert!(
            (alpha[k] - exact[k]).abs() < 1e-3,
            "α {alpha:?} vs closed form {exact:?}"
        );
    }
    assert!(exact[0] < 0.0, "the toy should have a negative α");
    let (m_opt, se_opt, v_opt) = variance(&f, &alpha, 1);
    let (m_bal, se_bal, v_bal) = variance(&f, &[0.0, 0.0], 2);
    let (m_bad, se_bad, v_bad) = variance(&f, &[0.6, -0.35], 3);
    for (name, m, se) in [
        ("optimal", m_opt, se_opt),
        ("balance", m_bal, se_bal),
        ("wrong α", m_bad, se_bad),
    ] {
        assert!(
            (m - 0.25).abs() < 4.0 * se,
            "{name}: mean {m} ± {se} is not 1/4"
        );
    }
    assert!(v_opt < v_bal, "optimal {v_opt} vs balance {v_bal}");
    assert!(v_bad > 1.5 * v_opt, "wrong α {v_bad} vs optimal {v_opt}");
}

#[test]
fn optimal_weights_sum_to_one_on_random_paths() {
    let mut s = Sampler::new(&[0x5eed]);
    let mut u = || s.next_f32() as f64;
    let (mut negative, mut checked) = (0, 0);
    for _ in 0..2000 {
        let n = 2 + (u() * 8.0) as usize;
        let dens = |u: f64| {
            if u < 0.05 {
                0.0
            } else {
                (20.0 * u - 10.0).exp()
            }
        };
        let fwd: Vec<f64> = (0..n).map(|_| dens(u())).collect();
        let rev: Vec<f64> = (0..n).map(|_| dens(u())).collect();
        let delta: Vec<bool> = (0..n).map(|k| k > 0 && u() < 0.15).collect();
        let lens = u() < 0.5;
        let d = PathDensities::new(&fwd, &rev, &delta);
        let (mut p, mut ok) = (vec![0.0; n + 1], vec![false; n + 1]);
        strategy_densities(&d, &mut p);
        can_produce(&p, &d, lens, &mut ok);
        if !ok.iter().any(|&b| b) {
            continue;
        }
        let pmax = p.iter().cloned().fold(0.0, f64::max);
        // α of the n − 1 unknowns on the scale of f, both signs.
        let f = pmax * (0.1 + u());
        let alpha: Vec<f64> = (0..n - 1).map(|_| (u() - 0.5) * 4.0 * f / pmax).collect();
        let w = weights(&alpha, f, &p, &ok);
        let sum: f64 = w.iter().sum();
        assert!((sum - 1.0).abs() < 1e-9, "Σw = {sum}: {w:?}");
        for t in 0..=n {
            if !ok[t] {
                assert_eq!(w[t], 0.0);
            }
        }
        negative += w.iter().any(|&x| x < 0.0) as usize;
        checked += 1;
    }
    assert!(
        checked > 1500 && negative > 100,
        "{checked} paths, {negative} with w < 0"
    );
}

/// Runs a small experiment of `estimators` on `scene` (balance reference)
/// and checks it at the default level α = 0.01.
fn check_small(
    scene: &str,
    estimators: &[&str],
    seed: u64,
    res: u32,
    max_vertices: u32,
) -> mislab::check::Report {
    use mislab::experiment::{run, Results, RunOptions, Spec};
    let root = std::env::temp_dir().join(format!(
        "mislab-optimal-{}-{scene}-{seed}-{res}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&root);
    let est: Vec<String> = estimators.iter().map(|e| format!("\"{e}\"")).collect();
    let text = format!(
        r#"{{"name":"opt-{scene}","scene":"{scene}","resolution":[{res},{res}],
            "max_vertices":{max_vertices},"estimators":[{}],"pyramid":true,"spp":8,"runs":8,
            "reference":{{"estimator":"balance","spp":256,"batches":16}},"seed":{seed}}}"#,
        est.join(",")
    );
    let spec = Spec::parse(&text, "opt").unwrap();
    let opts = RunOptions {
        out: Some(root.join("out")),
        quiet: true,
        references: Some(root.join("references")),
        ..Default::default()
    };
    let dir = run(&spec, None, &opts).unwrap();
    let results = Results::load(&dir).unwrap();
    let input = mislab::check::CheckInput::load(&results).unwrap();
    let report = mislab::check::check(&input, &mislab::check::CheckConfig::default());
    let _ = std::fs::remove_dir_all(&root);
    report
}

/// `mislab check` passes `optimal` (independent pilot) and
/// `variance-aware` on the furnace, the Cornell box and veach-mis (24²,
/// 4 vertices, 8 runs × 8 spp, family-wise level 0.01, fixed seeds); the
/// store of `optimal:reused` (Cornell 32², 5 vertices, 8 runs × 8 spp) is
/// flagged as biased by construction (and `optimal:progressive` as slightly
/// biased, in the same store) and fails test 1 (its bias measured
/// at −0.00092 ± 0.00016 of a mean 0.11 on this store: about 6 standard
/// errors).
#[test]
fn check_passes_pilot_estimators_and_flags_the_reused_pilot() {
    for scene in ["furnace", "cornell", "veach-mis"] {
        let r = check_small(scene, &["balance", "optimal", "variance-aware"], 3, 24, 4);
        let failed: Vec<String> = (r.failures().iter())
            .filter(|f| f.subject == "optimal" || f.subject == "variance-aware")
            .map(|f| {
                format!(
                    "{} [{} {}] t={:.2}",
                    f.subject, f.test, f.scope, f.statistic
                )
            })
            .collect();
        assert!(failed.is_empty(), "{scene}: {failed:?}");
        assert!(
            r.rows.iter().any(|row| row.subject == "optimal"),
            "{scene}: no row for optimal"
        );
    }
    // The negative control, where the test has power (32², 5 vertices):
    // the reused pilot is flagged in the notes and found biased by test 1.
    // `optimal:progressive` (α from the run's earlier passes) is flagged
    // too, whatever its tests find.
    let r = check_small(
        "cornell",
        &["balance", "optimal:reused", "optimal:progressive"],
        1,
        32,
        5,
    );
    assert!(
        r.notes
            .iter()
            .any(|n| n.starts_with("optimal:reused: biased by construction")),
        "{:?}",
        r.notes
    );
    assert!(
        (r.notes.iter())
            .any(|n| n.starts_with("optimal:progressive: slightly biased by construction")),
        "{:?}",
        r.notes
    );
    assert!(
        (r.failures().iter()).any(|f| f.subject == "optimal:reused" && f.test == "1 reference"),
        "the reused pilot's bias went undetected: {:?}",
        r.rows
            .iter()
            .filter(|f| f.subject == "optimal:reused")
            .map(|f| (f.test.clone(), f.scope.clone(), f.statistic))
            .collect::<Vec<_>>()
    );
}

/// Same seed → bit-identical image and pilot tables at 1 and 2 threads.
#[test]
fn pilot_estimators_are_deterministic_at_any_thread_count() {
    use mislab::transport::{render, Estimator, RenderSettings};
    let mut scene = mislab::scene::builtin::furnace_with(0.5, 1.0, 0.2).unwrap();
    scene.camera = scene.camera.with_resolution(9, 7);
    for name in ["optimal", "variance-aware", "optimal:progressive"] {
        let est = Estimator::parse(name).unwrap();
        let st = RenderSettings::new(4, 5, 3);
        let at = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| render(&scene, &est, &st, &|_| {}))
        };
        let (a, b) = (at(1), at(2));
        assert_eq!(a.image, b.image, "{name}");
        let (ta, tb) = (a.pilot.unwrap(), b.pilot.unwrap());
        let (ia, ib) = (ta.images(), tb.images());
        assert!(!ia.is_empty());
        for (x, y) in ia.iter().zip(&ib) {
            assert_eq!(x, y, "{name}");
        }
        assert_eq!(a.nonfinite, 0);
    }
}

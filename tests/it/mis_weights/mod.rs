//! MIS bookkeeping on random paths in random scenes (diffuse, glossy,
//! conductor, mirror, glass; pinhole and thin lens):
//! - the densities the strategies computed incrementally during the walks
//!   equal the densities recomputed from scratch from the path's vertices
//!   (relative 1e-3, the f32 storage of the vertices);
//! - for every combination the weights sum to 1 (within 1e-6) over the
//!   strategies able to produce the path and are 0 for the others;
//! - the weights the renderer uses (balance and power: the O(1) recursive
//!   form of src/transport/recursive.rs) equal the product-form weights
//!   `mis::weight` of the same densities within 1e-9 relative;
//! - with point and spot lights (delta positions) in the scene: the same,
//!   and every path from them is flagged, has p←(z_0) = 0 and weight 0
//!   for s = 0 (C_{−1,j}, which cannot produce it) under every rule;
//! - with a constant environment light over open boxes: the same for the
//!   paths from its vertex at infinity (escaped eye walks, NEE, light
//!   walks from its disc), with the point and spot lights too;
//! - negative controls: a deliberately wrong density (the lens density
//!   doubled, the environment's disc density halved) is caught by the
//!   from-scratch comparison, and recursive
//!   weights with a stale reverse density (`Defect::StaleReverseDensity`)
//!   by the weight comparison.

mod scenes;

use scenes::{random_scene, random_scene_with};

use mislab::math::{Rgb, Vec3};
use mislab::rng::Sampler;
use mislab::scene::Scene;
use mislab::transport::bdpt::{sample_pixel, Defect, Plan, Scratch, Sink};
use mislab::transport::mis::{can_produce, strategy_densities, weight, Combination, PathDensities};
use mislab::transport::vertex::{cos_at, pdf_area, pdf_towards, Vertex};
use mislab::transport::{Estimator, Strategy};

/// p→ and p← of every vertex of z, from the vertices alone.
/// `disc_factor` scales the environment's disc density 1/(πr²) (1: the
/// true one; else a negative control).
fn densities_from_scratch(
    scene: &Scene,
    z: &[Vertex],
    lens_factor: f64,
    disc_factor: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = z.len();
    let mut fwd = vec![0.0; n];
    let mut rev = vec![0.0; n];
    let light = z[0].light;
    fwd[0] = scene.lights.pdf_point(light) as f64;
    // the environment's z_0 is a direction (its normal): p(d) in solid
    // angle, the first hit |cos θ_1|/(πr²), densities towards it in solid
    // angle (`pdf_towards`)
    let env = scene.lights.env_of(light);
    fwd[1] = match env {
        Some(e) => e.pdf_first_hit(z[1].ng, z[0].ng) * disc_factor,
        None => {
            let d01 = z[1].p - z[0].p;
            let w01 = d01.normalize();
            scene.lights.pdf_direction(light, z[0].ng, w01) as f64 * cos_at(z[1].ng, w01) as f64
                / d01.length_squared() as f64
        }
    };
    for k in 2..n {
        let arrival = if k == 2 && env.is_some() {
            z[0].ng
        } else {
            (z[k - 2].p - z[k - 1].p).normalize()
        };
        fwd[k] = pdf_area(scene, &z[k - 1], arrival, z[k].p, z[k].ng);
    }
    rev[n - 1] = scene.camera.lens_pdf_area() as f64 * lens_factor;
    rev[n - 2] = pdf_towards(scene, &z[n - 1], Vec3::ZERO, &z[n - 2]);
    for k in (0..n.saturating_sub(2)).rev() {
        let arrival = (z[k + 2].p - z[k + 1].p).normalize();
        rev[k] = pdf_towards(scene, &z[k + 1], arrival, &z[k]);
    }
    (fwd, rev)
}

const RULES: &[Combination] = &[
    Combination::Uniform,
    Combination::Balance,
    Combination::Power(2.0),
    Combination::Power(3.5),
    Combination::Maximum,
    Combination::Cutoff(0.1),
];

/// What one audit found.
#[derive(Default)]
struct Report {
    paths: usize,
    density_mismatches: usize,
    worst_density: f64,
    weight_failures: Vec<String>,
    lengths: [usize; 8],
    delta_paths: usize,
    lens_paths: usize,
    /// Paths that start on a point or spot light.
    delta_light_paths: usize,
    /// Paths from the environment light by strategy: s = 0 (an escaped
    /// eye walk), s = 1 (NEE towards it), s ≥ 2 (a light walk from it).
    env_paths: [usize; 3],
    /// The renderer's weights against the product form of its rule.
    rule_weights: usize,
    rule_mismatches: Vec<String>,
    worst_rule: f64,
}

struct Audit<'a> {
    scene: &'a Scene,
    rule: Option<Combination>,
    lens_factor: f64,
    disc_factor: f64,
    r: Report,
}

impl Sink for Audit<'_> {
    fn add(&mut self, _: Strategy, _: Option<u32>, _: Rgb, _: f64) {}
    fn audit(&mut self, z: &[Vertex], d: &PathDensities, st: Strategy, w_used: f64) {
        let scene = self.scene;
        let n = z.len();
        let s = st.s();
        assert_eq!((d.len(), st.n()), (n, n));
        let r = &mut self.r;
        r.paths += 1;
        r.lengths[n.min(7)] += 1;
        if d.has_delta() {
            r.delta_paths += 1;
        }
        if s == n {
            r.lens_paths += 1;
        }
        // a path from a point/spot light: flagged so, z_0 unreachable from
        // the eye (p←(z_0) = 0), so that s = 0 cannot produce it
        let delta_light = scene.lights.is_delta(z[0].light);
        if scene.lights.is_infinite(z[0].light) {
            r.env_paths[s.min(2)] += 1;
            if d.delta_light() {
                r.weight_failures.push(format!(
                    "environment path flagged as a delta-light path (n = {n})"
                ));
            }
        }
        if delta_light {
            r.delta_light_paths += 1;
            if !d.delta_light() || d[0].rev != 0.0 || s == 0 {
                r.weight_failures.push(format!(
                    "delta-light path (n = {n}, s = {s}): flag {}, p<-(z_0) = {}",
                    d.delta_light(),
                    d[0].rev
                ));
            }
        } else if d.delta_light() {
            r.weight_failures.push(format!(
                "area-light path flagged as a delta-light path (n = {n})"
            ));
        }
        let (f2, r2) = densities_from_scratch(scene, z, self.lens_factor, self.disc_factor);
        for k in 0..n {
            for (a, b) in [(d[k].fwd, f2[k]), (d[k].rev, r2[k])] {
                let rel = (a - b).abs() / a.abs().max(b.abs()).max(1e-30);
                r.worst_density = r.worst_density.max(rel);
                if rel > 1e-3 {
                    if r.density_mismatches < 3 {
                        let kinds: Vec<_> = z.iter().map(|v| format!("{:?}", v.kind)).collect();
                        eprintln!("mismatch n={n} s={s} k={k}: incremental {a:e} scratch {b:e}; {d:?} vs fwd {f2:?}, rev {r2:?}; {kinds:?}");
                    }
                    r.density_mismatches += 1;
                }
            }
        }
        let mut p = vec![0.0; n + 1];
        let mut ok = vec![false; n + 1];
        strategy_densities(d, &mut p);
        can_produce(&p, d, !scene.camera.is_pinhole(), &mut ok);
        if !ok[s] {
            r.weight_failures.push(format!(
                "strategy {s} produced a path it cannot produce (n = {n})"
            ));
        }
        for &rule in RULES {
            let w: Vec<f64> = (0..=n).map(|m| weight(rule, m, &p, &ok)).collect();
            let sum: f64 = w.iter().sum();
            if (sum - 1.0).abs() > 1e-6 {
                r.weight_failures.push(format!(
                    "{rule:?}: weights sum to {sum} (n = {n}, p = {p:?})"
                ));
            }
            if delta_light && w[0] != 0.0 {
                r.weight_failures.push(format!(
                    "{rule:?}: s = 0 has weight {} on a delta-light path",
                    w[0]
                ));
            }
            for m in 0..=n {
                if !ok[m] && w[m] != 0.0 {
                    r.weight_failures.push(format!(
                        "{rule:?}: strategy {m} cannot produce the path but has weight {}",
                        w[m]
                    ));
                }
            }
        }
        if let Some(rule) = self.rule {
            let want = weight(rule, s, &p, &ok);
            let rel = (w_used - want).abs() / want.abs().max(1e-300);
            r.rule_weights += 1;
            r.worst_rule = r.worst_rule.max(if want == w_used { 0.0 } else { rel });
            if !(rel <= 1e-9) && want != w_used {
                r.rule_mismatches.push(format!(
                    "{rule:?} {st}: renderer {w_used:e}, product form {want:e} ({d:?})"
                ));
            }
        }
    }
}

fn audit_scene(seed: u64, lens: f32, lens_factor: f64, est: &str, defect: Defect) -> Report {
    audit_in(
        random_scene(seed, lens, false),
        seed,
        lens_factor,
        est,
        defect,
    )
}

/// Asserts that an audit found no density mismatch, no weight failure
/// and no rule mismatch (the first five of each in the message).
fn assert_clean(r: &Report, est: &str, seed: u64, lens: f32) {
    assert_eq!(
        r.density_mismatches, 0,
        "{est} seed {seed} lens {lens}: worst {}",
        r.worst_density
    );
    let f = &r.weight_failures;
    assert!(
        f.is_empty(),
        "{est} seed {seed} lens {lens}: {}",
        f[..f.len().min(5)].join("\n")
    );
    let m = &r.rule_mismatches;
    assert!(m.is_empty(), "{est}: {}", m[..m.len().min(5)].join("\n"));
}

fn audit_in(scene: Scene, seed: u64, lens_factor: f64, est: &str, defect: Defect) -> Report {
    audit_full(scene, seed, lens_factor, 1.0, est, defect)
}

fn audit_full(
    scene: Scene,
    seed: u64,
    lens_factor: f64,
    disc_factor: f64,
    est: &str,
    defect: Defect,
) -> Report {
    let est = Estimator::parse(est).unwrap();
    let mut plan = Plan::new(&scene, &est, 7, true);
    plan.audit = true;
    plan.defect = defect;
    let mut sink = Audit {
        scene: &scene,
        rule: plan.rule,
        lens_factor,
        disc_factor,
        r: Report::default(),
    };
    let mut scratch = Scratch::default();
    for pass in 0..4u64 {
        for py in 0..12 {
            for px in 0..12 {
                let mut sampler = Sampler::new(&[seed, pass, (py * 12 + px) as u64]);
                sample_pixel(&plan, &mut sampler, px, py, &mut scratch, &mut sink);
            }
        }
    }
    sink.r
}

#[test]
fn incremental_densities_match_and_weights_sum_to_one() {
    for seed in 0..6u64 {
        for lens in [0.0f32, 0.25] {
            let r = audit_scene(seed, lens, 1.0, "balance", Defect::None);
            println!("seed {seed} lens {lens}: {} paths (by length {:?}, {} through delta vertices, {} light walks into the lens), worst relative density error {:.2e}", r.paths, r.lengths, r.delta_paths, r.lens_paths, r.worst_density);
            assert!(r.paths > 500, "too few paths audited: {}", r.paths);
            assert!(r.lengths[2] > 0, "no path of 2 vertices audited");
            assert_eq!(
                r.lens_paths > 0,
                lens > 0.0,
                "lens hits only with a finite lens"
            );
            assert_eq!(
                r.density_mismatches, 0,
                "seed {seed} lens {lens}: {} density mismatches (worst {})",
                r.density_mismatches, r.worst_density
            );
            let fails = &r.weight_failures;
            assert!(
                fails.is_empty(),
                "seed {seed} lens {lens}: {}",
                fails[..fails.len().min(5)].join("\n")
            );
        }
    }
}

#[test]
fn negative_control_wrong_lens_density_is_caught() {
    let r = audit_scene(3, 0.25, 2.0, "balance", Defect::None);
    assert!(
        r.density_mismatches > 0,
        "a doubled lens density went unnoticed"
    );
}

/// The recursive balance and power weights (and the generic rules, which
/// use the product form themselves) equal `mis::weight` on every path.
#[test]
fn renderer_weights_equal_product_form() {
    for est in [
        "balance",
        "power",
        "power:3.5",
        "uniform",
        "max",
        "cutoff:0.1",
    ] {
        let mut total = Report::default();
        for seed in 0..6u64 {
            for lens in [0.0f32, 0.25] {
                let r = audit_scene(seed, lens, 1.0, est, Defect::None);
                total.rule_weights += r.rule_weights;
                total.delta_paths += r.delta_paths;
                total.lens_paths += r.lens_paths;
                total.worst_rule = total.worst_rule.max(r.worst_rule);
                total.rule_mismatches.extend(r.rule_mismatches);
            }
        }
        println!(
            "{est}: {} weights ({} paths through delta vertices, {} light walks into the lens), worst relative difference {:.2e}",
            total.rule_weights, total.delta_paths, total.lens_paths, total.worst_rule
        );
        assert!(total.rule_weights > 10_000 && total.delta_paths > 0 && total.lens_paths > 0);
        let m = &total.rule_mismatches;
        assert!(
            m.is_empty(),
            "{est}: {} mismatches:\n{}",
            m.len(),
            m[..m.len().min(5)].join("\n")
        );
    }
}

/// Negative control: a recursive weight that keeps the walk's stale
/// p←(x_{i−1}) instead of the connection's is caught.
#[test]
fn negative_control_stale_reverse_density_is_caught() {
    let mut mismatches = 0;
    for seed in 0..2u64 {
        let r = audit_scene(seed, 0.25, 1.0, "balance", Defect::StaleReverseDensity);
        mismatches += r.rule_mismatches.len();
    }
    assert!(
        mismatches > 100,
        "a stale reverse density went unnoticed: {mismatches}"
    );
}

/// Point and spot lights beside the two area lights: incremental densities
/// equal the from-scratch ones, the weights of every rule sum to 1 over
/// the strategies able to produce each path (C_{−1,j} excluded for the
/// paths from a delta light), and the renderer's weights (recursive
/// balance and power, uniform's ratio form) equal the product form.
#[test]
fn delta_lights_keep_densities_and_weights_exact() {
    for est in ["balance", "power", "uniform"] {
        let (mut paths, mut delta_paths, mut weights) = (0, 0, 0);
        for seed in 0..3u64 {
            for lens in [0.0f32, 0.25] {
                let r = audit_in(random_scene(seed, lens, true), seed, 1.0, est, Defect::None);
                (paths, delta_paths, weights) = (
                    paths + r.paths,
                    delta_paths + r.delta_light_paths,
                    weights + r.rule_weights,
                );
                assert_clean(&r, est, seed, lens);
            }
        }
        println!("{est}: {paths} paths, {delta_paths} from point/spot lights, {weights} renderer weights");
        assert!(
            delta_paths > 300 && delta_paths < paths,
            "{delta_paths} of {paths}"
        );
    }
}

/// A constant environment light over open random boxes (with the area
/// lights, and with the point and spot lights for odd seeds: the
/// environment's index comes after them): the incremental densities of
/// every path from it (its vertex at infinity reached by an escaped eye
/// walk, by NEE, or starting a light walk) equal the from-scratch ones,
/// the weights of every rule sum to 1, and the renderer's weights
/// (recursive balance and power, uniform's ratio form) equal the product
/// form within 1e-9.
#[test]
fn environment_light_keeps_densities_and_weights_exact() {
    for est in ["balance", "power", "uniform"] {
        let (mut paths, mut env, mut weights) = (0, [0usize; 3], 0);
        let mut worst: f64 = 0.0;
        for seed in 0..4u64 {
            for lens in [0.0f32, 0.25] {
                let scene = random_scene_with(seed, lens, seed % 2 == 1, true);
                assert!(scene.lights.env.is_some());
                let r = audit_in(scene, seed, 1.0, est, Defect::None);
                paths += r.paths;
                weights += r.rule_weights;
                worst = worst.max(r.worst_rule);
                for k in 0..3 {
                    env[k] += r.env_paths[k];
                }
                assert_clean(&r, est, seed, lens);
            }
        }
        println!(
            "{est}: {paths} paths, from the environment {env:?} (s = 0, 1, >= 2), {weights} renderer weights, worst relative difference {worst:.2e}"
        );
        assert!(env.iter().all(|&k| k > 100), "{env:?} of {paths}");
    }
}

/// Negative control: a disc density 1/(2πr²) instead of 1/(πr²) for the
/// first hit from the environment, in the from-scratch densities, is caught.
#[test]
fn negative_control_wrong_environment_disc_density_is_caught() {
    let r = audit_full(
        random_scene_with(0, 0.25, false, true),
        0,
        1.0,
        0.5,
        "balance",
        Defect::None,
    );
    assert!(
        r.density_mismatches > 100,
        "a halved disc density went unnoticed: {}",
        r.density_mismatches
    );
}

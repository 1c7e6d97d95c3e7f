//! Path classes (README "Path classes", `src/lpe`, issue 20):
//! - the automaton against the `regex` crate on 10 000 random (expression
//!   list, vertex string) cases, first match wins;
//! - the partition: Σ over classes = the unsplit image, for every
//!   estimator (and with the pyramid on), on the built-in scenes at random
//!   sizes and seeds, to the last rounding; bit-identical at 1 and 2
//!   threads;
//! - the furnace: everything in `L E` and `L D+ E`, every other class
//!   exactly zero, the two class means at their closed forms;
//! - mirror-caustic: `L S+ D E` is zero wherever the eye sees the mirror,
//!   nonzero elsewhere, and pt's variance there is far above lt-nee's;
//!   negative control: a specular vertex counted as diffuse
//!   (`Defect::ClassSpecularAsDiffuse`) is caught by that test.
//!
//! Fixed seeds throughout; the only statistical assertion (the furnace's
//! class means) allows 6 standard errors (α ≈ 2e-9 two-sided per quantity).

use std::sync::Arc;

use mislab::geometry::Ray;
use mislab::image::Image;
use mislab::lpe::PathClasses;
use mislab::material::VertexClass;
use mislab::math::Vec3;
use mislab::scene::builtin::{builtin, furnace_with};
use mislab::transport::bdpt::Defect;
use mislab::transport::{render, Estimator, RenderOutput, RenderSettings};

/// A small deterministic generator (64-bit LCG, high bits).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

const LETTERS: [char; 5] = ['L', 'D', 'G', 'S', 'E'];

/// A random well-formed expression, with random spaces.
fn random_expression(r: &mut Lcg, depth: u32) -> String {
    let sp = |r: &mut Lcg| if r.below(3) == 0 { " " } else { "" };
    let k = if depth == 0 { r.below(2) } else { r.below(6) };
    match k {
        0 => LETTERS[r.below(5) as usize].to_string(),
        1 => ".".into(),
        2 | 3 => format!(
            "{}{}{}",
            random_expression(r, depth - 1),
            sp(r),
            random_expression(r, depth - 1)
        ),
        4 => format!(
            "({}{}|{}{})",
            random_expression(r, depth - 1),
            sp(r),
            sp(r),
            random_expression(r, depth - 1)
        ),
        _ => format!(
            "({}){}",
            random_expression(r, depth - 1),
            ['*', '+', '?'][r.below(3) as usize]
        ),
    }
}

/// The same expression in the `regex` crate's syntax, anchored.
fn to_regex(e: &str) -> regex::Regex {
    let body: String = e
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| {
            if c == '.' {
                "[LDGSE]".to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    regex::Regex::new(&format!("^(?:{body})$")).unwrap()
}

#[test]
fn automaton_agrees_with_the_regex_crate_on_10000_cases() {
    let mut r = Lcg(20);
    let mut cases = 0;
    let mut per_class = [0usize; 5];
    for _ in 0..100 {
        let exprs: Vec<String> = (0..1 + r.below(4))
            .map(|_| random_expression(&mut r, 3))
            .collect();
        let classes = PathClasses::compile(&exprs).unwrap();
        let regexes: Vec<regex::Regex> = exprs.iter().map(|e| to_regex(e)).collect();
        for _ in 0..100 {
            let len = r.below(11) as usize;
            let mut s: String = (0..len).map(|_| LETTERS[r.below(5) as usize]).collect();
            if r.below(2) == 0 {
                // half of them path-shaped: L … E
                s = format!("L{}E", s.replace(['L', 'E'], "D"));
            }
            let expected = regexes
                .iter()
                .position(|re| re.is_match(&s))
                .unwrap_or(exprs.len());
            let got = classes.classify_str(&s).unwrap();
            assert_eq!(got, expected, "{exprs:?} on '{s}'");
            per_class[got.min(4)] += 1;
            cases += 1;
        }
    }
    assert_eq!(cases, 10_000);
    // the cases exercise first matches and "other" alike
    assert!(per_class[0] > 1000 && per_class.iter().skip(1).sum::<usize>() > 1000);
}

fn classes(exprs: &[&str]) -> Arc<PathClasses> {
    Arc::new(
        PathClasses::compile(&exprs.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap(),
    )
}

fn render_classes(
    scene: &mislab::scene::Scene,
    est: &str,
    spp: u32,
    nmax: u32,
    seed: u64,
    c: &Arc<PathClasses>,
) -> RenderOutput {
    let st = RenderSettings {
        classes: Some(c.clone()),
        ..RenderSettings::new(spp, nmax, seed)
    };
    render(scene, &Estimator::parse(est).unwrap(), &st, &|_| {})
}

/// max over pixels and channels of |Σ_k class_k − image| / (ulp-scale of
/// the pixel): in units of 2^−24 · max(Σ_k class_k, image).
fn partition_error(out: &RenderOutput) -> f64 {
    let mut worst: f64 = 0.0;
    for (p, px) in out.image.data.iter().enumerate() {
        for c in 0..3 {
            let sum: f64 = out.classes.iter().map(|img| img.data[p][c] as f64).sum();
            let scale = sum.max(px[c] as f64) * 2f64.powi(-24);
            let d = (sum - px[c] as f64).abs();
            if d > 0.0 {
                worst = worst.max(d / scale.max(f64::MIN_POSITIVE));
            }
        }
    }
    worst
}

const POOL: [&str; 8] = [
    "L D E",
    "L D+ E",
    "L S+ D E",
    "L (D|G)* E",
    "L .* S .* E",
    "L E",
    "L G+ E",
    "L . . . E",
];

#[test]
fn classes_partition_every_estimator_to_the_last_rounding() {
    let mut r = Lcg(7);
    let ests = [
        "pt", "nee", "lt", "lt-nee", "balance", "power", "uniform", "max", "C[1,1]",
    ];
    let scenes = ["cornell", "veach-mis", "mirror-caustic", "furnace"];
    for (k, name) in scenes.iter().enumerate() {
        let mut scene = if *name == "furnace" {
            furnace_with(0.6, 1.0, 0.2).unwrap()
        } else {
            builtin(name).unwrap()
        };
        let (w, h) = (8 + r.below(9) as u32, 6 + r.below(9) as u32);
        scene.camera = scene.camera.with_resolution(w, h);
        let mut pool: Vec<&str> = POOL.to_vec();
        let n = 2 + r.below(4) as usize;
        let mut chosen = Vec::new();
        for _ in 0..n {
            chosen.push(pool.remove(r.below(pool.len() as u64) as usize));
        }
        let c = classes(&chosen);
        for est in ests {
            let out = render_classes(&scene, est, 2, 6, 100 + k as u64, &c);
            assert_eq!(out.classes.len(), c.count());
            let e = partition_error(&out);
            // K + 1 roundings of f64 sums to f32, and the regrouping
            assert!(
                e <= 2.0 * (c.count() + 1) as f64,
                "{name} {est} {chosen:?}: {e} ulp"
            );
        }
        // with the pyramid on (the film's splats then travel with it)
        let st = RenderSettings {
            classes: Some(c.clone()),
            pyramid: true,
            ..RenderSettings::new(2, 6, 9)
        };
        let out = render(&scene, &Estimator::parse("balance").unwrap(), &st, &|_| {});
        assert!(
            partition_error(&out) <= 2.0 * (c.count() + 1) as f64,
            "{name} pyramid"
        );
        // the unsplit image does not change when classes are on
        let plain = render(
            &scene,
            &Estimator::parse("balance").unwrap(),
            &RenderSettings {
                pyramid: true,
                ..RenderSettings::new(2, 6, 9)
            },
            &|_| {},
        );
        assert_eq!(plain.image, out.image, "{name}: classes changed the image");
    }
    // bit-identical class images at 1 and 2 threads
    let mut scene = builtin("mirror-caustic").unwrap();
    scene.camera = scene.camera.with_resolution(16, 12);
    let c = classes(&["L S+ D E", "L D+ E"]);
    let at = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render_classes(&scene, "balance", 3, 7, 5, &c).classes)
    };
    assert_eq!(at(1), at(2));
}

fn mean(img: &Image) -> f64 {
    img.data
        .iter()
        .map(|p| p.iter().map(|&x| x as f64).sum::<f64>())
        .sum::<f64>()
        / (3 * img.data.len()) as f64
}

#[test]
fn furnace_everything_is_l_d_plus_e_or_the_light_seen_directly() {
    const A: f32 = 0.5;
    const NMAX: u32 = 5;
    let mut scene = furnace_with(A, 1.0, 0.0).unwrap();
    scene.camera = scene.camera.with_resolution(12, 12);
    let c = classes(&["L E", "L D+ E", "L .* S .* E", "L .* G .* E"]);
    for (k, est) in ["pt", "nee", "lt-nee", "balance"].iter().enumerate() {
        let runs: Vec<RenderOutput> = (0..4)
            .map(|r| render_classes(&scene, est, 16, NMAX, 40 + 10 * k as u64 + r, &c))
            .collect();
        for out in &runs {
            for zero in 2..c.count() {
                assert!(
                    out.classes[zero].data.iter().all(|p| *p == [0.0; 3]),
                    "{est}: class '{}' is not exactly zero",
                    c.name(zero)
                );
            }
        }
        // closed forms: L E is Le = 1, L D+ E is Σ_{n=3}^{N} a^(n−2)
        let expect = [1.0, (3..=NMAX).map(|n| (A as f64).powi(n as i32 - 2)).sum()];
        for (class, want) in expect.iter().enumerate() {
            let m: Vec<f64> = runs.iter().map(|o| mean(&o.classes[class])).collect();
            let avg = m.iter().sum::<f64>() / m.len() as f64;
            let sd =
                (m.iter().map(|x| (x - avg).powi(2)).sum::<f64>() / (m.len() - 1) as f64).sqrt();
            let se = sd / (m.len() as f64).sqrt();
            assert!(
                (avg - want).abs() <= 6.0 * se + 1e-6 * want,
                "{est} class {}: {avg} against {want} (s.e. {se})",
                c.name(class)
            );
        }
    }
}

/// What the mirror-caustic test measures: pixels that see the mirror with
/// a nonzero `L S+ D E`, pixels with a nonzero `L S+ D E`, and pt's mean
/// one-run variance of the class over lt-nee's.
struct CausticFindings {
    nonzero_on_mirror: usize,
    mirror_pixels: usize,
    nonzero: usize,
    pixels: usize,
    variance_ratio: f64,
}

/// Whether every one of five points of pixel (x, y) sees a specular surface.
fn sees_specular(scene: &mislab::scene::Scene, x: u32, y: u32) -> bool {
    let cam = &scene.camera;
    let y0 = cam.sample_lens(mislab::math::Vec2::new(0.5, 0.5));
    [
        (0.5, 0.5),
        (0.02, 0.02),
        (0.98, 0.02),
        (0.02, 0.98),
        (0.98, 0.98),
    ]
    .iter()
    .all(|&(u, v)| {
        let dir = cam.direction_through(y0, mislab::math::Vec2::new(x as f32 + u, y as f32 + v));
        scene.intersect(&Ray::new(y0, dir)).is_some_and(|(h, _)| {
            let m = scene.prims[h.prim as usize].material as usize;
            let b = &scene.materials[m];
            !b.class_depends_on_directions() && b.class_at(Vec3::ZERO, Vec3::ZERO) == VertexClass::S
        })
    })
}

fn mirror_caustic(defect: Defect) -> CausticFindings {
    let mut scene = builtin("mirror-caustic").unwrap();
    let (w, h) = (40, 40);
    scene.camera = scene.camera.with_resolution(w, h);
    let c = classes(&["L S+ D E"]);
    let runs = |est: &str| -> Vec<Image> {
        (0..4)
            .map(|r| {
                let st = RenderSettings {
                    classes: Some(c.clone()),
                    defect,
                    ..RenderSettings::new(8, 8, 70 + r)
                };
                render(&scene, &Estimator::parse(est).unwrap(), &st, &|_| {})
                    .classes
                    .swap_remove(0)
            })
            .collect()
    };
    let (pt, lt) = (runs("pt"), runs("lt-nee"));
    let variance = |imgs: &[Image]| -> f64 {
        let n = imgs.len() as f64;
        let mut total = 0.0;
        for p in 0..imgs[0].data.len() {
            for ch in 0..3 {
                let xs: Vec<f64> = imgs.iter().map(|i| i.data[p][ch] as f64).collect();
                let m = xs.iter().sum::<f64>() / n;
                total += xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
            }
        }
        total / (3 * imgs[0].data.len()) as f64
    };
    let mut f = CausticFindings {
        nonzero_on_mirror: 0,
        mirror_pixels: 0,
        nonzero: 0,
        pixels: (w * h) as usize,
        variance_ratio: variance(&pt) / variance(&lt),
    };
    for y in 0..h {
        for x in 0..w {
            let p = (y * w + x) as usize;
            let lit = pt.iter().chain(&lt).any(|i| i.data[p] != [0.0; 3]);
            f.nonzero += lit as usize;
            if sees_specular(&scene, x, y) {
                f.mirror_pixels += 1;
                f.nonzero_on_mirror += lit as usize;
            }
        }
    }
    f
}

/// The test's verdict: None when it passes, else why it fails.
fn caustic_verdict(f: &CausticFindings) -> Option<String> {
    if f.mirror_pixels < 10 {
        return Some(format!("only {} pixels see the mirror", f.mirror_pixels));
    }
    if f.nonzero_on_mirror > 0 {
        return Some(format!(
            "{} pixels on the mirror have caustic light",
            f.nonzero_on_mirror
        ));
    }
    if f.nonzero * 20 < f.pixels {
        return Some(format!(
            "caustic light in only {} of {} pixels",
            f.nonzero, f.pixels
        ));
    }
    if !(f.variance_ratio > 10.0) {
        return Some(format!(
            "pt/lt-nee variance ratio only {}",
            f.variance_ratio
        ));
    }
    None
}

#[test]
fn mirror_caustic_class_lies_off_the_mirror_and_pt_is_noisier_there() {
    let f = mirror_caustic(Defect::None);
    eprintln!(
        "mirror-caustic L S+ D E: {} of {} pixels nonzero, {} see the mirror (nonzero there: {}), pt/lt-nee one-run variance {:.1}",
        f.nonzero, f.pixels, f.mirror_pixels, f.nonzero_on_mirror, f.variance_ratio
    );
    assert_eq!(caustic_verdict(&f), None);
}

#[test]
fn specular_counted_as_diffuse_is_caught_by_the_mirror_caustic_test() {
    let f = mirror_caustic(Defect::ClassSpecularAsDiffuse);
    let v = caustic_verdict(&f);
    eprintln!("with S counted as D: {v:?}");
    assert!(v.is_some());
}

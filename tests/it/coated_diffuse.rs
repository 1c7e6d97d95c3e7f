//! Coated diffuse (pbrt-v4 `coateddiffuse`'s analytic two-lobe stand-in,
//! `material::coated_diffuse`): white-furnace energy bound, the base
//! lobe's closed-form albedo, and the loader (defaults, the approximation
//! warning with file:line, `coatedconductor` still refused). Its χ² test,
//! pdf/eval consistency, albedo-vs-MC and reciprocity tests are in
//! `materials` (it is one of `glossy_materials`).
//!
//! Energy: the directional albedo by the material's own sampler, 200 000
//! samples per direction (fixed seeds), must satisfy mean − 4.5 σ ≤ 1 at
//! every tested (α, θo) with reflectance 1 (two-sided p ≈ 7e-6 each);
//! negative control: the same coat over a plain Lambertian base of 1 (no
//! coupling) must exceed 1 by more than 4.5 σ at normal incidence.

use mislab::material::coated_diffuse::{coated_diffuse, r0, CoatedBase, COAT_MIN_ALPHA};
use mislab::material::{Bsdf, Conductor, Diffuse, Microfacet, MicrofacetKind, Mode, Sum};
use mislab::math::{Rgb, Vec3};
use mislab::rng::Sampler;
use mislab::scene::pbrt::lexer::{tokenize, Loc};
use mislab::scene::pbrt::load;
use mislab::scene::pbrt::materials::{describe, MatDesc};
use mislab::scene::pbrt::parser::parse;

use crate::common::wo_at;

/// Mean and standard error of f |cos θi| / pdf by the material's sampler
/// (zero for lost samples), first channel.
fn albedo_mc(m: &dyn Bsdf, wo: Vec3, n: usize, seed: u64) -> (f64, f64) {
    let mut r = Sampler::new(&[seed]);
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let x = match m.sample(wo, r.next_f32(), r.next_2d(), Mode::Radiance) {
            Some(q) => (q.f.x * q.wi.z.abs() / q.pdf) as f64,
            None => 0.0,
        };
        s += x;
        s2 += x * x;
    }
    let mean = s / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(0.0);
    (mean, (var / n as f64).sqrt())
}

#[test]
fn white_furnace_albedo_at_most_one() {
    let mut seed = 900;
    for alpha in [COAT_MIN_ALPHA, 0.1, 0.5, 1.0] {
        let m = coated_diffuse(Rgb::ONE, alpha, 1.5);
        for deg in [0.0f32, 45.0, 75.0, 89.0] {
            let (a, se) = albedo_mc(&m, wo_at(deg), 200_000, seed);
            seed += 1;
            println!("coated diffuse ρ=1 α={alpha} θo={deg}: albedo {a:.4} ± {se:.4}");
            assert!(a - 4.5 * se <= 1.0, "α={alpha} θo={deg}: {a} ± {se} > 1");
            assert!(a > 0.0 && a.is_finite());
        }
    }
    // Negative control: no coupling (coat + plain Lambert of 1) creates
    // energy, R₀ ≈ 0.04 at normal incidence.
    let coat = Conductor::new(
        Microfacet::new(MicrofacetKind::Ggx, 0.1),
        Rgb::splat(1.5),
        Rgb::ZERO,
    );
    let naive = Sum::new(vec![Box::new(coat), Box::new(Diffuse::new(Rgb::ONE))]);
    let (a, se) = albedo_mc(&naive, wo_at(0.0), 200_000, 950);
    println!("negative control: uncoupled coat + Lambert albedo {a:.4} ± {se:.4}");
    assert!(a - 4.5 * se > 1.0, "{a} ± {se}");
}

#[test]
fn base_albedo_is_closed_form() {
    // a(wo) = ρ (1 − R₀) (1 − (1 − cos θo/2)⁵) against MC of the base alone.
    let b = CoatedBase::new(Rgb::ONE, 1.5);
    for (k, deg) in [0.0f32, 60.0, -85.0].into_iter().enumerate() {
        let wo = wo_at(deg);
        let c = wo.z.abs() as f64;
        let exact = (1.0 - r0(1.5) as f64) * (1.0 - (1.0 - c / 2.0).powi(5));
        let (a, se) = albedo_mc(&b, wo, 100_000, 960 + k as u64);
        println!("base θo={deg}: closed form {exact:.5}, MC {a:.5} ± {se:.5}");
        assert!((a - exact).abs() <= 4.5 * se + 1e-6, "{a} vs {exact}");
        assert!((b.albedo(wo).x as f64 - exact).abs() < 1e-5);
    }
    // Negative control: the albedo without the (1 − R₀) factor is rejected.
    let wo = wo_at(0.0);
    let (a, se) = albedo_mc(&b, wo, 100_000, 970);
    assert!((a - (1.0 - 0.5f64.powi(5))).abs() > 4.5 * se);
}

#[test]
fn loader_defaults_warning_and_coatedconductor_refused() {
    let loc = Loc {
        file: "t.pbrt".into(),
        line: 7,
        col: 1,
    };
    let desc = |ty: &str, params: &str| {
        let d = parse(tokenize(&format!("Material \"{ty}\" {params}"), &"t.pbrt".into()).unwrap())
            .unwrap();
        let mut w = Vec::new();
        let r = describe(ty, &d[0].params, &loc, &mut w).unwrap();
        (r, w)
    };
    // pbrt-v4's defaults: reflectance 0.5, roughness 0 (→ the minimum α), eta 1.5.
    let (d, w) = desc("coateddiffuse", "");
    assert_eq!(
        d,
        Ok(MatDesc::CoatedDiffuse {
            reflectance: Rgb::splat(0.5),
            alpha: COAT_MIN_ALPHA,
            eta: 1.5
        })
    );
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("t.pbrt:7:1")
            && w[0].contains("approximated")
            && w[0].contains("not pbrt-v4's stochastic layered BSDF")
            && w[0].contains("none given")
            && w[0].contains("raised to 0.001"),
        "{w:?}"
    );
    let (d, w) = desc(
        "coateddiffuse",
        "\"rgb reflectance\" [ 0.2 0.3 0.4 ] \"float roughness\" 0.04 \"float eta\" 1.3 \
         \"float thickness\" 0.1 \"integer maxdepth\" 5 \"rgb albedo\" [ 0 0 0 ]",
    );
    assert_eq!(
        d,
        Ok(MatDesc::CoatedDiffuse {
            reflectance: Rgb::new(0.2, 0.3, 0.4),
            alpha: 0.2,
            eta: 1.3
        })
    );
    assert!(
        w.len() == 1
            && w[0].contains("given: thickness, albedo, maxdepth")
            && !w[0].contains("raised"),
        "{w:?}"
    );
    // Anisotropic roughness: an error.
    let d = parse(
        tokenize(
            "Material \"coateddiffuse\" \"float uroughness\" 0.1 \"float vroughness\" 0.2",
            &"t.pbrt".into(),
        )
        .unwrap(),
    )
    .unwrap();
    let e = describe("coateddiffuse", &d[0].params, &loc, &mut Vec::new()).unwrap_err();
    assert!(format!("{e}").contains("anisotropic"), "{e}");

    // In a scene: built as a two-lobe sum; the warning names file:line;
    // a used coatedconductor is an error naming the shape's and material's lines.
    let dir = std::env::temp_dir().join(format!("mislab-coated-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = "Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
                  Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n";
    let light = "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ]\n\
                 Shape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n";
    let ok = dir.join("ok.pbrt");
    std::fs::write(
        &ok,
        format!(
            "{header}Material \"coateddiffuse\" \"float roughness\" 0.1\nShape \"sphere\"\n{light}"
        ),
    )
    .unwrap();
    let s = load(&ok).unwrap();
    assert!(s.materials.iter().any(|m| m.name() == "sum"));
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("ok.pbrt:4:1") && w.contains("coateddiffuse approximated")),
        "{:?}",
        s.warnings
    );
    let bad = dir.join("bad.pbrt");
    std::fs::write(
        &bad,
        format!("{header}Material \"coatedconductor\"\nShape \"sphere\"\n{light}"),
    )
    .unwrap();
    let e = format!("{:#}", load(&bad).err().expect("coatedconductor refused"));
    assert!(
        e.contains("bad.pbrt:5:1") && e.contains("bad.pbrt:4:1") && e.contains("coatedconductor"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

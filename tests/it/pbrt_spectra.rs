//! pbrt-v4's named spectra in the loader (`src/scene/pbrt/named_spectra.rs`,
//! `spectral.rs`): conductor `eta`/`k` and dielectric `eta` by name or as
//! (λ, value) pairs, pbrt-v4's default copper conductor, the errors
//! (unknown name: file, line and the known names), and the values: the
//! normal-incidence Fresnel reflectance F0 of Au, Ag, Cu, Al from the RGB
//! η, k against a published table and against the projection of the
//! spectral F0, each with negative controls that the same check rejects.
//! Deterministic (no sampling): no seed or significance level applies.

use mislab::material::conductor::fresnel_conductor;
use mislab::math::{Rgb, Vec3};
use mislab::scene::pbrt::lexer::{tokenize, Loc};
use mislab::scene::pbrt::load;
use mislab::scene::pbrt::materials::{describe, MatDesc};
use mislab::scene::pbrt::named_spectra::{lookup, NAMED};
use mislab::scene::pbrt::parser::parse;
use mislab::scene::pbrt::spectral::{eval, luminance_mean, table_to_rgb, to_linear_srgb};

/// F0 in linear sRGB from Hoffman, "Background: Physically-Based
/// Shading", SIGGRAPH 2010 course "Physically-Based Shading Models in Film
/// and Game Production", Table 1 (from Real-Time Rendering, 3rd ed.).
const PUBLISHED_F0: [(&str, [f32; 3]); 4] = [
    ("Au", [1.00, 0.71, 0.29]),
    ("Ag", [0.95, 0.93, 0.88]),
    ("Cu", [0.95, 0.64, 0.54]),
    ("Al", [0.91, 0.92, 0.92]),
];
/// Largest |ΔF0| per channel against the published table. The table was
/// computed from other measurements than pbrt-v4's: the exact spectral F0
/// of pbrt-v4's own Au data already differs from it by 0.07 in G (see
/// `f0_of_the_rgb_eta_k_matches_the_spectral_f0`), so the tolerance covers
/// the spread between data sets; wrong tables and swapped η/k are off by
/// 0.16 or more.
const TOL_PUBLISHED: f32 = 0.10;
/// Largest |ΔF0| per channel between F0 of the projected η, k and the
/// projection of the spectral F0(λ) of the same data: the error of the
/// RGB approximation at normal incidence.
const TOL_SPECTRAL: f32 = 0.03;

fn eta_k(metal: &str) -> (Rgb, Rgb) {
    let t = |s: &str| table_to_rgb(lookup(&format!("metal-{metal}-{s}")).unwrap());
    (t("eta"), t("k"))
}

fn f0(eta: Rgb, k: Rgb) -> Rgb {
    fresnel_conductor(1.0, eta, k)
}

fn max_abs(a: Rgb, b: [f32; 3]) -> f32 {
    (a - Vec3::from(b)).abs().max_element()
}

/// The linear-sRGB projection of the spectral F0(λ) of a metal, clamped
/// to [0, 1] per channel (gold's spectral F0 is outside the sRGB gamut:
/// its R projects to 1.02; no RGB reflectance exceeds 1).
fn spectral_f0(metal: &str) -> [f32; 3] {
    let e = lookup(&format!("metal-{metal}-eta")).unwrap();
    let k = lookup(&format!("metal-{metal}-k")).unwrap();
    let f = to_linear_srgb(|l| {
        let (n, kk) = (eval(e, l) as f32, eval(k, l) as f32);
        f0(Rgb::splat(n), Rgb::splat(kk)).x as f64
    });
    f.map(|v| v.clamp(0.0, 1.0) as f32)
}

#[test]
fn f0_of_the_rgb_eta_k_matches_published_values() {
    for (metal, want) in PUBLISHED_F0 {
        let (eta, k) = eta_k(metal);
        let err = max_abs(f0(eta, k), want);
        println!(
            "{metal}: eta {eta:?} k {k:?} F0 {:?} published {want:?} max|Δ| {err:.3}",
            f0(eta, k)
        );
        assert!(
            err <= TOL_PUBLISHED,
            "{metal}: F0 {:?} vs {want:?}",
            f0(eta, k)
        );
        // negative controls: η and k swapped; the channels reversed
        let swapped = max_abs(f0(k, eta), want);
        assert!(
            swapped > TOL_PUBLISHED,
            "{metal}: swapped η/k passes ({swapped})"
        );
        let rev = |v: Rgb| Rgb::new(v.z, v.y, v.x);
        if metal == "Au" || metal == "Cu" {
            // the coloured ones: Ag and Al are nearly grey
            let reversed = max_abs(f0(rev(eta), rev(k)), want);
            assert!(
                reversed > TOL_PUBLISHED,
                "{metal}: reversed channels pass ({reversed})"
            );
        }
    }
    // negative control: another metal's table (the coloured ones)
    for (metal, other) in [("Au", "Cu"), ("Cu", "Au"), ("Ag", "Au"), ("Au", "Ag")] {
        let want = PUBLISHED_F0.iter().find(|m| m.0 == metal).unwrap().1;
        let (eta, k) = eta_k(other);
        let err = max_abs(f0(eta, k), want);
        assert!(
            err > TOL_PUBLISHED,
            "{other}'s table passes as {metal} ({err})"
        );
    }
}

#[test]
fn f0_of_the_rgb_eta_k_matches_the_spectral_f0() {
    for metal in ["Au", "Ag", "Cu", "Al", "CuZn"] {
        let (eta, k) = eta_k(metal);
        let want = spectral_f0(metal);
        let err = max_abs(f0(eta, k), want);
        println!(
            "{metal}: F0 of RGB η,k {:?}, RGB of spectral F0 {want:?}, max|Δ| {err:.4}",
            f0(eta, k)
        );
        assert!(err <= TOL_SPECTRAL, "{metal}");
    }
    // negative control: Al's table for Ag (nearly grey both; the published
    // table's tolerance cannot tell them apart, this one does)
    let (eta, k) = eta_k("Al");
    let err = max_abs(f0(eta, k), spectral_f0("Ag"));
    assert!(err > TOL_SPECTRAL, "Al passes as Ag ({err})");
}

#[test]
fn every_named_spectrum_projects_to_finite_positive_rgb() {
    for (name, t) in NAMED {
        let rgb = table_to_rgb(t);
        let y = luminance_mean(|l| eval(t, l));
        println!("{name}: linear sRGB {rgb:?}, luminance-weighted mean {y:.5}");
        // MgO and TiO2 have k ≈ 0 over the visible range: the negative
        // lobes of the sRGB weights leave up to −7e-5 (clamped to 0 by the
        // loader without a warning above −1e-3)
        assert!(
            rgb.is_finite() && rgb.min_element() >= -1e-4,
            "{name}: {rgb:?}"
        );
        if name.starts_with("glass-") {
            assert!(rgb.min_element() > 1.4 && rgb.max_element() < 2.0, "{name}");
            assert!(
                rgb.z > rgb.x,
                "{name}: normal dispersion (η higher in blue)"
            );
        }
    }
}

fn desc(ty: &str, params: &str) -> (anyhow::Result<Result<MatDesc, String>>, Vec<String>) {
    let loc = Loc {
        file: "t.pbrt".into(),
        line: 1,
        col: 1,
    };
    let d =
        parse(tokenize(&format!("Material \"{ty}\" {params}"), &"t.pbrt".into()).unwrap()).unwrap();
    let mut w = Vec::new();
    let r = describe(ty, &d[0].params, &loc, &mut w);
    (r, w)
}

fn conductor(params: &str) -> (Rgb, Rgb) {
    match desc("conductor", params).0.unwrap() {
        Ok(MatDesc::Conductor { eta, k, .. }) => (eta, k),
        other => panic!("{params}: {other:?}"),
    }
}

#[test]
fn conductor_eta_k_by_name_pairs_or_pbrt_v4_default_copper() {
    let r = "\"float roughness\" 0.01";
    let (eta, k) = conductor(&format!(
        "\"spectrum eta\" [ \"metal-Ag-eta\" ] \"spectrum k\" \"metal-Ag-k\" {r}"
    ));
    assert_eq!((eta, k), eta_k("Ag"));
    // the default: pbrt-v4's metal-Cu-eta / metal-Cu-k, each independently,
    // silently (as pbrt-v4)
    let (w0, w1) = (desc("conductor", r).1, desc("conductor", "").1);
    assert!(w0.is_empty(), "{w0:?}");
    assert_eq!(conductor(r), eta_k("Cu"));
    let (eta, k) = conductor(&format!("\"rgb k\" [ 3 2 1 ] {r}"));
    assert_eq!((eta, k), (eta_k("Cu").0, Vec3::new(3.0, 2.0, 1.0)));
    // smooth default copper: the mirror of copper's F0, with the mirror warning
    match desc("conductor", "").0.unwrap() {
        Ok(MatDesc::SmoothConductor(f)) => {
            let (e, k) = eta_k("Cu");
            assert_eq!(f, mislab::scene::pbrt::materials::conductor_f0(e, k));
        }
        other => panic!("{other:?}"),
    }
    assert!(w1.iter().any(|w| w.contains("ideal mirror")), "{w1:?}");
    // inline (λ, value) pairs: a constant table is that constant
    let (eta, k) = conductor(&format!(
        "\"spectrum eta\" [ 300 0.2 900 0.2 ] \"spectrum k\" [ 300 3 500 3 900 3 ] {r}"
    ));
    assert!(
        (eta - Rgb::splat(0.2)).abs().max_element() < 1e-6,
        "{eta:?}"
    );
    assert!((k - Rgb::splat(3.0)).abs().max_element() < 1e-5, "{k:?}");
    // malformed: decreasing wavelengths, odd count, a blackbody
    for bad in [
        "\"spectrum eta\" [ 900 0.2 300 0.2 ]",
        "\"spectrum eta\" [ 300 0.2 900 ]",
        "\"blackbody eta\" 3000",
        "\"spectrum eta\" [ -1 ]",
        "\"spectrum k\" \"stdillum-D65\"",
    ] {
        assert!(desc("conductor", bad).0.is_err(), "{bad}");
    }
}

#[test]
fn dielectric_named_glass_is_its_luminance_mean_with_one_dispersion_warning() {
    let eta = |p: &str| match desc("dielectric", p).0.unwrap() {
        Ok(MatDesc::Dielectric(e)) => e,
        other => panic!("{other:?}"),
    };
    // BK7: n = 1.5168 at 587.6 nm (the catalogue's n_d), 1.5185 at 550 nm
    let bk7 = eta("\"spectrum eta\" \"glass-BK7\"");
    assert!((1.5165..1.5200).contains(&bk7), "{bk7}");
    let f11 = eta("\"spectrum eta\" \"glass-F11\"");
    assert!(
        (1.78..1.80).contains(&f11),
        "glass-F11 is pbrt-v4's SF11: {f11}"
    );
    assert_eq!(eta("\"spectrum eta\" [ 1.4 ]"), 1.4);
    assert_eq!(eta("\"spectrum eta\" [ 400 1.4 700 1.4 ]"), 1.4);
    assert!(desc("dielectric", "\"spectrum eta\" [ 400 1.4 700 1.4 ]")
        .1
        .is_empty());

    // in a scene: two BK7 materials, one warning, naming the first one's line
    let dir = std::env::temp_dir().join(format!("mislab-spectra-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        load(&p)
    };
    let header = "Film \"rgb\" \"integer xresolution\" [ 8 ] \"integer yresolution\" [ 8 ]\n\
                  Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n";
    let light = "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ]\n\
                 Shape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n";
    let s = scene(
        "glass.pbrt",
        &format!(
            "{header}MakeNamedMaterial \"a\" \"string type\" \"dielectric\" \"spectrum eta\" \"glass-BK7\"\n\
             MakeNamedMaterial \"b\" \"string type\" \"dielectric\" \"spectrum eta\" \"glass-BK7\" \"float roughness\" 0.1\n\
             MakeNamedMaterial \"m\" \"string type\" \"conductor\" \"spectrum eta\" [ \"metal-Au-eta\" ] \"spectrum k\" [ \"metal-Au-k\" ] \"float roughness\" 0.1\n\
             NamedMaterial \"a\"\nShape \"sphere\"\nNamedMaterial \"b\"\nShape \"sphere\" \"float radius\" 0.5\n\
             NamedMaterial \"m\"\nShape \"sphere\" \"float radius\" 0.25\n{light}"
        ),
    )
    .unwrap();
    let disp: Vec<_> = s
        .warnings
        .iter()
        .filter(|w| w.contains("dispersion"))
        .collect();
    assert!(
        disp.len() == 1 && disp[0].contains("glass.pbrt:4:"),
        "{:?}",
        s.warnings
    );

    // an unknown name: file, line, the name and the known names
    let e = scene(
        "unknown.pbrt",
        &format!(
            "{header}Material \"conductor\"\n  \"spectrum eta\" \"metal-Zz-eta\"\nShape \"sphere\"\n{light}"
        ),
    )
    .map(|_| ())
    .unwrap_err();
    let e = format!("{e:#}");
    for want in [
        "unknown.pbrt:5:3",
        "metal-Zz-eta",
        "metal-Ag-eta",
        "glass-BK7",
        "glass-F11",
    ] {
        assert!(e.contains(want), "'{want}' not in: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

//! Materials and lights in the pbrt-v4 loader: diffuse, conductor (GGX
//! with pbrt-v4's roughness), dielectric and diffuse transmission, area
//! lights and orientation, point and spot lights under a transform, and
//! the materials and lights refused with the reason.

use mislab::geometry::{Ray, Shape};
use mislab::math::Vec3;
use mislab::scene::pbrt::lexer::tokenize;
use mislab::scene::pbrt::lexer::Loc;
use mislab::scene::pbrt::materials::{describe, MatDesc};
use mislab::scene::pbrt::parser::parse;

use super::{err_of, load_text, HEADER, LIGHT};

#[test]
fn materials_lights_and_orientation() {
    let text = format!(
        "{HEADER}\
         MakeNamedMaterial \"red\" \"string type\" [ \"diffuse\" ] \"rgb reflectance\" [ 0.5 0 0 ]\n\
         MakeNamedMaterial \"glass\" \"string type\" \"dielectric\" \"float eta\" 1.33\n\
         NamedMaterial \"red\"\n\
         Shape \"trianglemesh\" \"point3 P\" [ -1 -1 9  1 -1 9  1 1 9  -1 1 9 ] \"integer indices\" [ 0 1 2 0 2 3 ]\n\
           \"point2 uv\" [ 0 0 1 0 1 1 0 1 ]\n\
         AttributeBegin\n NamedMaterial \"glass\"\n Shape \"sphere\" \"float radius\" 0.1\nAttributeEnd\n\
         AttributeBegin\n Material \"diffuse\"\n\
          AreaLightSource \"diffuse\" \"rgb L\" [ 1 1 1 ] \"float scale\" 4 \"bool twosided\" true\n\
          Shape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n\
         AttributeBegin\n ReverseOrientation\n AreaLightSource \"diffuse\" \"rgb L\" [ 2 2 2 ]\n\
          Shape \"trianglemesh\" \"point3 P\" [ 0 0 6  1 0 6  0 1 6 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n\
         AttributeBegin\n AreaLightSource \"diffuse\" \"rgb L\" [ 3 3 3 ]\n ReverseOrientation\n\
          Shape \"trianglemesh\" \"point3 P\" [ 0 0 7  1 0 7  0 1 7 ] \"integer indices\" [ 0 1 2 ]\n\
           \"normal N\" [ 0 0 1  0 0 1  0 0 1 ]\nAttributeEnd\n"
    );
    let s = load_text("materials", &text).unwrap();
    assert_eq!(&s.material_names[..2], &["red", "glass"]);
    assert!(
        s.material_names[2].starts_with("diffuse@"),
        "{:?}",
        s.material_names
    );
    assert_eq!(s.materials[0].name(), "diffuse");
    assert!(s.materials[1].is_delta() && s.materials[1].name() == "dielectric");
    let l = &s.lights.lights;
    assert_eq!(l.len(), 3);
    assert!(
        l[0].two_sided && l[0].radiance == Vec3::splat(4.0),
        "scale × L, twosided"
    );
    // Winding (0,0,z) (1,0,z) (0,1,z) faces +z; ReverseOrientation flips
    // it (no normals), and flips the given normals too (normals +z → −z).
    let ng = |k: usize| -> Vec3 {
        let prim = l[k].prim as usize;
        let Shape::Triangle { p, .. } = &s.shapes[prim] else {
            panic!()
        };
        let ray = Ray::new((p[0] + p[1] + p[2]) / 3.0 - Vec3::Z, Vec3::Z);
        s.shapes[prim]
            .surface_point(&ray, &s.shapes[prim].intersect(&ray).expect("hit"))
            .ng
    };
    assert!(ng(1).z < -0.99, "reversed winding: {:?}", ng(1));
    assert!(ng(2).z < -0.99, "reversed normals: {:?}", ng(2));
    assert!(s.lights.radiance(1, ng(1), -Vec3::Z).max_element() > 0.0);
    assert!(
        s.lights.radiance(1, ng(1), Vec3::Z).max_element() == 0.0,
        "one-sided"
    );
    // The uv parameter is read (texture coordinates), not reported.
    assert!(
        !s.warnings.iter().any(|w| w.contains("point2 uv")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn conductor_maps_to_ggx_with_pbrt_v4_roughness() {
    let loc = Loc {
        file: "t.pbrt".into(),
        line: 1,
        col: 1,
    };
    let desc = |params: &str| -> anyhow::Result<Result<MatDesc, String>> {
        let d = parse(tokenize(
            &format!("Material \"conductor\" {params}"),
            &"t.pbrt".into(),
        )?)?;
        let mut w = Vec::new();
        describe("conductor", &d[0].params, &loc, &mut w)
    };
    let metal = "\"rgb eta\" [ 0.2 0.9 1.1 ] \"rgb k\" [ 3.9 2.4 2.1 ]";
    let alpha = |r: Result<MatDesc, String>| match r {
        Ok(MatDesc::Conductor { alpha, .. }) => alpha,
        other => panic!("{other:?}"),
    };
    let a = alpha(desc(&format!("{metal} \"float roughness\" 0.04")).unwrap());
    assert!(
        (a - 0.2).abs() < 1e-6,
        "remaproughness true (default): alpha = sqrt(roughness), got {a}"
    );
    let a = alpha(desc(&format!("{metal} \"float uroughness\" 0.05 \"float vroughness\" 0.05 \"bool remaproughness\" false")).unwrap());
    assert!((a - 0.05).abs() < 1e-7);
    assert!(
        matches!(desc(metal).unwrap(), Ok(MatDesc::SmoothConductor(_))),
        "zero roughness → mirror"
    );
    let e = desc(&format!(
        "{metal} \"float uroughness\" 0.1 \"float vroughness\" 0.2"
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("anisotropic"), "{e}");
    assert!(
        matches!(
            desc("\"float roughness\" 0.1").unwrap(),
            Ok(MatDesc::Conductor { .. })
        ),
        "no eta/k: pbrt-v4's default copper (tests/it/pbrt_spectra.rs)"
    );
}

/// The pbrt-v4 materials and refusals in the loader: rough dielectric (α as
/// for the conductor; below 1e-3 the smooth one), diffuse transmission
/// (pbrt's defaults and `scale`), and the refused ones: `coatedconductor`
/// (only when used; the error names the shape's and the material's line
/// and why), texture-valued parameters, and goniometric / projection /
/// infinite / distant lights (file:line:column and the reason).
#[test]
fn materials_and_refusals_for_pbrt_v4_scenes() {
    let loc = Loc {
        file: "t.pbrt".into(),
        line: 1,
        col: 1,
    };
    let desc = |ty: &str, params: &str| -> Result<MatDesc, String> {
        let d = parse(tokenize(&format!("Material \"{ty}\" {params}"), &"t.pbrt".into()).unwrap())
            .unwrap();
        let mut w = Vec::new();
        describe(ty, &d[0].params, &loc, &mut w).unwrap()
    };
    assert_eq!(
        desc("dielectric", "\"float roughness\" 0.01 \"float eta\" 1.33"),
        Ok(MatDesc::RoughDielectric {
            alpha: 0.1,
            eta: 1.33
        })
    );
    assert_eq!(
        desc(
            "dielectric",
            "\"float roughness\" 0.3 \"bool remaproughness\" false"
        ),
        Ok(MatDesc::RoughDielectric {
            alpha: 0.3,
            eta: 1.5
        })
    );
    assert_eq!(
        desc("dielectric", "\"float roughness\" 1e-7"),
        Ok(MatDesc::Dielectric(1.5)),
        "α = √1e-7 < 1e-3 is smooth"
    );
    assert_eq!(
        desc("diffusetransmission", ""),
        Ok(MatDesc::DiffuseTransmission {
            reflectance: Vec3::splat(0.25),
            transmittance: Vec3::splat(0.25)
        })
    );
    assert_eq!(
        desc(
            "diffusetransmission",
            "\"rgb reflectance\" [ 0.2 0.4 0.6 ] \"rgb transmittance\" [ 0.5 0.25 0.1 ] \"float scale\" 0.5"
        ),
        Ok(MatDesc::DiffuseTransmission {
            reflectance: Vec3::new(0.1, 0.2, 0.3),
            transmittance: Vec3::new(0.25, 0.125, 0.05)
        })
    );
    let e = desc("coatedconductor", "\"float interface.roughness\" 0.1").unwrap_err();
    assert!(e.contains("closed-form pdf"), "{e}");

    // In a scene: the materials are built with their names.
    let s = load_text(
        "v4mat-ok",
        &format!(
            "{HEADER}Material \"dielectric\" \"float roughness\" 0.04\nShape \"sphere\"\n\
             Material \"diffusetransmission\"\nShape \"sphere\" \"float radius\" 0.5\n\
             MakeNamedMaterial \"unused\" \"string type\" \"coatedconductor\"\n{LIGHT}"
        ),
    )
    .unwrap();
    for name in ["roughdielectric", "diffusetransmission"] {
        assert!(
            s.materials.iter().any(|m| m.name() == name),
            "{name} not built"
        );
    }
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains(":8:") && w.contains("unused material \"unused\"")),
        "{:?}",
        s.warnings
    );
    // Used: an error naming the shape's line, the material's line, the reason.
    let e = err_of(
        "v4mat-coated",
        &format!("{HEADER}Material \"coatedconductor\"\nShape \"sphere\"\n"),
    );
    assert!(
        e.contains("scene.pbrt:5:1")
            && e.contains("scene.pbrt:4:1")
            && e.contains("exact densities"),
        "{e}"
    );
    // A texture whose file is missing: the shape's line, the texture's line.
    let e = err_of(
        "v4mat-texture",
        &format!("{HEADER}Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"x.png\"\nMaterial \"diffuse\" \"texture reflectance\" \"t\"\nShape \"sphere\"\n"),
    );
    assert!(
        e.contains("scene.pbrt:6:1") && e.contains("scene.pbrt:4:1") && e.contains("x.png"),
        "{e}"
    );
    for (kind, why) in [
        ("goniometric", "delta-position light with an image"),
        ("projection", "delta-position light with an image"),
        ("distant", "delta-direction"),
    ] {
        let e = err_of(
            &format!("v4mat-{kind}"),
            &format!("{HEADER}  LightSource \"{kind}\" \"rgb L\" [ 1 1 1 ]\n"),
        );
        assert!(
            e.contains("scene.pbrt:4:3") && e.contains(why),
            "{kind}: {e}"
        );
    }
}

/// `LightSource "point"` and `"spot"`: pbrt-v4's parameters and defaults,
/// placed by the CTM (`from` as a point, `to − from` as a direction),
/// `scale` and `power` (Φ = 4π·I for a point, the spot's falloff integral
/// for a spot), no other emitter needed; area lights keep their indices
/// before them.
#[test]
fn point_and_spot_lights_under_a_transform() {
    let s = load_text(
        "deltalights",
        &format!(
            "{HEADER}Shape \"sphere\" \"float radius\" 20\n\
             AttributeBegin\n Translate 1 2 3\n Rotate 90 0 0 1\n\
             LightSource \"point\" \"rgb I\" [ 1 2 3 ] \"float scale\" 2 \"point3 from\" [ 1 0 0 ]\n\
             LightSource \"spot\" \"point3 from\" [ 0 0 0 ] \"point3 to\" [ 1 0 0 ] \"float coneangle\" 40 \"float conedeltaangle\" 10 \"float power\" 100\n\
             AttributeEnd\n\
             LightSource \"spot\"\n{LIGHT}"
        ),
    )
    .unwrap();
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-5;
    assert_eq!((s.lights.lights.len(), s.lights.points.len()), (1, 3));
    let p = &s.lights.points;
    // Translate(1,2,3)·Rotate(90°, z): (1,0,0) → (0,1,0) → (1,3,3)
    assert!(
        close(p[0].position, Vec3::new(1.0, 3.0, 3.0)),
        "{:?}",
        p[0].position
    );
    assert!(close(p[0].intensity, Vec3::new(2.0, 4.0, 6.0)) && p[0].spot.is_none());
    // the spot's axis x rotated to y; power 100 W for an I of (1, 1, 1)
    let sp = p[1].spot.unwrap();
    assert!(close(p[1].position, Vec3::new(1.0, 2.0, 3.0)) && close(sp.frame.n, Vec3::Y));
    assert!((sp.cos_falloff_end - 40f32.to_radians().cos()).abs() < 1e-6);
    assert!((sp.cos_falloff_start - 30f32.to_radians().cos()).abs() < 1e-6);
    assert!((p[1].power() - 100.0).abs() < 1e-3, "{}", p[1].power());
    // defaults: from (0,0,0) to (0,0,1), 30° cone, 5° delta, I = 1
    let d = p[2].spot.unwrap();
    assert!(
        close(p[2].position, Vec3::ZERO)
            && close(d.frame.n, Vec3::Z)
            && p[2].intensity == Vec3::ONE
    );
    assert!((d.cos_falloff_start - 25f32.to_radians().cos()).abs() < 1e-6);
    // indices: the area light first, the delta lights after it
    assert!(!s.lights.is_delta(0) && s.lights.is_delta(1) && s.lights.is_delta(3));
    assert!(s.facts().delta_lights);
    // a point light alone lights a scene
    let s = load_text(
        "pointonly",
        &format!("{HEADER}Shape \"sphere\"\nLightSource \"point\" \"float power\" 10\n"),
    )
    .unwrap();
    assert!((s.lights.total_power() - 10.0).abs() < 1e-4);
    assert!(!s.lights.hittable());
}

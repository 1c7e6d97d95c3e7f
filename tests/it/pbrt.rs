//! The pbrt-v4 loader: every supported directive on small files written
//! here, every error path (with file:line:column), PLY files (ASCII,
//! binary, malformed), and — when the shared scenes directory exists —
//! the three shared scenes, the Cornell box agreeing with the built-in.

use std::path::{Path, PathBuf};

use mislab::geometry::{Ray, Shape};
use mislab::math::Vec3;
use mislab::scene::pbrt::lexer::Loc;
use mislab::scene::pbrt::materials::{describe, MatDesc};
use mislab::scene::pbrt::parser::parse;
use mislab::scene::pbrt::ply::parse_ply;
use mislab::scene::pbrt::{lexer::tokenize, load, resolve_scene_path, scenes_dir};
use mislab::scene::{builtin::builtin, load_scene, Scene};

/// A fresh directory for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-pbrt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &[u8]) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

const HEADER: &str = "Film \"rgb\" \"integer xresolution\" [ 40 ] \"integer yresolution\" [ 30 ]\n\
Camera \"perspective\" \"float fov\" [ 30 ]\nWorldBegin\n";
const LIGHT: &str = "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [ 1 2 3 ]\n\
Shape \"trianglemesh\" \"point3 P\" [ 0 0 5  1 0 5  0 1 5 ] \"integer indices\" [ 0 1 2 ]\nAttributeEnd\n";

/// Loads `text` as scene file `name` in a fresh directory.
fn load_text(test: &str, text: &str) -> anyhow::Result<Scene> {
    let d = tmp(test);
    load(&write(&d, "scene.pbrt", text.as_bytes()))
}

fn err_of(test: &str, text: &str) -> String {
    match load_text(test, text) {
        Ok(_) => panic!("{test}: expected an error"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn options_camera_and_defaults() {
    let s = load_text(
        "options",
        &format!(
            "# a comment\nIntegrator \"path\" \"integer maxdepth\" [ 7 ] # trailing comment\n\
             Sampler \"halton\" \"integer pixelsamples\" 32\n\
             LookAt 0 0 -5  0 0 0  0 1 0\n\
             Camera \"perspective\" \"float fov\" [ 30 ] \"float lensradius\" 0.1 \"float focaldistance\" [ 5 ]\n\
             Film \"rgb\" \"integer xresolution\" [ 40 ] \"integer yresolution\" [ 30 ] \"string filename\" \"x.exr\"\n\
             WorldBegin\n{LIGHT}"
        ),
    )
    .unwrap();
    assert_eq!(
        (s.defaults.max_vertices, s.defaults.spp),
        (9, 32),
        "maxdepth 7 = 7 scattering events = 9 vertices"
    );
    let c = &s.camera;
    assert_eq!((c.width, c.height), (40, 30));
    assert!(
        (c.tan_y - 15f32.to_radians().tan()).abs() < 1e-6,
        "fov on the shorter axis"
    );
    assert!((c.position - Vec3::new(0.0, 0.0, -5.0)).length() < 1e-5);
    assert!((c.forward - Vec3::Z).length() < 1e-5 && (c.up - Vec3::Y).length() < 1e-5);
    // pbrt's LookAt: right = up × dir (left-handed camera space): +x when
    // looking along +z with up +y (so a right-handed world appears mirrored
    // unless the file adds `Scale -1 1 1`, as exporters do).
    assert!((c.right - Vec3::X).length() < 1e-5, "{:?}", c.right);
    assert!((c.lens_radius - 0.1).abs() < 1e-7 && (c.focus_distance - 5.0).abs() < 1e-5);
    // The Sampler and Integrator types are reported as ignored.
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("scene.pbrt:3:") && w.contains("Sampler \"halton\"")),
        "{:?}",
        s.warnings
    );
    assert!(s
        .warnings
        .iter()
        .any(|w| w.contains(":2:") && w.contains("Integrator \"path\"")));
    // pbrt defaults: maxdepth 5 (7 vertices), 16 spp, 1280 × 720, fov 90.
    let d = load_text(
        "defaults",
        &format!("Camera \"perspective\"\nWorldBegin\n{LIGHT}"),
    )
    .unwrap();
    assert_eq!(
        (
            d.defaults.max_vertices,
            d.defaults.spp,
            d.camera.width,
            d.camera.height
        ),
        (7, 16, 1280, 720)
    );
    assert!((d.camera.tan_y - 1.0).abs() < 1e-6);
}

/// pbrt-v4's `maxdepth` counts scattering events: `path` with
/// maxdepth 1 is direct lighting, camera → surface → light, 3 vertices;
/// maxdepth 0 sees only emitters (2 vertices). The warning says so.
#[test]
fn maxdepth_counts_scattering_events() {
    for (depth, vertices) in [(1, 3), (0, 2), (3, 5)] {
        let s = load_text(
            &format!("maxdepth{depth}"),
            &format!(
                "Integrator \"path\" \"integer maxdepth\" [ {depth} ]\n\
                 Camera \"perspective\"\nWorldBegin\n{LIGHT}"
            ),
        )
        .unwrap();
        assert_eq!(s.defaults.max_vertices, vertices, "maxdepth {depth}");
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains(":1:") && w.contains("max vertices = maxdepth + 2")),
            "{:?}",
            s.warnings
        );
    }
}

#[test]
fn transform_directive_is_world_to_camera_column_major() {
    // The Cornell box's camera: position (0, 1, 6.8), looking along −z.
    let s = load_text(
        "transform",
        &format!("Transform [ 1 -0 -0 -0 -0 1 -0 -0 -0 -0 -1 -0 -0 -1 6.8 1 ]\n{HEADER}{LIGHT}"),
    )
    .unwrap();
    let c = &s.camera;
    assert!(
        (c.position - Vec3::new(0.0, 1.0, 6.8)).length() < 1e-5,
        "{:?}",
        c.position
    );
    assert!(
        (c.forward + Vec3::Z).length() < 1e-6
            && (c.right - Vec3::X).length() < 1e-6
            && (c.up - Vec3::Y).length() < 1e-6
    );
}

fn sphere_of(s: &Scene, k: usize) -> (Vec3, f32) {
    match s.shapes[k] {
        Shape::Sphere { center, radius } => (center, radius),
        _ => panic!("shape {k} is not a sphere"),
    }
}

#[test]
fn transforms_attributes_and_spheres() {
    let text = format!(
        "{HEADER}{LIGHT}\
         AttributeBegin\n Translate 1 2 3\n Scale 2 2 2\n Shape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n\
         AttributeBegin\n Rotate 90 0 0 1\n Translate 1 0 0\n Shape \"sphere\"\nAttributeEnd\n\
         AttributeBegin\n ConcatTransform [ 3 0 0 0  0 3 0 0  0 0 3 0  0 0 -1 1 ]\n Shape \"sphere\"\nAttributeEnd\n\
         TransformBegin\n Translate 0 0 9\nTransformEnd\n\
         Identity\nCoordinateSystem \"mine\"\nTranslate 5 5 5\nCoordSysTransform \"mine\"\n\
         Shape \"sphere\" \"float radius\" [ 0.25 ]\n"
    );
    let s = load_text("transforms", &text).unwrap();
    assert_eq!(s.shapes.len(), 5);
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-5;
    let (c, r) = sphere_of(&s, 1);
    assert!(
        close(c, Vec3::new(1.0, 2.0, 3.0)) && (r - 1.0).abs() < 1e-6,
        "{c:?} {r}"
    );
    let (c, r) = sphere_of(&s, 2);
    assert!(
        close(c, Vec3::new(0.0, 1.0, 0.0)) && (r - 1.0).abs() < 1e-6,
        "rotate then translate: {c:?}"
    );
    let (c, r) = sphere_of(&s, 3);
    assert!(
        close(c, Vec3::new(0.0, 0.0, -1.0)) && (r - 3.0).abs() < 1e-6,
        "{c:?} {r}"
    );
    let (c, r) = sphere_of(&s, 4);
    assert!(
        close(c, Vec3::ZERO) && (r - 0.25).abs() < 1e-6,
        "CoordSysTransform restores: {c:?}"
    );
    // AttributeEnd ended the area light: only the first triangle emits.
    assert_eq!(s.lights.lights.len(), 1);
    assert_eq!(s.lights.lights[0].radiance, Vec3::new(1.0, 2.0, 3.0));
    assert!(!s.lights.lights[0].two_sided);
    assert!(s.warnings.iter().any(|w| w.contains("TransformBegin")));
}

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

#[test]
fn includes_resolve_relative_to_the_including_file() {
    let d = tmp("include");
    write(&d, "parts/light.pbrt", LIGHT.as_bytes());
    write(&d, "parts/outer.pbrt", b"Include \"light.pbrt\"\n");
    let main = write(
        &d,
        "main.pbrt",
        format!("{HEADER}Include \"parts/outer.pbrt\"\n").as_bytes(),
    );
    let s = load(&main).unwrap();
    assert_eq!(s.lights.lights.len(), 1);
    // A missing include names the directive's location.
    let bad = write(
        &d,
        "bad.pbrt",
        format!("{HEADER}\n  Include \"nope.pbrt\"\n").as_bytes(),
    );
    let e = format!("{:#}", load(&bad).err().expect("must fail"));
    assert!(e.contains("bad.pbrt:5:3") && e.contains("nope.pbrt"), "{e}");
    // resolve_scene_path: relative to base, else as given.
    assert_eq!(
        resolve_scene_path("parts/light.pbrt", Some(&d)),
        d.join("parts/light.pbrt")
    );
    assert_eq!(
        resolve_scene_path("/abs/x.pbrt", Some(&d)),
        PathBuf::from("/abs/x.pbrt")
    );
    // load_scene: built-in names and files.
    assert_eq!(load_scene("furnace").unwrap().name, "furnace");
    assert_eq!(
        load_scene(main.to_str().unwrap())
            .unwrap()
            .lights
            .lights
            .len(),
        1
    );
    let e = load_scene("no-such").err().unwrap().to_string();
    assert!(e.contains("cornell") && e.contains("does not exist"), "{e}");
}

#[test]
fn ignored_directives_are_warnings_with_lines() {
    let s = load_text(
        "warnings",
        &format!(
            "PixelFilter \"gaussian\" \"float xradius\" [ 1.5 ]\nAccelerator \"bvh\"\nColorSpace \"srgb\"\n\
             Option \"bool disablepixeljitter\" true\n{HEADER}Texture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"x.png\"\n\
             MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\nMediumInterface \"\" \"\"\n{LIGHT}"
        ),
    )
    .unwrap();
    for (line, what) in [
        (1, "PixelFilter \"gaussian\""),
        (2, "Accelerator"),
        (4, "Option"),
        (8, "Texture"),
        (9, "MakeNamedMedium"),
    ] {
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains(&format!("scene.pbrt:{line}:")) && w.contains(what)),
            "no warning for {what} at line {line}: {:?}",
            s.warnings
        );
    }
}

#[test]
fn errors_name_file_line_and_column() {
    let cases: &[(&str, String, &str)] = &[
        ("unknown", format!("{HEADER}  Frobnicate 1 2\n"), "scene.pbrt:4:3"),
        ("string", "Film \"rgb\n".into(), "scene.pbrt:1:6"),
        ("number", "Translate 1 2 3x\n".into(), "scene.pbrt:1:15"),
        ("bracket", "Transform [ 1 2 3\n".into(), "scene.pbrt:1:11"),
        ("close", "Translate 1 2 ] 3\n".into(), "scene.pbrt:1:15"),
        ("count", "Translate 1 2\n".into(), "scene.pbrt:1:1"),
        ("ptype", format!("{HEADER}Shape \"sphere\" \"real radius\" 1\n"), "scene.pbrt:4:16"),
        ("pvalue", format!("{HEADER}Shape \"sphere\" \"float radius\" \"big\"\n"), "scene.pbrt:4:16"),
        ("noval", format!("{HEADER}Shape \"sphere\" \"float radius\"\n"), "scene.pbrt:4:16"),
        ("decl", format!("{HEADER}Shape \"sphere\" \"radius\" 1\n"), "scene.pbrt:4:16"),
        ("named", format!("{HEADER}NamedMaterial \"nope\"\n"), "scene.pbrt:4:1"),
        ("light", format!("{HEADER}LightSource \"goniometric\"\n"), "scene.pbrt:4:1"),
        ("spotcone", format!("{HEADER}LightSource \"spot\" \"float coneangle\" 10 \"float conedeltaangle\" 20\n"), "scene.pbrt:4:1"),
        ("shape", format!("{HEADER}Shape \"disk\"\n"), "scene.pbrt:4:1"),
        ("partial", format!("{HEADER}Shape \"sphere\" \"float zmax\" 0.5\n"), "scene.pbrt:4:1"),
        ("nonuniform", format!("{HEADER}Scale 1 2 1\nShape \"sphere\"\n"), "scene.pbrt:5:1"),
        ("texture", format!("{HEADER}Material \"diffuse\" \"texture reflectance\" \"t\"\nShape \"sphere\"\n"), "scene.pbrt:4:20"),
        ("spectrum", format!("{HEADER}Material \"diffuse\" \"spectrum reflectance\" [ 400 0.5 700 0.5 ]\n"), "scene.pbrt:4:20"),
        ("unsupported", format!("{HEADER}Material \"coatedconductor\"\nShape \"sphere\"\n"), "scene.pbrt:5:1"),
        ("rougheta1", format!("{HEADER}Material \"dielectric\" \"float roughness\" 0.1 \"float eta\" 1\n"), "scene.pbrt:4:1"),
        ("before", "Shape \"sphere\"\n".into(), "scene.pbrt:1:1"),
        ("after", format!("{HEADER}Camera \"perspective\"\n"), "scene.pbrt:4:1"),
        ("camera", "Camera \"orthographic\"\n".into(), "scene.pbrt:1:1"),
        ("attrend", format!("{HEADER}AttributeEnd\n"), "scene.pbrt:4:1"),
        ("index", format!("{HEADER}Shape \"trianglemesh\" \"point3 P\" [ 0 0 0 1 0 0 0 1 0 ] \"integer indices\" [ 0 1 3 ]\n"), "scene.pbrt:4:1"),
        ("noP", format!("{HEADER}Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 ]\n"), "scene.pbrt:4:1"),
        ("media", format!("{HEADER}MediumInterface \"fog\" \"\"\n"), "scene.pbrt:4:1"),
        ("instancing", format!("{HEADER}ObjectBegin \"o\"\n"), "scene.pbrt:4:1"),
        ("motion", "ActiveTransform StartTime\n".into(), "scene.pbrt:1:1"),
        ("plymissing", format!("{HEADER}Shape \"plymesh\" \"string filename\" \"none.ply\"\n"), "scene.pbrt:4:1"),
        ("nolight", format!("{HEADER}Shape \"sphere\"\n"), "no emitter"),
        ("area", format!("{HEADER}AreaLightSource \"goniometric\"\n"), "scene.pbrt:4:1"),
    ];
    for (name, text, want) in cases {
        let e = err_of(name, text);
        assert!(
            e.contains(want),
            "{name}: error '{e}' does not contain '{want}'"
        );
    }
}

fn binary_ply(faces: &[&[u32]], truncate: usize) -> Vec<u8> {
    let verts = [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment test\nelement vertex 4\nproperty float x\nproperty float y\n\
         property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        faces.len()
    )
    .into_bytes();
    for v in verts {
        for x in v.iter().chain([0f32, 0.0, 1.0].iter()) {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in faces {
        b.push(f.len() as u8);
        for i in *f {
            b.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    b.truncate(b.len() - truncate);
    b
}

#[test]
fn ply_ascii_binary_and_malformed() {
    let ascii = b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
        element face 2\nproperty list uchar uint vertex_indices\nend_header\n\
        0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 2\n3 0 1 2\n4 0 1 2 3\n";
    let m = parse_ply(ascii).unwrap();
    assert_eq!(m.positions.len(), 5);
    assert_eq!(
        m.indices,
        vec![0, 1, 2, 0, 1, 2, 0, 2, 3],
        "triangle then quad split 0-2"
    );
    assert!(m.normals.is_none());
    let m = parse_ply(&binary_ply(&[&[0, 1, 2, 3]], 0)).unwrap();
    assert_eq!(m.indices.len(), 6);
    assert_eq!(m.normals.as_ref().unwrap()[2], Vec3::Z);
    // Malformed files are errors, not panics.
    let bad: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", binary_ply(&[&[0, 1, 2, 3]], 3)),
        ("index", binary_ply(&[&[0, 1, 7]], 0)),
        ("degenerate face", binary_ply(&[&[0, 1]], 0)),
        ("no header end", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec()),
        ("not ply", b"plx\nend_header\n".to_vec()),
        ("huge count", b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec()),
        ("bad type", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n".to_vec()),
        ("ascii short", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1\n".to_vec()),
        ("ascii junk", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 zero 0\n".to_vec()),
        ("no xyz", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n0\n".to_vec()),
    ];
    for (what, bytes) in &bad {
        assert!(parse_ply(bytes).is_err(), "{what} must be an error");
    }
    // Through the loader: the mesh, its normals, and a malformed file's
    // error naming the directive and the file.
    let d = tmp("ply");
    write(&d, "models/quad.ply", &binary_ply(&[&[0, 1, 2, 3]], 0));
    write(&d, "models/bad.ply", &binary_ply(&[&[0, 1, 2, 3]], 5));
    let good = write(
        &d,
        "good.pbrt",
        format!("{HEADER}{LIGHT}Shape \"plymesh\" \"string filename\" \"models/quad.ply\"\n")
            .as_bytes(),
    );
    let s = load(&good).unwrap();
    assert_eq!(s.shapes.len(), 3);
    let bad = write(
        &d,
        "bad.pbrt",
        format!("{HEADER}{LIGHT}Shape \"plymesh\" \"string filename\" \"models/bad.ply\"\n")
            .as_bytes(),
    );
    let e = format!("{:#}", load(&bad).err().expect("must fail"));
    assert!(
        e.contains("bad.pbrt:8:1") && e.contains("bad.ply") && e.contains("end of binary data"),
        "{e}"
    );
}

#[test]
fn shared_scenes_load() {
    let Some(dir) = scenes_dir().filter(|d| d.is_dir()) else {
        println!("MISLAB_SCENES / shared/scenes not found: skipping");
        return;
    };
    for name in ["cornell-box", "veach-mis", "veach-bidir"] {
        let s =
            load(&dir.join(name).join("scene-v4.pbrt")).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        println!("{}", s.summary());
        println!(
            "  {} degenerate triangles skipped; warnings:",
            s.degenerate_triangles
        );
        for w in &s.warnings {
            println!("    {w}");
        }
        assert_eq!(s.name, name);
        assert!(!s.lights.lights.is_empty());
    }
    // The loaded Cornell box is the built-in one (the built-in numbers were
    // copied from this file): same lights, camera, primitive count.
    let f = load(&dir.join("cornell-box/scene-v4.pbrt")).unwrap();
    let b = builtin("cornell").unwrap();
    assert_eq!(f.shapes.len(), b.shapes.len());
    assert_eq!(
        (f.camera.width, f.camera.height, f.defaults.max_vertices),
        (64, 64, 6)
    );
    assert!(
        (f.lights.total_power() - b.lights.total_power()).abs() < 1e-3 * b.lights.total_power()
    );
    let (fc, bc) = (&f.camera, &b.camera);
    for (x, y) in [
        (fc.position, bc.position),
        (fc.right, bc.right),
        (fc.up, bc.up),
        (fc.forward, bc.forward),
    ] {
        assert!((x - y).length() < 1e-5, "{x:?} vs {y:?}");
    }
    assert!((fc.tan_y - bc.tan_y).abs() < 1e-6);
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

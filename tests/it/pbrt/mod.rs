//! The pbrt-v4 loader: every supported directive on small files written
//! here, every error path (with file:line:column), PLY files (ASCII,
//! binary, malformed), and — when the shared scenes directory exists —
//! the three shared scenes, the Cornell box agreeing with the built-in.
//! The PLY tests are in `ply`, the materials' and lights' in
//! `materials_lights`.

use std::path::{Path, PathBuf};

use mislab::geometry::Shape;
use mislab::math::Vec3;
use mislab::scene::pbrt::{load, resolve_scene_path, scenes_dir};
use mislab::scene::{builtin::builtin, load_scene, Scene};

mod materials_lights;
mod ply;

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

//! The built-in scenes: every one builds, has emitters and a sane camera,
//! and known world points project where the scene's layout says (the
//! Cornell box's orientation is checked against Tungsten's reference
//! image when `shared/scenes` is present).

use std::path::PathBuf;

use mislab::camera::Camera;
use mislab::geometry::Ray;
use mislab::math::{Vec2, Vec3};
use mislab::scene::builtin::{builtin, furnace_with, BUILTIN_SCENES, FURNACE_ALBEDO, FURNACE_LE};
use mislab::scene::Scene;

fn raster(c: &Camera, p: Vec3) -> Option<Vec2> {
    c.raster_of(c.position, (p - c.position).normalize())
}

/// Name of the material the primary ray through `r` hits first.
fn material_at(s: &Scene, r: Vec2) -> Option<String> {
    let c = &s.camera;
    let d = c.direction_through(c.position, r);
    let (hit, _) = s.intersect(&Ray::new(c.position, d))?;
    let m = s.prims[hit.prim as usize].material as usize;
    Some(s.material_names[m].clone())
}

fn scenes_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("MISLAB_SCENES") {
        return Some(PathBuf::from(d)).filter(|p| p.is_dir());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    root.ancestors()
        .map(|a| a.join("shared/scenes"))
        .find(|p| p.is_dir())
}

#[test]
fn every_builtin_builds_with_emitters_and_a_sane_camera() {
    for (name, _) in BUILTIN_SCENES {
        let s = builtin(name).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        println!("{}", s.summary());
        assert_eq!(s.name, *name);
        assert!(s.lights.count() > 0, "{name}: no emitters");
        let p = s.lights.total_power();
        assert!(p.is_finite() && p > 0.0, "{name}: power {p}");
        assert_eq!(s.degenerate_triangles, 0, "{name}");
        assert!(s.warnings.is_empty(), "{name}: {:?}", s.warnings);
        let c = &s.camera;
        for (a, b) in [(c.right, c.up), (c.up, c.forward), (c.forward, c.right)] {
            assert!(a.dot(b).abs() < 1e-4, "{name}: camera frame not orthogonal");
        }
        for a in [c.right, c.up, c.forward] {
            assert!(
                (a.length() - 1.0).abs() < 1e-4,
                "{name}: camera axis not unit"
            );
        }
        assert!(c.tan_x > 0.0 && c.tan_y > 0.0 && c.tan_x.is_finite() && c.tan_y.is_finite());
        assert!(s.defaults.max_vertices >= 3 && s.defaults.spp >= 1);
        assert_eq!(s.materials.len(), s.material_names.len());
        // The centre ray hits something in every built-in scene (the
        // env-furnace's object fills half the film, its edge through the
        // centre: a ray a quarter of the film into that half).
        let mut centre = Vec2::new(c.width as f32 * 0.5, c.height as f32 * 0.5);
        if *name == "env-furnace" {
            let f = mislab::scene::builtin::env_furnace_closed_form(&s);
            let px = if f.on_object(&s, 0, 0) { 0.25 } else { 0.75 };
            centre.x = c.width as f32 * px;
        }
        assert!(
            material_at(&s, centre).is_some(),
            "{name}: centre ray escapes"
        );
    }
}

#[test]
fn unknown_names_list_the_valid_ones() {
    let e = builtin("no-such-scene")
        .err()
        .expect("must fail")
        .to_string();
    for (name, _) in BUILTIN_SCENES {
        assert!(e.contains(name), "{e}");
    }
}

#[test]
fn furnace_numbers_and_parameters() {
    let s = builtin("furnace").unwrap();
    assert_eq!((FURNACE_ALBEDO, FURNACE_LE), (0.5, 1.0));
    assert!((FURNACE_LE / (1.0 - FURNACE_ALBEDO) - 2.0).abs() < 1e-6);
    assert_eq!(
        (s.camera.width, s.camera.height, s.defaults.max_vertices),
        (32, 32, 8)
    );
    assert_eq!(s.camera.position, Vec3::ZERO);
    assert!(s.camera.is_pinhole());
    assert_eq!(s.lights.lights.len(), 1);
    let l = &s.lights.lights[0];
    assert!(l.two_sided && l.radiance == Vec3::splat(FURNACE_LE));
    // Every direction from the centre hits the sphere at distance 1.
    for d in [Vec3::X, -Vec3::Y, Vec3::new(0.3, -0.2, 0.9).normalize()] {
        let (h, sp) = s.intersect(&Ray::new(Vec3::ZERO, d)).expect("closed");
        assert!((h.t - 1.0).abs() < 1e-4 && (sp.p.length() - 1.0).abs() < 1e-4);
    }
    let t = furnace_with(0.8, 2.0, 0.1).unwrap();
    assert!((t.camera.lens_radius - 0.1).abs() < 1e-7 && !t.camera.is_pinhole());
    assert!(furnace_with(1.0, 1.0, 0.0).is_err());
    assert!(furnace_with(0.5, 0.0, 0.0).is_err());
    assert!(furnace_with(0.5, 1.0, 0.7).is_err());
}

#[test]
fn cornell_projections_and_materials() {
    let s = builtin("cornell").unwrap();
    let c = &s.camera;
    assert_eq!((c.width, c.height, s.defaults.max_vertices), (256, 256, 9));
    assert_eq!(s.lights.lights.len(), 2, "one light quad = two triangles");
    // The back wall's centre is the image centre.
    let b = raster(c, Vec3::new(0.0, 1.0, -1.0)).unwrap();
    assert!(
        (b.x - 128.0).abs() < 0.5 && (b.y - 128.0).abs() < 0.5,
        "{b:?}"
    );
    let red = raster(c, Vec3::new(-1.0, 1.0, 0.0)).unwrap();
    let green = raster(c, Vec3::new(1.0, 1.0, 0.0)).unwrap();
    assert!(red.x < 64.0 && green.x > 192.0, "{red:?} {green:?}");
    assert_eq!(material_at(&s, red).as_deref(), Some("LeftWall"));
    assert_eq!(material_at(&s, green).as_deref(), Some("RightWall"));
    let light = raster(c, Vec3::new(0.0, 1.98, -0.03)).unwrap();
    assert!(light.y < 64.0, "light on top: {light:?}");
    assert_eq!(material_at(&s, light).as_deref(), Some("Light"));
    assert!(
        raster(c, Vec3::new(0.0, 0.0, 0.9)).unwrap().y > 192.0,
        "floor at the bottom"
    );
    // Orientation against Tungsten's independent render (1024×1024).
    let Some(dir) = scenes_dir() else {
        println!("shared scenes not found: skipping the TungstenRender.exr check");
        return;
    };
    let path = dir.join("cornell-box/TungstenRender.exr");
    let img = exr::prelude::read_first_rgba_layer_from_file(
        &path,
        |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<[f32; 3]>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .expect("read TungstenRender.exr");
    let (w, px) = &img.layer_data.channel_data.pixels;
    let scale = *w as f32 / c.width as f32;
    let block = |r: Vec2| {
        let (cx, cy) = ((r.x * scale) as usize, (r.y * scale) as usize);
        let mut m = [0f32; 3];
        for y in cy - 4..=cy + 4 {
            for x in cx - 4..=cx + 4 {
                for k in 0..3 {
                    m[k] += px[y * w + x][k] / 81.0;
                }
            }
        }
        m
    };
    let (r, g) = (block(red), block(green));
    println!("reference at the red wall {r:?}, at the green wall {g:?}");
    assert!(
        r[0] > 2.0 * r[1] && r[0] > 2.0 * r[2],
        "reference is not red where the left wall projects: {r:?}"
    );
    assert!(
        g[1] > 1.5 * g[0] && g[1] > 1.5 * g[2],
        "reference is not green where the right wall projects: {g:?}"
    );
}

#[test]
fn veach_mis_layout() {
    let s = builtin("veach-mis").unwrap();
    let c = &s.camera;
    assert_eq!((c.width, c.height), (768, 512));
    assert_eq!(s.lights.lights.len(), 5);
    // Equal power of the four small lights: L·r² = 1 (to the 4 digits published).
    for l in &s.lights.lights[..4] {
        let r2 = l.area / (4.0 * std::f32::consts::PI);
        assert!(
            (l.radiance.x * r2 - 1.0).abs() < 5e-3,
            "L r^2 = {}",
            l.radiance.x * r2
        );
    }
    let xs: Vec<f32> = [-3.75, -1.25, 1.25, 3.75]
        .iter()
        .map(|&x| raster(c, Vec3::new(x, 0.0, 0.0)).unwrap().x)
        .collect();
    assert!(
        xs.windows(2).all(|p| p[0] < p[1]),
        "lights left to right: {xs:?}"
    );
    // The plates lie in the lower part of the image, back plate highest.
    let ys: Vec<f32> = [-0.1351, 0.9231, 2.2231, 3.5745]
        .iter()
        .zip([-2.3951, -3.0634, -3.5824, -3.9084])
        .map(|(&z, y)| raster(c, Vec3::new(0.0, y, z)).unwrap().y)
        .collect();
    assert!(
        ys.windows(2).all(|p| p[0] < p[1]),
        "plates back to front: {ys:?}"
    );
    for (k, &y) in ys.iter().enumerate() {
        let m = material_at(&s, Vec2::new(384.0, y));
        assert_eq!(m.as_deref(), Some(format!("plate{k}").as_str()));
    }
}

#[test]
fn smallvcm_scenes_are_not_mirrored() {
    for name in ["smallvcm-mirror", "mirror-caustic"] {
        let s = builtin(name).unwrap();
        let c = &s.camera;
        assert_eq!((c.width, c.height, s.defaults.max_vertices), (512, 512, 11));
        assert_eq!(s.lights.lights.len(), 2);
        assert!(s.lights.lights.iter().all(|l| !l.two_sided));
        let left = raster(c, Vec3::new(-1.27029, 0.5, 0.9)).unwrap();
        let right = raster(c, Vec3::new(1.28975, 0.5, 0.9)).unwrap();
        assert!(
            left.x < 128.0 && right.x > 384.0,
            "{name}: {left:?} {right:?}"
        );
        assert_eq!(
            material_at(&s, left).as_deref(),
            Some("left"),
            "{name}: green wall on the left"
        );
        assert_eq!(material_at(&s, right).as_deref(), Some("right"));
        let ceiling = raster(c, Vec3::new(0.6, 0.5, 1.28002)).unwrap();
        assert!(ceiling.y < 128.0, "{name}: ceiling on top {ceiling:?}");
        assert_eq!(material_at(&s, ceiling).as_deref(), Some("white"));
        let floor = raster(c, Vec3::new(0.9, -0.5, -1.28002)).unwrap();
        assert!(floor.y > 384.0, "{name}: floor at the bottom {floor:?}");
        assert_eq!(material_at(&s, floor).as_deref(), Some("floor"));
        let centre = Vec2::new(256.0, 256.0);
        let expect = if name == "smallvcm-mirror" {
            "mirror"
        } else {
            "back"
        };
        assert_eq!(material_at(&s, centre).as_deref(), Some(expect), "{name}");
        assert!(s.has_delta_material());
    }
}

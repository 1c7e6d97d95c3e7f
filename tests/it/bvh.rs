//! Geometry and BVH tests: BVH closest/any hits equal brute force over
//! randomized scenes, watertightness on shared edges, degenerate
//! triangles, self-intersection robustness with `offset_ray_origin`,
//! surface normals, and chi-square tests of uniform area sampling.

use mislab::geometry::{offset_ray_origin, Bvh, Hit, Ray, Shape};
use mislab::math::{Vec2, Vec3};
use mislab::rng::Sampler;
use mislab::stats::chi2::{sidak, square_gof};

fn rand3(s: &mut Sampler) -> Vec3 {
    Vec3::new(s.next_f32(), s.next_f32(), s.next_f32())
}

/// Uniform point in `[-h, h]³`.
fn in_cube(s: &mut Sampler, h: f32) -> Vec3 {
    (rand3(s) * 2.0 - Vec3::ONE) * h
}

/// Uniform unit direction.
fn dir(s: &mut Sampler) -> Vec3 {
    let z = 1.0 - 2.0 * s.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * s.next_f32();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Random scene: triangles of log-uniform size 0.01–3 (some with shading
/// normals, some axis-aligned, i.e. with flat bounding boxes) and spheres.
fn random_scene(seed: u64, n_tri: usize, n_sph: usize) -> Vec<Shape> {
    let mut s = Sampler::new(&[seed, 17]);
    let mut shapes = Vec::new();
    for i in 0..n_tri {
        let c = in_cube(&mut s, 5.0);
        let size = 0.01 * 300f32.powf(s.next_f32());
        let mut p = [
            c + dir(&mut s) * size,
            c + dir(&mut s) * size,
            c + dir(&mut s) * size,
        ];
        if i % 7 == 0 {
            let axis = i % 3;
            for v in p.iter_mut() {
                v[axis] = c[axis];
            }
        }
        let n = (i % 3 == 1).then(|| [dir(&mut s), dir(&mut s), dir(&mut s)]);
        let t = Shape::Triangle { p, n };
        if !t.is_degenerate() {
            shapes.push(t);
        }
    }
    for _ in 0..n_sph {
        let center = in_cube(&mut s, 5.0);
        let radius = 0.05 * 30f32.powf(s.next_f32());
        shapes.push(Shape::Sphere { center, radius });
    }
    // Shuffle spheres among triangles so leaves mix both kinds.
    for i in (1..shapes.len()).rev() {
        let j = (s.next_f32() * (i + 1) as f32) as usize;
        shapes.swap(i, j.min(i));
    }
    shapes
}

/// Rays from outside (aimed into the scene) and from inside, with
/// non-unit directions and a mix of infinite and finite `t_max`.
fn random_ray(s: &mut Sampler, i: usize) -> Ray {
    let origin = if i.is_multiple_of(2) {
        dir(s) * 15.0
    } else {
        in_cube(s, 6.0)
    };
    let target = in_cube(s, 5.0);
    let d = if i.is_multiple_of(2) {
        target - origin
    } else {
        dir(s) * (0.1 + 3.0 * s.next_f32())
    };
    let t_max = match i % 3 {
        0 => f32::INFINITY,
        1 => 0.2 + 2.0 * s.next_f32(),
        _ => 0.05 * s.next_f32(),
    };
    Ray {
        origin,
        dir: d,
        t_max,
    }
}

fn brute_force(shapes: &[Shape], ray: &Ray) -> Option<Hit> {
    let mut r = *ray;
    let mut best = None;
    for (k, sh) in shapes.iter().enumerate() {
        if let Some(mut h) = sh.intersect(&r) {
            h.prim = k as u32;
            r.t_max = h.t;
            best = Some(h);
        }
    }
    best
}

/// Hits agree: same t within 1e-5 relative; a different prim is accepted
/// only as an exact-distance tie.
fn same_hit(a: &Option<Hit>, b: &Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            let close = (a.t - b.t).abs() <= 1e-5 * a.t.max(b.t);
            close && (a.prim == b.prim || (a.t - b.t).abs() <= 1e-6 * a.t)
        }
        _ => false,
    }
}

/// Both traversals (AVX2 where the CPU has it, and the portable one
/// forced) against brute force, on small scenes and on one of at least
/// `bvh::LARGE` primitives (the large-scene leaf parameters).
#[test]
fn bvh_matches_brute_force() {
    let mut total_hits = 0;
    for (seed, n_tri, n_sph, n_rays) in [
        (1u64, 1500usize, 40usize, 3000usize),
        (2, 300, 0, 3000),
        (3, 0, 60, 3000),
        (4, 3000, 5, 3000),
        (5, mislab::geometry::bvh::LARGE + 500, 300, 200),
    ] {
        let shapes = random_scene(seed, n_tri, n_sph);
        let bvh = Bvh::build(&shapes);
        let mut portable = Bvh::build(&shapes);
        assert!(!portable.use_avx2(false));
        assert_eq!(portable.simd(), "sse2");
        let paths = [&bvh, &portable];
        let mut s = Sampler::new(&[seed, 99]);
        let (mut hits, mut occl) = (0, 0);
        for i in 0..n_rays {
            let ray = random_ray(&mut s, i);
            let b = brute_force(&shapes, &ray);
            let ob = shapes.iter().any(|sh| sh.intersect(&ray).is_some());
            for t in paths {
                let a = t.intersect(&shapes, &ray);
                let simd = t.simd();
                assert!(
                    same_hit(&a, &b),
                    "seed {seed} ray {i} ({simd}): bvh {a:?} vs brute force {b:?} ({ray:?})"
                );
                // Bit for bit: the same closest distance, barycentrics and,
                // on an exact tie, the lowest shape index, whatever the tree.
                assert_eq!(a, b, "seed {seed} ray {i} ({simd}): not bit-identical");
                let o = t.occluded(&shapes, &ray);
                assert_eq!(o, ob, "seed {seed} ray {i} ({simd}): occluded");
            }
            hits += b.is_some() as usize;
            occl += ob as usize;
        }
        println!(
            "seed {seed}: {} shapes, {} nodes, depth {}, {hits}/{n_rays} hits, {occl} occluded, traversals {} and {}",
            shapes.len(),
            bvh.node_count(),
            bvh.depth(),
            bvh.simd(),
            portable.simd()
        );
        // The scenes must exercise both outcomes.
        assert!(
            hits > n_rays / 10 && hits < n_rays * 9 / 10,
            "seed {seed}: {hits} hits"
        );
        total_hits += hits;
    }
    assert!(total_hits > 0);
}

#[test]
fn empty_and_single_primitive() {
    let ray = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
    let empty = Bvh::build(&[]);
    assert!(empty.intersect(&[], &ray).is_none());
    assert!(!empty.occluded(&[], &ray));
    let tri = vec![Shape::Triangle {
        p: [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ],
        n: None,
    }];
    let sph = vec![Shape::Sphere {
        center: Vec3::new(0.0, 0.0, 2.0),
        radius: 0.5,
    }];
    for (shapes, t) in [(tri, 5.0f32), (sph, 6.5)] {
        let bvh = Bvh::build(&shapes);
        assert_eq!(bvh.node_count(), 1);
        let h = bvh.intersect(&shapes, &ray).expect("hit");
        assert_eq!(h.prim, 0);
        assert!((h.t - t).abs() < 1e-5, "{h:?}");
        assert!(bvh.occluded(&shapes, &ray));
        let short = Ray {
            t_max: t - 0.01,
            ..ray
        };
        assert!(bvh.intersect(&shapes, &short).is_none() && !bvh.occluded(&shapes, &short));
        let away = Ray::new(ray.origin, -Vec3::Z);
        assert!(bvh.intersect(&shapes, &away).is_none() && !bvh.occluded(&shapes, &away));
    }
    // Many copies of one triangle: identical centroids force median splits.
    let same: Vec<Shape> = (0..50)
        .map(|_| Shape::Triangle {
            p: [Vec3::X, Vec3::Y, Vec3::Z],
            n: None,
        })
        .collect();
    let bvh = Bvh::build(&same);
    let r = Ray::new(Vec3::ZERO, Vec3::ONE);
    let h = bvh.intersect(&same, &r).unwrap();
    assert!((h.t - 1.0 / 3.0).abs() < 1e-6);
    // Fifty hits at exactly the same distance: the lowest index wins.
    assert_eq!(h.prim, 0, "{h:?}");
}

/// A bumpy grid mesh (slopes below 0.5): steep rays (horizontal/vertical
/// below 0.36, so the ray never grazes a silhouette) aimed exactly at
/// interior shared edges and vertices must hit: no cracks.
#[test]
fn watertight_on_shared_edges() {
    let n = 24;
    let mut s = Sampler::new(&[5]);
    let h: Vec<f32> = (0..(n + 1) * (n + 1))
        .map(|_| 0.02 * s.next_f32())
        .collect();
    let v = |i: usize, j: usize| {
        Vec3::new(i as f32 / n as f32, h[i * (n + 1) + j], j as f32 / n as f32)
    };
    let mut shapes = Vec::new();
    for i in 0..n {
        for j in 0..n {
            shapes.push(Shape::Triangle {
                p: [v(i, j), v(i + 1, j), v(i + 1, j + 1)],
                n: None,
            });
            shapes.push(Shape::Triangle {
                p: [v(i, j), v(i + 1, j + 1), v(i, j + 1)],
                n: None,
            });
        }
    }
    let bvh = Bvh::build(&shapes);
    let mut misses = 0;
    for k in 0..4000 {
        // Interior vertex, or a point on an interior edge (grid or diagonal).
        let (i, j) = (
            1 + (s.next_f32() * (n - 1) as f32) as usize,
            1 + (s.next_f32() * (n - 1) as f32) as usize,
        );
        let a = s.next_f32();
        let target = match k % 4 {
            0 => v(i, j),
            1 => v(i, j).lerp(v(i, j - 1), a),
            2 => v(i, j).lerp(v(i - 1, j), a),
            _ => v(i, j).lerp(v(i - 1, j - 1), a),
        };
        let origin = target + Vec3::new(s.next_f32() - 0.5, 2.0, s.next_f32() - 0.5);
        let ray = Ray::new(origin, target - origin);
        if bvh.intersect(&shapes, &ray).is_none() {
            misses += 1;
        }
    }
    assert_eq!(misses, 0, "{misses} rays slipped through shared edges");
}

#[test]
fn degenerate_triangles_detected() {
    let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
    let tri = |p: [Vec3; 3]| Shape::Triangle { p, n: None };
    assert!(tri([a, b, b * 2.0]).is_degenerate(), "collinear");
    assert!(tri([a, a, c]).is_degenerate(), "repeated vertex");
    assert!(tri([a, a, a]).is_degenerate(), "point");
    assert!(
        tri([a, b, Vec3::new(f32::NAN, 0.0, 0.0)]).is_degenerate(),
        "NaN vertex"
    );
    assert!(
        tri([a, b, Vec3::new(0.0, f32::INFINITY, 0.0)]).is_degenerate(),
        "infinite vertex"
    );
    assert!(
        tri([a, b * 1e30, c * 1e30]).is_degenerate(),
        "overflowing area"
    );
    assert!(Shape::Sphere {
        center: a,
        radius: 0.0
    }
    .is_degenerate());
    assert!(Shape::Sphere {
        center: a,
        radius: f32::NAN
    }
    .is_degenerate());
    assert!(!tri([a, b, c]).is_degenerate());
    assert!(
        !tri([a, b * 1e-3, c * 1e-3]).is_degenerate(),
        "small but valid"
    );
    assert!(!Shape::Sphere {
        center: a,
        radius: 1e-3
    }
    .is_degenerate());
    assert!((tri([a, b, c]).area() - 0.5).abs() < 1e-7);
    let sph = Shape::Sphere {
        center: a,
        radius: 2.0,
    };
    assert!((sph.area() - 16.0 * std::f32::consts::PI).abs() < 1e-4);
}

/// Leaving a surface from `offset_ray_origin` never re-hits it: outward
/// from spheres and both ways from triangles no hit at all; inward into a
/// sphere the hit is the far root of the quadratic.
#[test]
fn no_self_intersection() {
    let mut s = Sampler::new(&[6]);
    let spheres = [
        (Vec3::ZERO, 1.0f32),
        (Vec3::new(100.0, -50.0, 20.0), 0.5),
        (Vec3::new(0.0, -10000.0, 0.0), 10000.0),
        (Vec3::new(3.0, 1.0, 2.0), 0.01),
    ];
    for (center, radius) in spheres {
        let sh = Shape::Sphere { center, radius };
        for i in 0..5000u32 {
            let sp = sh.sample_uniform(s.next_2d());
            let d = dir(&mut s);
            let d = if i.is_multiple_of(2) {
                d * d.dot(sp.ng).signum()
            } else {
                -d * d.dot(sp.ng).signum()
            };
            let ray = Ray::new(offset_ray_origin(sp.p, sp.ng, d), d);
            let hit = sh.intersect(&ray);
            if d.dot(sp.ng) > 0.0 {
                assert!(
                    hit.is_none(),
                    "sphere r={radius}: outward ray re-hit {hit:?}"
                );
            } else {
                let h = hit.expect("inward ray must hit the far side");
                // Far root of |o + t d − c|² = r² in f64 from the actual origin.
                let (o, dd) = ((ray.origin - center).as_dvec3(), d.as_dvec3());
                let (b, c) = (o.dot(dd), o.length_squared() - (radius as f64).powi(2));
                let t_far = -b + (b * b - c).max(0.0).sqrt();
                let tol = 1e-5 * (1.0 + center.abs().max_element() + radius) as f64;
                assert!(
                    (h.t as f64 - t_far).abs() <= tol,
                    "sphere r={radius}: far root {t_far} got {}",
                    h.t
                );
            }
        }
    }
    let scene = random_scene(7, 400, 0);
    for sh in &scene {
        for _ in 0..10 {
            let sp = sh.sample_uniform(s.next_2d());
            let d = dir(&mut s);
            let ray = Ray::new(offset_ray_origin(sp.p, sp.ng, d), d);
            assert!(
                sh.intersect(&ray).is_none(),
                "triangle re-hit from {:?}",
                sp.p
            );
        }
    }
}

#[test]
fn surface_normals_unit_and_oriented() {
    let shapes = random_scene(8, 600, 30);
    let bvh = Bvh::build(&shapes);
    let mut s = Sampler::new(&[8, 1]);
    let mut checked = 0;
    for i in 0..3000 {
        let ray = Ray {
            t_max: f32::INFINITY,
            ..random_ray(&mut s, i)
        };
        let Some(h) = bvh.intersect(&shapes, &ray) else {
            continue;
        };
        let sh = &shapes[h.prim as usize];
        let sp = sh.surface_point(&ray, &h);
        checked += 1;
        assert!((sp.ng.length() - 1.0).abs() < 1e-5 && (sp.ns.length() - 1.0).abs() < 1e-5);
        let tol = 1e-4 * (1.0 + sp.p.abs().max_element());
        assert!(
            (sp.p - ray.at(h.t)).length() < tol * (1.0 + ray.dir.length()),
            "point off the ray"
        );
        match sh {
            Shape::Sphere { center, radius } => {
                assert!(((sp.p - *center).length() - radius).abs() < 1e-5 * (1.0 + radius));
                assert!(
                    sp.ng.dot((sp.p - *center) / *radius) > 0.9999,
                    "sphere normal not outward"
                );
                assert_eq!(sp.ng, sp.ns);
            }
            Shape::Triangle { p, n } => {
                let w = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
                assert!(sp.ng.dot(w).abs() > 0.9999, "ng not the winding normal");
                match n {
                    None => {
                        assert!(sp.ng.dot(w) > 0.0, "ng flipped without shading normals");
                        assert_eq!(sp.ng, sp.ns);
                    }
                    Some(n) => {
                        let b0 = 1.0 - h.b1 - h.b2;
                        let ns = (n[0] * b0 + n[1] * h.b1 + n[2] * h.b2).normalize();
                        assert!((sp.ns - ns).length() < 1e-4, "ns not interpolated");
                        assert!(sp.ng.dot(sp.ns) >= 0.0, "ng not on the side of ns");
                    }
                }
            }
        }
    }
    assert!(checked > 500, "{checked}");
}

/// Family-wise significance level of the sampling tests below, Šidák-split
/// over the two tests that must pass; the negative controls must be
/// rejected at the same per-test level.
const ALPHA: f64 = 0.01;
const N_GOF: usize = 200_000;

fn gof_level() -> f64 {
    sidak(ALPHA, 2)
}

/// Barycentrics `(b0, b1, b2)` of `x` in triangle `p` (least squares, f64).
fn barycentric(p: &[Vec3; 3], x: Vec3) -> [f64; 3] {
    let (e1, e2, v) = (
        (p[1] - p[0]).as_dvec3(),
        (p[2] - p[0]).as_dvec3(),
        (x - p[0]).as_dvec3(),
    );
    let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d20, d21) = (v.dot(e1), v.dot(e2));
    let den = d00 * d11 - d01 * d01;
    let b1 = (d11 * d20 - d01 * d21) / den;
    let b2 = (d00 * d21 - d01 * d20) / den;
    [1.0 - b1 - b2, b1, b2]
}

/// Area-preserving map of the triangle onto the unit square, with apex
/// p2 (the warp under test uses p0): `x = (1 − b2)²`, `y = b1/(1 − b2)`.
/// Uniform by area on the triangle ⇔ uniform on the square.
fn triangle_to_square(p: &[Vec3; 3], x: Vec3) -> Option<Vec2> {
    let b = barycentric(p, x);
    let s = 1.0 - b[2];
    if !(s > 0.0) {
        return None;
    }
    Some(Vec2::new((s * s) as f32, (b[1] / s) as f32))
}

/// Area-preserving map of the sphere onto the unit square, with the x
/// axis as pole (the warp under test uses z): `u = (1 − d_x)/2`,
/// `v = atan2(d_z, d_y)/2π mod 1` (Archimedes).
fn sphere_to_square(center: Vec3, radius: f32, x: Vec3) -> Option<Vec2> {
    let d = ((x - center) / radius).as_dvec3();
    let phi = d.z.atan2(d.y) / std::f64::consts::TAU;
    Some(Vec2::new(
        ((1.0 - d.x) * 0.5) as f32,
        phi.rem_euclid(1.0) as f32,
    ))
}

#[test]
fn triangle_sampling_is_uniform_by_area() {
    let p = [
        Vec3::new(0.3, -1.0, 2.0),
        Vec3::new(2.5, 0.4, 1.0),
        Vec3::new(-0.7, 1.8, -0.5),
    ];
    let tri = Shape::Triangle {
        p,
        n: Some([Vec3::X, Vec3::Y, Vec3::Z]),
    };
    let w = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
    let tri = &tri;
    let sample = |warp: fn(Vec2) -> Vec2| {
        move |s: &mut Sampler| {
            let sp = tri.sample_uniform(warp(s.next_2d()));
            assert!((sp.p - p[0]).dot(w).abs() < 1e-5, "sample off the plane");
            assert!(sp.ng.dot(w).abs() > 0.9999 && sp.ng.dot(sp.ns) >= 0.0);
            triangle_to_square(&p, sp.p)
        }
    };
    let ok = square_gof(N_GOF, 40, 40, 11, sample(|u| u), |_| 1.0);
    println!(
        "triangle uniform: p = {:.4} (chi2 {:.1}, dof {})",
        ok.p_value, ok.statistic, ok.dof
    );
    assert!(ok.passes(gof_level()), "{ok:?}");
    // Negative control: u₁ squared, i.e. the naive warp b0 = 1 − u₁,
    // b1 = u₁u₂ (too many points near the apex p0).
    let bad = square_gof(
        N_GOF,
        40,
        40,
        12,
        sample(|u| Vec2::new(u.x * u.x, u.y)),
        |_| 1.0,
    );
    println!("triangle naive warp (control): p = {:.3e}", bad.p_value);
    assert!(
        !bad.passes(gof_level()),
        "negative control accepted: {bad:?}"
    );
}

#[test]
fn sphere_sampling_is_uniform_by_area() {
    let (center, radius) = (Vec3::new(1.0, -2.0, 0.5), 1.7f32);
    let sph = &Shape::Sphere { center, radius };
    let sample = |warp: fn(Vec2) -> Vec2| {
        move |s: &mut Sampler| {
            let sp = sph.sample_uniform(warp(s.next_2d()));
            assert!(((sp.p - center).length() - radius).abs() < 1e-5 * (1.0 + radius));
            assert!(
                sp.ng.dot((sp.p - center) / radius) > 0.9999,
                "normal not outward"
            );
            sphere_to_square(center, radius, sp.p)
        }
    };
    let ok = square_gof(N_GOF, 40, 40, 13, sample(|u| u), |_| 1.0);
    println!(
        "sphere uniform: p = {:.4} (chi2 {:.1}, dof {})",
        ok.p_value, ok.statistic, ok.dof
    );
    assert!(ok.passes(gof_level()), "{ok:?}");
    // Negative control: θ uniform instead of cos θ (z = cos πu₁).
    let theta_uniform = |u: Vec2| Vec2::new((1.0 - (std::f32::consts::PI * u.x).cos()) * 0.5, u.y);
    let bad = square_gof(N_GOF, 40, 40, 14, sample(theta_uniform), |_| 1.0);
    println!(
        "sphere theta-uniform warp (control): p = {:.3e}",
        bad.p_value
    );
    assert!(
        !bad.passes(gof_level()),
        "negative control accepted: {bad:?}"
    );
}

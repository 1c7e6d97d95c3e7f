//! BVH traversal benchmark: closest-hit and any-hit queries of incoherent
//! rays against a randomized soup of ~100k triangles (plus the build).
//! Run with `cargo bench --bench bvh`; throughput is reported in rays/s.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mislab::geometry::{Bvh, Ray, Shape};
use mislab::math::Vec3;
use mislab::rng::Sampler;
use std::hint::black_box;

const TRIANGLES: usize = 100_000;
const RAYS: usize = 4096;

fn point(s: &mut Sampler, h: f32) -> Vec3 {
    (Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - Vec3::ONE) * h
}

/// Triangles of size 0.02–0.3 scattered in a cube of side 10, denser
/// towards the centre.
fn scene() -> Vec<Shape> {
    let mut s = Sampler::new(&[2024, 1]);
    let mut shapes = Vec::with_capacity(TRIANGLES);
    while shapes.len() < TRIANGLES {
        let c = point(&mut s, 5.0) * s.next_f32().sqrt();
        let size = 0.02 * 15f32.powf(s.next_f32());
        let p = [
            c + point(&mut s, size),
            c + point(&mut s, size),
            c + point(&mut s, size),
        ];
        let t = Shape::Triangle { p, n: None };
        if !t.is_degenerate() {
            shapes.push(t);
        }
    }
    shapes
}

/// Rays from random points inside the cube in random directions, and
/// shadow segments (`t_max` = 1) between random point pairs.
fn rays() -> (Vec<Ray>, Vec<Ray>) {
    let mut s = Sampler::new(&[2024, 2]);
    let closest = (0..RAYS)
        .map(|_| Ray::new(point(&mut s, 5.0), point(&mut s, 1.0).normalize_or(Vec3::Z)))
        .collect();
    let shadow = (0..RAYS)
        .map(|_| {
            let (a, b) = (point(&mut s, 5.0), point(&mut s, 5.0));
            Ray {
                origin: a,
                dir: b - a,
                t_max: 1.0,
            }
        })
        .collect();
    (closest, shadow)
}

fn bench(c: &mut Criterion) {
    let shapes = scene();
    let bvh = Bvh::build(&shapes);
    let (closest, shadow) = rays();
    let hits = closest
        .iter()
        .filter(|r| bvh.intersect(&shapes, r).is_some())
        .count();
    let occl = shadow.iter().filter(|r| bvh.occluded(&shapes, r)).count();
    eprintln!(
        "{} triangles, {} nodes, depth {}; {hits}/{RAYS} closest hits, {occl}/{RAYS} occluded",
        shapes.len(),
        bvh.node_count(),
        bvh.depth()
    );

    let mut g = c.benchmark_group("bvh_100k");
    g.throughput(Throughput::Elements(RAYS as u64));
    g.bench_function("closest_hit", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for r in &closest {
                if let Some(h) = bvh.intersect(&shapes, black_box(r)) {
                    n = n.wrapping_add(h.prim);
                }
            }
            n
        })
    });
    g.bench_function("any_hit", |b| {
        b.iter(|| {
            shadow
                .iter()
                .filter(|r| bvh.occluded(&shapes, black_box(r)))
                .count()
        })
    });
    g.finish();

    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10);
    g.bench_function("build_100k", |b| {
        b.iter_batched(|| shapes.clone(), |s| Bvh::build(&s), BatchSize::LargeInput)
    });
    g.finish();
}

// No plots: criterion's plotters backend panics (FontUnavailable) once
// plotters' `ab_glyph` feature is in the build (see DEPENDENCIES.md).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);

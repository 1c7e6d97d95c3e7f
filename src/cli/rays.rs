//! `mislab bench rays`: closest-hit throughput of the BVH alone, on rays
//! read from a file (format in `rayfile`), on one thread, so that the same
//! rays and triangles can be traced by another ray tracer (Embree, through
//! `benches/embree/`) and both the speed and the hits compared.
//!
//! - `--generate N` writes N rays with origins uniform in the scene's
//!   bounding box and isotropic unit directions (fixed seed);
//! - `--triangles FILE` writes the scene's triangles in shape order (the
//!   primitive ids of the hits are indices into it);
//! - otherwise the rays of `--rays` are traced (`--rounds` times, the
//!   fastest round reported), the hits written to `--out` and compared
//!   with another tracer's hits file by `--compare`.
//!
//! `--scene displaced-sphere:N` is a generated mesh of at least N
//! triangles: a latitude–longitude sphere with a smooth radial
//! displacement, so that large meshes need no scene file.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use mislab::geometry::{Aabb, Bvh, Ray, Shape};
use mislab::math::Vec3;
use mislab::rng::Sampler;
use mislab::sampling::uniform_sphere;

use super::rayfile::{self, HitRecord, MISS};

/// The sub-modes of `mislab bench` (none: the render benchmark).
#[derive(clap::Subcommand, Debug, Clone)]
pub enum BenchMode {
    /// Closest-hit throughput of the BVH on rays from a file (1 thread).
    Rays(RaysArgs),
}

/// Arguments of `mislab bench rays`.
#[derive(Args, Debug, Clone)]
pub struct RaysArgs {
    /// Built-in scene name, pbrt-v4 scene file, or `displaced-sphere:N`
    /// (a generated mesh of at least N triangles).
    #[arg(long)]
    pub scene: String,
    /// The ray file: read (and traced), or written with `--generate`.
    #[arg(long)]
    pub rays: Option<PathBuf>,
    /// Write N random rays inside the scene's bounds to `--rays` instead of tracing.
    #[arg(long)]
    pub generate: Option<usize>,
    /// Seed of `--generate`.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the scene's triangles (shape order) to this file.
    #[arg(long)]
    pub triangles: Option<PathBuf>,
    /// Write the closest hits (distance, primitive id per ray) to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Compare the hits with this hits file (e.g. Embree's).
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Trace all rays this many times; the fastest round is reported.
    #[arg(long, default_value_t = 1)]
    pub rounds: u32,
}

/// The shapes of `--scene` with their BVH and its build time in seconds.
fn load_shapes(spec: &str) -> Result<(Vec<Shape>, Bvh, f64)> {
    if let Some(n) = spec.strip_prefix("displaced-sphere:") {
        let n: usize = n
            .parse()
            .with_context(|| format!("--scene {spec}: N must be a triangle count"))?;
        let shapes = displaced_sphere(n);
        let start = Instant::now();
        let bvh = Bvh::build(&shapes);
        return Ok((shapes, bvh, start.elapsed().as_secs_f64()));
    }
    let start = Instant::now();
    let scene = mislab::scene::resolve(spec, None)?.load()?;
    // The scene's own BVH; its build time is part of the load.
    Ok((scene.shapes, scene.bvh, start.elapsed().as_secs_f64()))
}

/// Latitude–longitude sphere with `r(θ, φ) = 1 + 0.08 sin 7θ cos 5φ +
/// 0.03 sin(19θ + 3φ)`: `m` rings and `2m` segments, two triangles per
/// quad except one at each pole quad (which would be degenerate), i.e.
/// `4m² − 2m` triangles with the smallest `m` reaching `n`.
pub fn displaced_sphere(n: usize) -> Vec<Shape> {
    let mut m = 2usize;
    while 4 * m * m - 2 * m < n {
        m += 1;
    }
    let seg = 2 * m;
    let point = |ring: usize, s: usize| {
        let theta = std::f32::consts::PI * ring as f32 / m as f32;
        let phi = std::f32::consts::TAU * (s % seg) as f32 / seg as f32;
        let r = 1.0
            + 0.08 * (7.0 * theta).sin() * (5.0 * phi).cos()
            + 0.03 * (19.0 * theta + 3.0 * phi).sin();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        // Exact poles, so that the pole fans close.
        if ring == 0 || ring == m {
            return Vec3::new(0.0, 0.0, r * ct.signum());
        }
        Vec3::new(r * st * cp, r * st * sp, r * ct)
    };
    let mut shapes = Vec::with_capacity(4 * m * m);
    let tri = |p: [Vec3; 3]| Shape::Triangle { p, n: None };
    for ring in 0..m {
        for s in 0..seg {
            let (a, b) = (point(ring, s), point(ring, s + 1));
            let (c, d) = (point(ring + 1, s), point(ring + 1, s + 1));
            if ring != 0 {
                shapes.push(tri([a, c, b]));
            }
            if ring != m - 1 {
                shapes.push(tri([b, c, d]));
            }
        }
    }
    shapes
}

fn bounds(shapes: &[Shape]) -> Aabb {
    shapes.iter().fold(Aabb::EMPTY, |b, s| b.union(&s.bounds()))
}

/// `n` rays: origins uniform in `b`, directions uniform on the unit sphere.
pub fn random_rays(b: &Aabb, n: usize, seed: u64) -> Vec<Ray> {
    let mut s = Sampler::new(&[seed, 0x7261_7973]);
    let ext = b.max - b.min;
    (0..n)
        .map(|_| {
            let u = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32());
            Ray::new(b.min + ext * u, uniform_sphere(s.next_2d()))
        })
        .collect()
}

/// Agreement of two hit lists: rays whose hit/miss differ, rays whose
/// primitive differs, largest relative distance difference over rays
/// both hit.
#[derive(Debug, PartialEq)]
pub struct Agreement {
    pub rays: usize,
    pub hit_miss: usize,
    pub other_prim: usize,
    pub max_rel_dt: f64,
}

pub fn compare(a: &[HitRecord], b: &[HitRecord]) -> Agreement {
    let mut g = Agreement {
        rays: a.len(),
        hit_miss: 0,
        other_prim: 0,
        max_rel_dt: 0.0,
    };
    for (x, y) in a.iter().zip(b) {
        match ((x.prim == MISS), (y.prim == MISS)) {
            (true, true) => {}
            (false, false) => {
                g.other_prim += (x.prim != y.prim) as usize;
                let dt = (x.t as f64 - y.t as f64).abs() / (x.t.max(y.t) as f64).max(1e-30);
                g.max_rel_dt = g.max_rel_dt.max(dt);
            }
            _ => g.hit_miss += 1,
        }
    }
    g
}

/// CPU time of the calling thread in seconds (unaffected by time spent
/// descheduled on a loaded machine).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec to write to.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

pub fn run(args: &RaysArgs) -> Result<()> {
    let (shapes, bvh, build_s) = load_shapes(&args.scene)?;
    let spheres = shapes
        .iter()
        .filter(|s| matches!(s, Shape::Sphere { .. }))
        .count();
    let (nodes, blocks, bytes) = bvh.wide_stats();
    println!(
        "rays     {}: {} shapes ({spheres} spheres), BVH {nodes} {}-wide nodes, {blocks} leaf blocks, {:.1} MB (binary tree {} nodes, depth {}), {} traversal, load+build {build_s:.2} s",
        args.scene,
        shapes.len(),
        mislab::geometry::bvh::WIDTH,
        bytes as f64 / 1e6,
        bvh.node_count(),
        bvh.depth(),
        bvh.simd()
    );
    if let Some(path) = &args.triangles {
        if spheres > 0 {
            bail!("--triangles: the scene has {spheres} spheres; the file holds triangles only");
        }
        let tris: Vec<[Vec3; 3]> = shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Triangle { p, .. } => Some(*p),
                Shape::Sphere { .. } => None,
            })
            .collect();
        rayfile::write_triangles(path, &tris)?;
        println!("wrote    {} triangles to {}", tris.len(), path.display());
    }
    let Some(rays_path) = &args.rays else {
        if args.generate.is_some() {
            bail!("--generate needs --rays FILE to write to");
        }
        return Ok(());
    };
    if let Some(n) = args.generate {
        let rays = random_rays(&bounds(&shapes), n, args.seed);
        rayfile::write_rays(rays_path, &rays)?;
        println!(
            "wrote    {n} rays (seed {}) to {}",
            args.seed,
            rays_path.display()
        );
        return Ok(());
    }
    let rays = rayfile::read_rays(rays_path)?;
    let mut hits = vec![HitRecord::NONE; rays.len()];
    let mut best_s = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    for _ in 0..args.rounds.max(1) {
        let start = Instant::now();
        let cpu = thread_cpu_s();
        for (h, r) in hits.iter_mut().zip(&rays) {
            *h = match bvh.intersect(&shapes, r) {
                Some(x) => HitRecord {
                    t: x.t,
                    prim: x.prim,
                },
                None => HitRecord::NONE,
            };
        }
        best_s = best_s.min(start.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(thread_cpu_s() - cpu);
    }
    let n_hit = hits.iter().filter(|h| h.prim != MISS).count();
    let t_sum: f64 = hits
        .iter()
        .filter(|h| h.prim != MISS)
        .map(|h| h.t as f64)
        .sum();
    let id_sum: u64 = hits
        .iter()
        .filter(|h| h.prim != MISS)
        .map(|h| h.prim as u64)
        .sum();
    println!(
        "traced   {} rays on 1 thread: {:.3} M rays/s ({best_s:.3} s, fastest of {}); {n_hit} hits, sum t {t_sum:.6e}, sum ids {id_sum}; {:.3} M rays per CPU second",
        rays.len(),
        rays.len() as f64 / best_s.max(1e-12) * 1e-6,
        args.rounds.max(1),
        rays.len() as f64 / best_cpu.max(1e-12) * 1e-6,
    );
    if let Some(out) = &args.out {
        rayfile::write_hits(out, &hits)?;
    }
    if let Some(other) = &args.compare {
        let theirs = rayfile::read_hits(other)?;
        if theirs.len() != hits.len() {
            bail!(
                "{} holds {} hits for {} rays",
                other.display(),
                theirs.len(),
                hits.len()
            );
        }
        let g = compare(&hits, &theirs);
        println!(
            "compare  with {}: {} rays, {} hit/miss differ, {} other primitive, max relative Δt {:.2e}",
            other.display(),
            g.rays,
            g.hit_miss,
            g.other_prim,
            g.max_rel_dt
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displaced_sphere_is_closed_and_sized() {
        let shapes = displaced_sphere(10_000);
        assert!(
            shapes.len() >= 10_000 && shapes.len() < 10_500,
            "{}",
            shapes.len()
        );
        assert!(shapes.iter().all(|s| !s.is_degenerate()));
        // Rays from the centre must all hit (no cracks at the seam or poles).
        let bvh = Bvh::build(&shapes);
        let rays = random_rays(
            &Aabb {
                min: Vec3::ZERO,
                max: Vec3::ZERO,
            },
            2000,
            3,
        );
        let misses = rays
            .iter()
            .filter(|r| bvh.intersect(&shapes, r).is_none())
            .count();
        assert_eq!(misses, 0);
    }

    #[test]
    fn compare_counts_each_kind_of_disagreement() {
        let h = |t: f32, prim: u32| HitRecord { t, prim };
        let a = [h(1.0, 3), h(2.0, 4), HitRecord::NONE, h(5.0, 1)];
        let b = [h(1.0, 3), h(2.0, 5), h(1.0, 1), h(5.5, 1)];
        let g = compare(&a, &b);
        assert_eq!((g.rays, g.hit_miss, g.other_prim), (4, 1, 1));
        assert!((g.max_rel_dt - 0.5 / 5.5).abs() < 1e-12);
        assert_eq!(compare(&a, &a).max_rel_dt, 0.0);
    }
}

//! Geometry: rays, the two shape kinds (triangles, analytic spheres) behind
//! one intersection interface, and the BVH over them.
//!
//! Self-intersection: a ray leaving a surface starts at
//! [`offset_ray_origin`], i.e. the hit point pushed along the geometric
//! normal by an amount scaled to the magnitude of its coordinates.

pub mod bvh;
pub mod shape;

pub use bvh::Bvh;
pub use shape::{Aabb, Shape};

use crate::math::Vec3;

/// A ray `origin + t·dir`, `t ∈ (0, t_max)`; `dir` need not be unit.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_max: f32,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        Ray {
            origin,
            dir,
            t_max: f32::INFINITY,
        }
    }
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// What traversal returns: the distance, the primitive index (into the
/// scene's shape list) and the shape's own surface parameters (barycentrics
/// `b1, b2` for triangles; unused for spheres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    pub b1: f32,
    pub b2: f32,
}

/// A point on a surface with both normals (unit). `ng` is the geometric
/// normal: for triangles the winding normal (flipped to the side of the
/// shading normal when shading normals exist), for spheres outward. `ns`
/// is the shading normal (equal to `ng` without shading normals).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub p: Vec3,
    pub ng: Vec3,
    pub ns: Vec3,
}

/// Ray origin for leaving the surface at `p` with geometric normal `ng`
/// in direction `dir`: `p` offset along ±`ng` (the side of `dir`) by an
/// epsilon proportional to the largest coordinate magnitude of `p`.
#[inline]
pub fn offset_ray_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let eps = 1e-4 * (1.0 + p.abs().max_element());
    if dir.dot(ng) >= 0.0 {
        p + ng * eps
    } else {
        p - ng * eps
    }
}

/// The ray from `a` (normal `na`) to `b` (normal `nb`), both offset, with
/// `t_max` just short of `b`: a shadow ray for a visibility test.
#[inline]
pub fn shadow_ray(a: Vec3, na: Vec3, b: Vec3, nb: Vec3) -> Ray {
    let d0 = b - a;
    let o = offset_ray_origin(a, na, d0);
    let target = offset_ray_origin(b, nb, -d0);
    Ray {
        origin: o,
        dir: target - o,
        t_max: 1.0 - 1e-4,
    }
}

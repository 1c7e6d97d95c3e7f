//! The two shape kinds: triangles (optional per-vertex shading normals)
//! and analytic spheres, behind one interface: bounds, ray intersection,
//! surface point at a hit, area, uniform area sampling.

use super::{Hit, Ray, SurfacePoint};
use crate::math::{Vec2, Vec3};

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    pub fn grow(&self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn surface_area(&self) -> f32 {
        let d = (self.max - self.min).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Vertices `p`, optional shading normals `n` (unit, per vertex).
    Triangle {
        p: [Vec3; 3],
        n: Option<[Vec3; 3]>,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

impl Shape {
    pub fn bounds(&self) -> Aabb {
        todo!("geometry helper")
    }

    /// Closest intersection with `t ∈ (0, ray.t_max)`; `prim` of the
    /// returned hit is left 0 (the BVH fills it in).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let _ = ray;
        todo!("geometry helper")
    }

    /// The surface point of a hit returned by `intersect` for `ray`.
    pub fn surface_point(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        let _ = (ray, hit);
        todo!("geometry helper")
    }

    pub fn area(&self) -> f32 {
        todo!("geometry helper")
    }

    /// A point uniformly distributed by area (density 1/area) from `u ∈ [0,1)²`.
    pub fn sample_uniform(&self, u: Vec2) -> SurfacePoint {
        let _ = u;
        todo!("geometry helper")
    }

    /// True for a triangle whose area is zero or not finite (skipped at load).
    pub fn is_degenerate(&self) -> bool {
        todo!("geometry helper")
    }
}

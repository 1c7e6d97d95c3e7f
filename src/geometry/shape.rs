//! The two shape kinds: triangles (optional per-vertex shading normals)
//! and analytic spheres, behind one interface: bounds, ray intersection,
//! surface point at a hit, area, uniform area sampling.
//!
//! Intersection routines (shared with the BVH, so that BVH and brute-force
//! hits are bit-identical):
//! - triangles: the watertight test of Woop, Benthin and Wald (JCGT 2013):
//!   the ray is mapped by a per-ray translation, axis permutation and shear
//!   onto +z through the origin, the triangle's 2D edge functions are
//!   evaluated in f32 and re-evaluated in f64 when one is exactly zero, so
//!   a ray through a shared edge or vertex hits at least one triangle;
//!   no back-face culling.
//! - spheres: the quadratic of Ray Tracing Gems ch. 7 (Haines et al.),
//!   evaluated in f64: discriminant `b² − ac = a(r² − |f − (f·d/a) d|²)`
//!   and the stable root pair `c/q`, `q/a` with `q = −(b + sign(b)√Δ)`,
//!   so rays starting just off the surface (see `offset_ray_origin`) leave
//!   it cleanly both outward and inward.

use super::{Hit, Ray, SurfacePoint};
use crate::math::{Vec2, Vec3, PI};
use crate::sampling::{uniform_sphere, uniform_triangle};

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

/// Per-ray constants of the watertight triangle test: origin, the axis
/// permutation `(kx, ky, kz)` with `kz` the dominant direction axis, and
/// the shear `(−d_kx/d_kz, −d_ky/d_kz, 1/d_kz)` (stored without the signs).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TriRay {
    pub(crate) org: Vec3,
    pub(crate) k: [usize; 3],
    pub(crate) s: [f32; 3],
}

impl TriRay {
    /// `None` for a zero or non-finite direction or origin (no hit possible).
    #[inline(always)]
    pub(crate) fn new(ray: &Ray) -> Option<TriRay> {
        let d = ray.dir;
        if !d.is_finite() || !ray.origin.is_finite() {
            return None;
        }
        let a = d.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let kx = if kz == 2 { 0 } else { kz + 1 };
        let ky = if kx == 2 { 0 } else { kx + 1 };
        let dz = d[kz];
        if dz == 0.0 {
            return None;
        }
        let inv = 1.0 / dz;
        Some(TriRay {
            org: ray.origin,
            k: [kx, ky, kz],
            s: [d[kx] * inv, d[ky] * inv, inv],
        })
    }
}

/// Watertight ray/triangle test (Woop–Benthin–Wald 2013). Returns
/// `(t, b1, b2)` for `t ∈ (0, t_max)`, the barycentrics being the weights
/// of `p[1]` and `p[2]`.
#[inline(always)]
pub(crate) fn intersect_triangle(r: &TriRay, p: &[Vec3; 3], t_max: f32) -> Option<(f32, f32, f32)> {
    let [kx, ky, kz] = r.k;
    let [sx, sy, sz] = r.s;
    let a = (p[0] - r.org).to_array();
    let b = (p[1] - r.org).to_array();
    let c = (p[2] - r.org).to_array();
    // Shear so that the ray becomes the +z axis through the origin.
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    // Edge functions: u weights p0, v weights p1, w weights p2.
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz]);
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    Some((t, v * inv_det, w * inv_det))
}

/// Ray/sphere test of Ray Tracing Gems ch. 7, in f64: with `f = o − c`,
/// `a = d·d`, `b = f·d`, `c = f·f − r²`, the discriminant
/// `Δ = a(r² − |f − (b/a) d|²)` and the roots `c/q`, `q/a`,
/// `q = −(b + sign(b)√Δ)`. Returns the smallest root in `(0, t_max)`.
/// Always inlined: the BVH's sphere blocks call it per lane, and a call
/// costs as much as the setup around it.
#[inline(always)]
pub(crate) fn intersect_sphere(center: Vec3, radius: f32, ray: &Ray, t_max: f32) -> Option<f32> {
    let d = ray.dir.as_dvec3();
    let f = ray.origin.as_dvec3() - center.as_dvec3();
    let a = d.length_squared();
    if !(a > 0.0 && a.is_finite()) {
        return None;
    }
    let b = f.dot(d);
    let r2 = radius as f64 * radius as f64;
    let c = f.length_squared() - r2;
    let l = f - d * (b / a);
    let disc = a * (r2 - l.length_squared());
    if !(disc >= 0.0) {
        return None;
    }
    let q = -(b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return None;
    }
    let (r0, r1) = (c / q, q / a);
    let (t0, t1) = if r0 <= r1 { (r0, r1) } else { (r1, r0) };
    let t_max = t_max as f64;
    let t = if t0 > 0.0 && t0 < t_max {
        t0
    } else if t1 > 0.0 && t1 < t_max {
        t1
    } else {
        return None;
    };
    let t32 = t as f32;
    // Rounding to f32 must not leave the open interval (0, t_max).
    (t32 > 0.0 && (t32 as f64) < t_max).then_some(t32)
}

/// Surface point of a triangle at barycentrics `(b0, b1, b2)`: position
/// `Σ bᵢ pᵢ`; geometric normal `normalize((p1 − p0) × (p2 − p0))`, flipped to
/// the side of the shading normal `normalize(Σ bᵢ nᵢ)` when shading
/// normals exist (without them, or if their interpolation vanishes,
/// `ns = ng`).
fn triangle_point(p: &[Vec3; 3], n: &Option<[Vec3; 3]>, b: [f32; 3]) -> SurfacePoint {
    triangle_point_with(p, n, winding_normal(p), b)
}

/// The unit winding normal `normalize((p1 − p0) × (p2 − p0))` of a
/// triangle (`Vec3::Z` if it cannot be normalized).
#[inline]
fn winding_normal(p: &[Vec3; 3]) -> Vec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Z)
}

/// [`triangle_point`] with the winding normal `ng` (= `winding_normal(p)`)
/// at hand.
#[inline]
fn triangle_point_with(
    p: &[Vec3; 3],
    n: &Option<[Vec3; 3]>,
    ng: Vec3,
    b: [f32; 3],
) -> SurfacePoint {
    let pos = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
    let ns = n.and_then(|n| (n[0] * b[0] + n[1] * b[1] + n[2] * b[2]).try_normalize());
    match ns {
        Some(ns) => {
            let ng = if ng.dot(ns) < 0.0 { -ng } else { ng };
            SurfacePoint { p: pos, ng, ns }
        }
        None => SurfacePoint { p: pos, ng, ns: ng },
    }
}

/// Surface point of a sphere in the direction `w` from the centre (any
/// length): the point projected exactly onto the sphere, outward normal.
fn sphere_point(center: Vec3, radius: f32, w: Vec3) -> SurfacePoint {
    let n = w.normalize_or(Vec3::Z);
    SurfacePoint {
        p: center + n * radius.abs(),
        ng: n,
        ns: n,
    }
}

impl Shape {
    pub fn bounds(&self) -> Aabb {
        match self {
            Shape::Triangle { p, .. } => Aabb {
                min: p[0].min(p[1]).min(p[2]),
                max: p[0].max(p[1]).max(p[2]),
            },
            Shape::Sphere { center, radius } => {
                let r = Vec3::splat(radius.abs());
                Aabb {
                    min: *center - r,
                    max: *center + r,
                }
            }
        }
    }

    /// Closest intersection with `t ∈ (0, ray.t_max)`; `prim` of the
    /// returned hit is left 0 (the BVH fills it in).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !(ray.t_max > 0.0) {
            return None;
        }
        match self {
            Shape::Triangle { p, .. } => {
                let tr = TriRay::new(ray)?;
                let (t, b1, b2) = intersect_triangle(&tr, p, ray.t_max)?;
                Some(Hit { t, prim: 0, b1, b2 })
            }
            Shape::Sphere { center, radius } => {
                let t = intersect_sphere(*center, *radius, ray, ray.t_max)?;
                Some(Hit {
                    t,
                    prim: 0,
                    b1: 0.0,
                    b2: 0.0,
                })
            }
        }
    }

    /// The surface point of a hit returned by `intersect` for `ray`.
    /// Triangles: position from the barycentrics (not from `t`); spheres:
    /// `ray.at(t)` projected back onto the sphere.
    pub fn surface_point(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        self.surface_point_with(ray, hit, self.winding_normal())
    }

    /// The unit winding normal of a triangle, the `ng` of its surface
    /// points before the flip to the shading side (`Vec3::Z` if it cannot
    /// be normalized); zero for a sphere. A scene keeps it per primitive
    /// for [`Shape::surface_point_with`].
    pub fn winding_normal(&self) -> Vec3 {
        match self {
            Shape::Triangle { p, .. } => winding_normal(p),
            Shape::Sphere { .. } => Vec3::ZERO,
        }
    }

    /// [`Shape::surface_point`] with the shape's
    /// [`Shape::winding_normal`] `winding` at hand (the same bits; unused
    /// for a sphere): a triangle's hit then skips a cross product and a
    /// normalization.
    #[inline]
    pub fn surface_point_with(&self, ray: &Ray, hit: &Hit, winding: Vec3) -> SurfacePoint {
        match self {
            Shape::Triangle { p, n } => {
                triangle_point_with(p, n, winding, [1.0 - hit.b1 - hit.b2, hit.b1, hit.b2])
            }
            Shape::Sphere { center, radius } => {
                sphere_point(*center, *radius, ray.at(hit.t) - *center)
            }
        }
    }

    /// Triangle: `|e1 × e2| / 2`; sphere: `4πr²`.
    pub fn area(&self) -> f32 {
        match self {
            Shape::Triangle { p, .. } => 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length(),
            Shape::Sphere { radius, .. } => 4.0 * PI * radius * radius,
        }
    }

    /// A point uniformly distributed by area (density 1/area) from `u ∈ [0,1)²`.
    /// Triangle: barycentrics from [`uniform_triangle`]; sphere: the
    /// direction from the centre from [`uniform_sphere`].
    pub fn sample_uniform(&self, u: Vec2) -> SurfacePoint {
        match self {
            Shape::Triangle { p, n } => {
                let (b0, b1) = uniform_triangle(u);
                triangle_point(p, n, [b0, b1, (1.0 - b0 - b1).max(0.0)])
            }
            Shape::Sphere { center, radius } => sphere_point(*center, *radius, uniform_sphere(u)),
        }
    }

    /// True for a triangle whose area is zero or not finite (skipped at
    /// load), or whose winding normal cannot be normalized; for a sphere,
    /// a radius that is not positive and finite or a non-finite centre.
    pub fn is_degenerate(&self) -> bool {
        match self {
            Shape::Triangle { p, .. } => {
                let a = self.area();
                !(a > 0.0 && a.is_finite())
                    || p.iter().any(|v| !v.is_finite())
                    || (p[1] - p[0]).cross(p[2] - p[0]).try_normalize().is_none()
            }
            Shape::Sphere { center, radius } => {
                !(*radius > 0.0 && radius.is_finite())
                    || !center.is_finite()
                    || !self.area().is_finite()
            }
        }
    }
}

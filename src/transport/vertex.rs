//! Path vertices and the density conversions the MIS weights need.
//!
//! A vertex stores what the strategies need: position, both normals, the
//! direction back along its own subpath, the subpath weight `beta`, and
//! its two area densities: `pdf_fwd`, the density with which its own walk
//! produced it, and `pdf_rev`, the density with which the *other* walk
//! would have produced it (known once the vertex after it is sampled; the
//! strategies recompute it for the vertices next to a connection). Both
//! include the Russian-roulette continuation probability P_j of the vertex
//! that sampled it (docs/notation.md#path-densities).

use crate::camera::Camera;
use crate::material::Bsdf;
use crate::math::{max_channel, Frame, Rgb, Vec2, Vec3};
use crate::scene::Scene;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// y_0, a point on the lens.
    Lens,
    /// x_0, a point sampled on emitter `Vertex::light` with p(y) = L(y)/L;
    /// for the environment light (`light::infinite`) the vertex at
    /// infinity, `ng` = `ns` = its direction d (from the scene towards the
    /// light): x_0 of a light walk, or the last vertex of an eye walk that
    /// escaped.
    Light,
    /// A scattering vertex on a surface of material `material`.
    Surface { material: u32 },
}

#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    pub kind: Kind,
    pub p: Vec3,
    /// Geometric normal (the lens: `forward`; an emitter: its normal).
    pub ng: Vec3,
    /// Shading normal.
    pub ns: Vec3,
    /// Unit direction towards the previous vertex of its own subpath.
    pub wo: Vec3,
    /// Subpath weight: the product of f·cos/(p·P) up to this vertex, with
    /// the endpoint factor (1/p(y) for x_0; 1 for the eye side, see
    /// `camera`).
    pub beta: Rgb,
    /// The emitter this vertex lies on (a Light vertex's own; a Surface
    /// vertex's if it emits), or `scene::NO_LIGHT`.
    pub light: u32,
    /// The walk scattered here with a delta lobe.
    pub delta: bool,
    /// Discrete probability of that delta lobe (its density stand-in).
    pub delta_prob: f32,
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    /// Surface vertices: the continuation probability P_j for the arrival
    /// direction `wo` (`continuation` of the material at the local `wo`),
    /// computed once by the walk; unused (0) for Lens and Light vertices.
    pub cont: f32,
    /// S_{k−1} of this vertex v_k, the ratio sum of the recursive
    /// balance/power weights (`recursive`: Georgiev's dVC): Σ_{c=0}^{k−2}
    /// valid_c Π_{l=c}^{k−2} (pdf_rev/pdf_fwd of v_l)^β over its own subpath; 0
    /// for k < 2 and when the estimator has no recursive form.
    pub ratio_sum: f64,
    /// Surface coordinates (u, v) of a Surface vertex, for textured
    /// materials (`Scene::bsdf`); zero elsewhere.
    pub uv: Vec2,
}

/// The lecture's continuation probability P_j = min(1, max_c albedo_c(wo)).
#[inline]
pub fn continuation(bsdf: &dyn Bsdf, wo_local: Vec3) -> f32 {
    max_channel(bsdf.albedo(wo_local)).clamp(0.0, 1.0)
}

/// |cos| at a vertex for area conversions: geometric normal (`forward`
/// for the lens).
#[inline]
pub fn cos_at(v_ng: Vec3, w: Vec3) -> f32 {
    v_ng.dot(w).abs()
}

/// Area density with which vertex `v`, reached by a walk arriving along
/// `arrival` (unit, pointing away from `v` towards where that walk came
/// from), samples the point `target` (normal `target_ng`): the solid-angle
/// density of the direction times P_j (Surface vertices) times
/// |cos θ_target| / d². For a Light vertex the emission density, for the
/// Lens the (whole-image) camera direction density; `arrival` is then unused.
pub fn pdf_area(scene: &Scene, v: &Vertex, arrival: Vec3, target: Vec3, target_ng: Vec3) -> f64 {
    pdf_area_with(
        scene,
        v,
        || {
            let frame = Frame::from_normal(v.ns);
            (frame, frame.to_local(arrival))
        },
        None,
        target,
        target_ng,
    )
}

/// [`pdf_area`] for the walk's own arrival direction `v.wo`, with the
/// continuation probability P_j taken from `v.cont` (the same number the
/// walk computed from the same inputs, so the result is bit-identical).
#[inline]
pub fn pdf_area_own(scene: &Scene, v: &Vertex, target: Vec3, target_ng: Vec3) -> f64 {
    pdf_area_with(
        scene,
        v,
        || {
            let frame = Frame::from_normal(v.ns);
            (frame, frame.to_local(v.wo))
        },
        Some(v.cont),
        target,
        target_ng,
    )
}

/// [`pdf_area`] (`cont` = None) or [`pdf_area_own`] (`cont` = `Some(v.cont)`)
/// with the shading frame `frame` = `Frame::from_normal(v.ns)` and the
/// local arrival direction `arrival_local` = `frame.to_local(arrival)`
/// already at hand (bit-identical results; both unused unless `v` is a
/// Surface vertex).
#[inline]
pub fn pdf_area_framed(
    scene: &Scene,
    v: &Vertex,
    frame: &Frame,
    arrival_local: Vec3,
    cont: Option<f32>,
    target: Vec3,
    target_ng: Vec3,
) -> f64 {
    pdf_area_with(
        scene,
        v,
        || (*frame, arrival_local),
        cont,
        target,
        target_ng,
    )
}

#[inline(always)]
fn pdf_area_with(
    scene: &Scene,
    v: &Vertex,
    local: impl FnOnce() -> (Frame, Vec3),
    cont: Option<f32>,
    target: Vec3,
    target_ng: Vec3,
) -> f64 {
    if v.kind == Kind::Light {
        if let Some(e) = scene.lights.env_of(v.light) {
            // parallel rays from the disc: |cos θ|/(πr²), no 1/d²
            return e.pdf_first_hit(target_ng, v.ng);
        }
    }
    let d = target - v.p;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return 0.0;
    }
    let w = d / d2.sqrt();
    let pdf_dir = pdf_dir_with(scene, v, local, cont, w);
    pdf_dir * cos_at(target_ng, w) as f64 / d2 as f64
}

/// The solid-angle density (times P_j at a Surface vertex) with which `v`
/// samples the unit direction `w`.
#[inline(always)]
fn pdf_dir_with(
    scene: &Scene,
    v: &Vertex,
    local: impl FnOnce() -> (Frame, Vec3),
    cont: Option<f32>,
    w: Vec3,
) -> f64 {
    match v.kind {
        Kind::Lens => lens_pdf_dir(&scene.camera, v.ng, w),
        Kind::Light => scene.lights.pdf_direction(v.light, v.ng, w) as f64,
        Kind::Surface { material } => {
            let bsdf = &*scene.bsdf(material, v.uv);
            let (frame, a) = local();
            let pd = if v.delta {
                v.delta_prob
            } else {
                bsdf.pdf(a, frame.to_local(w))
            };
            let p_cont = cont.unwrap_or_else(|| continuation(bsdf, a));
            pd as f64 * p_cont as f64
        }
    }
}

/// Is `v` the vertex at infinity of the environment light (`light::infinite`)?
#[inline]
pub fn at_infinity(scene: &Scene, v: &Vertex) -> bool {
    v.kind == Kind::Light && scene.lights.is_infinite(v.light)
}

/// The density with which `v`, reached along `arrival`, samples the
/// environment's vertex at infinity in direction `d` (unit, from `v`
/// towards the light): the solid-angle density of d times P_j, without
/// a geometric factor (docs/notation.md#the-environment-light). For the
/// lens the camera's direction density.
pub fn pdf_to_infinity(scene: &Scene, v: &Vertex, arrival: Vec3, d: Vec3) -> f64 {
    pdf_dir_with(
        scene,
        v,
        || {
            let frame = Frame::from_normal(v.ns);
            (frame, frame.to_local(arrival))
        },
        None,
        d,
    )
}

/// [`pdf_to_infinity`] with the frame and local arrival at hand and P_j
/// `cont` (as [`pdf_area_framed`]).
#[inline]
pub fn pdf_to_infinity_framed(
    scene: &Scene,
    v: &Vertex,
    frame: &Frame,
    arrival_local: Vec3,
    cont: Option<f32>,
    d: Vec3,
) -> f64 {
    pdf_dir_with(scene, v, || (*frame, arrival_local), cont, d)
}

/// The density with which `v`, reached along `arrival`, samples vertex
/// `target`: [`pdf_area`], or [`pdf_to_infinity`] when `target` is the
/// environment's vertex at infinity (its `ng` is its direction).
pub fn pdf_towards(scene: &Scene, v: &Vertex, arrival: Vec3, target: &Vertex) -> f64 {
    if at_infinity(scene, target) {
        pdf_to_infinity(scene, v, arrival, target.ng)
    } else {
        pdf_area(scene, v, arrival, target.p, target.ng)
    }
}

fn lens_pdf_dir(camera: &Camera, forward: Vec3, w: Vec3) -> f64 {
    let c = forward.dot(w);
    if c <= 0.0 {
        0.0
    } else {
        camera.pdf_direction(c) as f64
    }
}

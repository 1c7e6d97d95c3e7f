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
use crate::light::infinite::EnvLight;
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
    /// Surface vertices: the shading frame `Frame::from_normal(ns)` and
    /// `wo` in it, computed once by the walk (every density and
    /// connection at this vertex uses the same numbers); unused
    /// (`Frame::IDENTITY`, zero) for Lens and Light vertices.
    pub frame: Frame,
    pub wo_local: Vec3,
    /// Surface vertices: the edge back to the previous vertex of its own
    /// subpath ([`BackEdge`]).
    pub back: BackEdge,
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
    continuation_of(bsdf.albedo(wo_local))
}

/// P_j from the directional albedo.
#[inline]
fn continuation_of(albedo: Rgb) -> f32 {
    max_channel(albedo).clamp(0.0, 1.0)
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
        || (v.frame, v.frame.to_local(arrival)),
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
        || (v.frame, v.wo_local),
        Some(v.cont),
        target,
        target_ng,
    )
}

/// [`pdf_area`] (`cont` = None) or [`pdf_area_own`] (`cont` = `Some(v.cont)`)
/// with the shading frame `frame` (= `v.frame`) and the local arrival
/// direction `arrival_local` = `frame.to_local(arrival)` at hand
/// (bit-identical results; both unused unless `v` is a Surface vertex).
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

/// The direction density part of [`pdf_area_own`]: the solid-angle
/// density (P_j included) with which `v` samples the unit direction `w`,
/// for a connection that has the edge's direction at hand.
#[inline]
pub fn pdf_dir_own(scene: &Scene, v: &Vertex, w: Vec3) -> f64 {
    pdf_dir_with(scene, v, || (v.frame, v.wo_local), Some(v.cont), w)
}

/// The edge from a Surface vertex back to the previous vertex of its own
/// subpath, as [`pdf_area`] computes it from the two positions: the unit
/// direction in the vertex's shading frame, |cos| at the previous vertex
/// and the squared distance; for a previous vertex at infinity (the
/// environment) its direction d with |cos| = d² = 1, as
/// [`pdf_to_infinity`] has no geometric factor. The walk stores it with
/// the vertex ([`forward_edge`]), so that the densities towards the
/// previous vertex (pdf← of that vertex, for every connection and the
/// walk's next step) do not normalise the same edge again. Zero for the
/// endpoints.
#[derive(Clone, Copy, Debug, Default)]
pub struct BackEdge {
    pub local: Vec3,
    pub cos: f32,
    pub d2: f32,
}

/// `pdf_towards(scene, v, arrival, prev)` for the previous vertex `prev`
/// of `v`'s own subpath, from `v.back` (bit-identical), with the arrival
/// direction in `v`'s shading frame. Only for Surface vertices. Always
/// inlined (`#[inline]` was not taken): called for every connection and
/// walk step, its call cost a fifth of its work.
#[inline(always)]
pub fn pdf_area_back(scene: &Scene, v: &Vertex, arrival_local: Vec3) -> f64 {
    let Kind::Surface { material } = v.kind else {
        unreachable!("only surface vertices have a back edge to weigh");
    };
    let b = &v.back;
    if b.d2 <= 0.0 {
        return 0.0;
    }
    let bsdf = &*scene.bsdf(material, v.uv);
    let pdf = surface_pdf_dir(bsdf, v, arrival_local, None, || b.local);
    area_density(pdf, b.cos, b.d2)
}

/// The walk's step from `v` to a new vertex at `target` (normal
/// `target_ng`, shading frame `frame`): `pdf_area_own(scene, v, target,
/// target_ng)` and the new vertex's [`BackEdge`] towards `v`, from one
/// direction (the reverse edge's direction is exactly its negation).
#[inline]
pub fn forward_edge(
    scene: &Scene,
    v: &Vertex,
    target: Vec3,
    target_ng: Vec3,
    frame: &Frame,
) -> (f64, BackEdge) {
    if let Some(e) = env_at(scene, v) {
        let back = BackEdge {
            local: frame.to_local(v.ng),
            cos: 1.0,
            d2: 1.0,
        };
        return (e.pdf_first_hit(target_ng, v.ng), back);
    }
    let Some((w, d2)) = edge(v.p, target) else {
        return (0.0, BackEdge::default());
    };
    let pdf = pdf_dir_own(scene, v, w);
    let back = BackEdge {
        local: frame.to_local(-w),
        cos: cos_at(v.ng, -w),
        d2,
    };
    (area_density(pdf, cos_at(target_ng, w), d2), back)
}

/// The environment light of `v` when `v` is its vertex at infinity.
#[inline(always)]
fn env_at<'a>(scene: &'a Scene, v: &Vertex) -> Option<&'a EnvLight> {
    if v.kind == Kind::Light {
        scene.lights.env_of(v.light)
    } else {
        None
    }
}

/// The unit direction d/|d| from `from` to `to` and |d|², or None when
/// |d|² ≤ 0.
#[inline(always)]
fn edge(from: Vec3, to: Vec3) -> Option<(Vec3, f32)> {
    let d = to - from;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return None;
    }
    Some((d / d2.sqrt(), d2))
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
    if let Some(e) = env_at(scene, v) {
        // parallel rays from the disc: |cos θ|/(πr²), no 1/d²
        return e.pdf_first_hit(target_ng, v.ng);
    }
    let Some((w, d2)) = edge(v.p, target) else {
        return 0.0;
    };
    let pdf_dir = pdf_dir_with(scene, v, local, cont, w);
    area_density(pdf_dir, cos_at(target_ng, w), d2)
}

/// The solid-angle density (times P_j at a Surface vertex) with which `v`
/// samples the unit direction `w`; `local()` gives the shading frame and
/// the local arrival direction (Surface vertices; P_j from `cont` when
/// given).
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
            surface_pdf_dir(bsdf, v, a, cont, || frame.to_local(w))
        }
    }
}

/// [`pdf_dir_with`] of a Surface vertex: p_j(a → w)·P_j(a) (a delta
/// vertex: its lobe's probability), with `w` in the shading frame.
#[inline(always)]
fn surface_pdf_dir(
    bsdf: &dyn Bsdf,
    v: &Vertex,
    a: Vec3,
    cont: Option<f32>,
    w_local: impl FnOnce() -> Vec3,
) -> f64 {
    let (pd, p_cont) = match (v.delta, cont) {
        (true, c) => (v.delta_prob, c.unwrap_or_else(|| continuation(bsdf, a))),
        (false, Some(c)) => (bsdf.pdf(a, w_local()), c),
        // the density and P_j of one arrival direction in one call
        (false, None) => {
            let (pd, albedo) = bsdf.pdf_albedo(a, w_local());
            (pd, continuation_of(albedo))
        }
    };
    pd as f64 * p_cont as f64
}

/// The last step of [`pdf_area`]: a direction density `pdf_dir` (P_j
/// included) towards a target at squared distance `d2` with |cos θ_target|
/// = `cos`, as an area density pdf_dir·|cos θ_target|/d². A connection
/// that already has its end's density uses it directly (the same
/// operations, so the same bits as `pdf_area`).
#[inline(always)]
pub fn area_density(pdf_dir: f64, cos: f32, d2: f32) -> f64 {
    pdf_dir * cos as f64 / d2 as f64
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
    pdf_dir_with(scene, v, || (v.frame, v.frame.to_local(arrival)), None, d)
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

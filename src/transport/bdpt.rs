//! Bidirectional path tracing, one pixel sample, top to bottom: the light
//! subpath x_0..x_{k*}, the eye subpath y_0..y_k, then every strategy
//! C_{i,j} the estimator (or the pyramid) needs, each with its unweighted
//! contribution and its weight (docs/notation.md#subpaths-and-strategies,
//! #contributions-of-the-strategies).
//!
//! Both walks use the lecture's subcritical sampling: at a surface vertex
//! the walk continues with probability P_j = min(1, max_c albedo_c(wo))
//! and samples a direction with the material's density p_j; the weight
//! f·|cos|/(p_j·P_j) is carried in `beta` (it is exactly albedo/P_j for a
//! Lambertian). Emission starts with throughput 1/p(y) and a
//! cosine-weighted direction; the eye subpath starts with 1/p(y_0) = A_pe
//! at the lens, so that with pixel importance sampling (see `camera`) its
//! throughput at y_1 is exactly 1. Rays leave the lens from y_0 itself (it
//! is no surface) and surfaces along their offset normal. The lens is a transparent
//! sensor: a light-walk ray that crosses it from the front records
//! C_{i,−1} and goes on, so that eye-side and light-side strategies see
//! the same scene.

use crate::material::Mode;
use crate::math::{Frame, Rgb, Vec2, Vec3};
use crate::rng::Sampler;
use crate::scene::NO_LIGHT;

#[cfg(feature = "negative-controls")]
pub use super::defect::Defect;
use super::mis::PathDensities;
pub use super::plan::{Plan, Sink};
use super::recursive::{self, step, Heuristic};
use super::strategy::Strategy;
use super::tape::HitTape;
use super::vertex::{
    area_density, at_infinity, cos_at, pdf_area_back, pdf_area_own, pdf_dir_own, pdf_towards,
    BackEdge, Kind, Vertex,
};
use super::walk::{shading_correction, walk, LensHit, WalkSpec};

mod emit;
mod env;
use emit::{emit, Contribution};

/// Reusable buffers of one worker.
#[derive(Default)]
pub struct Scratch {
    light: Vec<Vertex>,
    eye: Vec<Vertex>,
    lens_hits: Vec<LensHit>,
    mis: Densities,
    /// The light walks' hit tape (off unless the tile-major pyramid sets it).
    tape: HitTape,
}

impl Scratch {
    /// The light walks' hit tape (`tape`).
    pub fn tape(&mut self) -> &mut HitTape {
        &mut self.tape
    }
}

/// The per-vertex densities of the path of one contribution, z_0..z_{n−1},
/// and buffers for the generic weight rules (p_s and producibility).
#[derive(Default)]
struct Densities {
    path: PathDensities,
    p: Vec<f64>,
    ok: Vec<bool>,
    /// The pixel of the current sample (pilot-based rules weigh per pixel).
    pixel: u32,
}

/// Which strategies of a pixel sample `sample_pixel_part` evaluates.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Part {
    /// Every needed strategy (`sample_pixel`).
    All,
    /// Only the splatted strategies C[i,0] and C[i,−1]: the light walk and
    /// y_0, no eye walk. Its rays are the light walk's and C[i,0]'s.
    Splats,
    /// Every strategy but the splatted ones: both walks (the light walk
    /// again, the same vertices from the same random numbers, its rays not
    /// counted: `Splats` counted them).
    Rest,
}

/// One pixel sample: both walks and all needed strategies. Returns the
/// number of rays traced.
pub fn sample_pixel(
    plan: &Plan,
    sampler: &mut Sampler,
    px: u32,
    py: u32,
    sc: &mut Scratch,
    sink: &mut impl Sink,
) -> u64 {
    sample_pixel_part(plan, sampler, px, py, sc, sink, Part::All)
}

/// `sample_pixel` restricted to `part`. The light walk comes first and
/// consumes the same random numbers in every part, and y_0 is sampled
/// right after it, so `Splats` and `Rest` together make exactly the
/// contributions of `All` (with the splats in the same order), and their
/// rays add up to its rays.
pub fn sample_pixel_part(
    plan: &Plan,
    sampler: &mut Sampler,
    px: u32,
    py: u32,
    sc: &mut Scratch,
    sink: &mut impl Sink,
    part: Part,
) -> u64 {
    let scene = plan.scene;
    let camera = &scene.camera;
    let mut rays = 0;
    sc.light.clear();
    sc.eye.clear();
    sc.lens_hits.clear();
    sc.mis.pixel = py * camera.width + px;

    // Light subpath: x_0 with p(y) = L(y)/L, a cosine-weighted direction
    // (a delta light: its position with p(y) = Φ/L, its own direction
    // density, `light::point`).
    if plan.light_len > 0 {
        let ls = scene
            .lights
            .sample_point(&scene.shapes, sampler.next_f32(), sampler.next_2d());
        let n = ls.point.ng;
        sc.light.push(Vertex {
            kind: Kind::Light,
            p: ls.point.p,
            ng: n,
            ns: n,
            wo: Vec3::ZERO,
            frame: Frame::IDENTITY,
            wo_local: Vec3::ZERO,
            back: BackEdge::default(),
            beta: Rgb::splat(1.0 / plan.env_point_pdf(ls.pdf_area, ls.light)),
            light: ls.light,
            delta: false,
            delta_prob: 0.0,
            pdf_fwd: ls.pdf_area,
            pdf_rev: 0.0,
            cont: 0.0,
            ratio_sum: 0.0,
            uv: Vec2::ZERO,
        });
        if plan.light_len > 1 {
            let u = sampler.next_2d();
            let (dir, pdf_dir) = scene.lights.sample_direction(ls.light, n, u);
            if let Some(e) = scene.lights.env_of(ls.light) {
                // the environment: the ray starts on the disc (`light::infinite`)
                sc.light[0].p = e.sample_disc(n, u).0;
            }
            if pdf_dir > 0.0 {
                let (le, cos) = scene.lights.emission(ls.light, n, dir);
                let pdf_dir = plan.emission_pdf(pdf_dir, scene.lights.is_delta(ls.light));
                let beta = sc.light[0].beta * le * (cos / pdf_dir);
                let hits = if plan.lens_hittable {
                    Some(&mut sc.lens_hits)
                } else {
                    None
                };
                let spec = WalkSpec {
                    mode: Mode::Importance,
                    max_len: plan.light_len,
                    divide_by_rr: plan.divides_by_continuation(),
                    // valid_0: the eye walk can hit x_0 (not a delta light)
                    ratio_sums: plan
                        .heuristic
                        .map(|h| (h, !scene.lights.is_delta(ls.light))),
                    escape: None,
                };
                let tape = Some(&mut sc.tape);
                let walk_rays = walk(scene, sampler, &mut sc.light, hits, tape, dir, beta, &spec);
                if part != Part::Rest {
                    rays += walk_rays;
                }
            }
        }
    }

    // Eye subpath: y_0 on the lens, a direction through the pixel.
    if plan.eye_len > 0 {
        let y0 = camera.sample_lens(sampler.next_2d());
        let raster = glam::Vec2::new(
            px as f32 + sampler.next_f32(),
            py as f32 + sampler.next_f32(),
        );
        let dir = camera.direction_through(y0, raster);
        sc.eye.push(Vertex {
            kind: Kind::Lens,
            p: y0,
            ng: camera.forward,
            ns: camera.forward,
            wo: Vec3::ZERO,
            frame: Frame::IDENTITY,
            wo_local: Vec3::ZERO,
            back: BackEdge::default(),
            // 1/p(y_0) = A_pe: with W_e cos/p_ω = 1/A_pe the eye walk then
            // starts with throughput exactly 1 at y_1.
            beta: Rgb::splat(1.0 / camera.lens_pdf_area()),
            light: NO_LIGHT,
            delta: false,
            delta_prob: 0.0,
            pdf_fwd: camera.lens_pdf_area(),
            pdf_rev: 0.0,
            cont: 0.0,
            ratio_sum: 0.0,
            uv: Vec2::ZERO,
        });
        if plan.eye_len > 1 && part != Part::Splats {
            let spec = WalkSpec {
                mode: Mode::Radiance,
                max_len: plan.eye_len,
                divide_by_rr: plan.divides_by_continuation(),
                ratio_sums: plan.heuristic.map(|h| (h, plan.lens_hittable)),
                escape: scene.lights.env_index(),
            };
            rays += walk(
                scene,
                sampler,
                &mut sc.eye,
                None,
                None,
                dir,
                Rgb::ONE,
                &spec,
            );
        }
    }

    // C_{−1,j}: the eye walk itself reached an emitter at y_j.
    for j in 1..sc.eye.len() {
        if sc.eye[j].light != NO_LIGHT && plan.needs(Strategy::new(-1, j as i32)) {
            eye_hits_light(plan, sc, j, sink);
        }
    }
    // C_{i,−1}: the light walk crossed the lens.
    let lens_hits = if part == Part::Rest {
        0
    } else {
        sc.lens_hits.len()
    };
    for h in 0..lens_hits {
        let hit = sc.lens_hits[h];
        if plan.needs(Strategy::new(hit.i as i32, -1)) {
            light_hits_lens(plan, sc, hit, sink);
        }
    }
    // C_{i,j}, i, j ≥ 0: one deterministic edge x_i — y_j (from the
    // environment's x_0 at infinity: `env::connect_env`).
    // (`Splats`: the eye subpath is y_0 alone; `Rest`: from y_1 on.)
    let env_x0 = sc
        .light
        .first()
        .is_some_and(|x| scene.lights.is_infinite(x.light));
    let j0 = usize::from(part == Part::Rest);
    for i in 0..sc.light.len() {
        for j in j0..sc.eye.len() {
            if plan.needs(Strategy::new(i as i32, j as i32)) {
                rays += if i == 0 && env_x0 {
                    env::connect_env(plan, sc, j, sink)
                } else {
                    connect(plan, sc, i, j, sink)
                };
            }
        }
    }
    rays
}

/// Sizes the density buffers for a path of n vertices. The entries keep
/// stale values: every caller writes all n of them.
fn reset(d: &mut Densities, n: usize) {
    d.path.resize(n);
}

/// Copies the light vertices x_0..x_i to z_0..z_i and the eye vertices
/// y_0..y_j to z_{n−1}..z_{n−1−j}; `delta_light`: z_0 is a delta-position
/// light.
fn copy_subpaths(
    d: &mut Densities,
    light: &[Vertex],
    eye: &[Vertex],
    i: Option<usize>,
    j: Option<usize>,
    delta_light: bool,
) {
    let z = &mut d.path;
    z.set_delta_light(delta_light);
    let n = z.len();
    if let Some(i) = i {
        for (k, v) in light[..=i].iter().enumerate() {
            (z[k].fwd, z[k].rev, z[k].delta) = (v.pdf_fwd as f64, v.pdf_rev as f64, v.delta);
        }
    }
    if let Some(j) = j {
        for (m, v) in eye[..=j].iter().enumerate() {
            let k = n - 1 - m;
            (z[k].fwd, z[k].rev, z[k].delta) = (v.pdf_rev as f64, v.pdf_fwd as f64, v.delta);
        }
    }
}

/// S_{c+1} = q(v_c)·(valid_c + S_c) of the subpath `path` at its own
/// vertex v_c, with `other` = the other side's density of v_c
/// (`recursive`); `valid_0` is that of the subpath's side.
#[inline(always)]
fn ratio_step(h: Heuristic, sum: f64, path: &[Vertex], c: usize, other: f64, valid_0: bool) -> f64 {
    let valid = if c == 0 {
        valid_0
    } else {
        !(path[c - 1].delta | path[c].delta)
    };
    step(sum, h.ratio(other, path[c].pdf_fwd as f64), valid)
}

/// E of the recursive weight (`recursive`) of a strategy whose eye
/// subpath ends at y_j: the last two steps of the eye side, with the
/// connection's densities p→(y_{j−1}) (`fwd_y1`, none when j = 0) and
/// p→(y_j) (`fwd_y`).
#[inline(always)]
fn eye_side(
    plan: &Plan,
    h: Heuristic,
    eye: &[Vertex],
    j: usize,
    fwd_y1: Option<f64>,
    fwd_y: f64,
) -> f64 {
    let s = match fwd_y1 {
        Some(f) => ratio_step(h, eye[j].ratio_sum, eye, j - 1, f, plan.lens_hittable),
        None => 0.0,
    };
    ratio_step(h, s, eye, j, fwd_y, plan.lens_hittable)
}

/// C_{−1,j}: y_j lies on an emitter; the path is z_k = y_{j−k}, n = j + 1.
fn eye_hits_light(plan: &Plan, sc: &mut Scratch, j: usize, sink: &mut impl Sink) {
    let scene = plan.scene;
    let y = &sc.eye[j];
    let value = y.beta * scene.lights.radiance(y.light, y.ng, y.wo);
    if !(value.max_element() > 0.0) {
        return;
    }
    // y_j as the light endpoint: p(y) and the emission density towards y_{j−1}.
    let prev = &sc.eye[j - 1];
    let p_point = scene.lights.pdf_point(y.light) as f64;
    let p_emit = match scene.lights.env_of(y.light) {
        // y_j at infinity: p(d) in solid angle, then the disc (`light::infinite`)
        Some(e) => e.pdf_first_hit(prev.ng, y.ng),
        None => {
            let d2 = (prev.p - y.p).length_squared() as f64;
            scene.lights.pdf_direction(y.light, y.ng, y.wo) as f64 * cos_at(prev.ng, y.wo) as f64
                / d2
        }
    };
    // E from y_j's sum; y_j, as the light's point, counts as non-delta.
    let rec = plan.heuristic.map(|h| {
        let s = ratio_step(h, y.ratio_sum, &sc.eye, j - 1, p_emit, plan.lens_hittable);
        let e = step(s, h.ratio(p_point, y.pdf_fwd as f64), !prev.delta);
        recursive::weight(0.0, e)
    });
    let d = &mut sc.mis;
    if plan.needs_densities() {
        reset(d, j + 1);
        copy_subpaths(d, &sc.light, &sc.eye, None, Some(j), false);
        let z = &mut d.path;
        (z[0].fwd, z[0].delta, z[1].fwd) = (p_point, false, p_emit);
    }
    let st = Strategy::new(-1, j as i32);
    let c = Contribution {
        st,
        splat: None,
        value,
        rec,
    };
    emit(plan, sc, c, None, sink);
}

/// C_{i,−1}: the light walk crossed the lens at x_i = `hit.p`, n = i + 1.
fn light_hits_lens(plan: &Plan, sc: &mut Scratch, hit: LensHit, sink: &mut impl Sink) {
    let scene = plan.scene;
    let camera = &scene.camera;
    let i = hit.i;
    let prev = sc.light[i - 1];
    let to_prev = if at_infinity(scene, &prev) {
        prev.ng
    } else {
        (prev.p - hit.p).normalize()
    };
    let Some(raster) = camera.raster_of(hit.p, to_prev) else {
        return;
    };
    let value = hit.beta * camera.importance(to_prev.dot(camera.forward));
    let lens = Vertex {
        kind: Kind::Lens,
        p: hit.p,
        ng: camera.forward,
        ns: camera.forward,
        wo: Vec3::ZERO,
        light: NO_LIGHT,
        delta: false,
        ..prev
    };
    // Densities the lens changes: the lens itself (p→ from x_{i−1}, p← the
    // lens density), p←(x_{i−1}) from the lens, p←(x_{i−2}) from x_{i−1}.
    let fwd_i = pdf_area_own(scene, &prev, hit.p, camera.forward);
    let rev_i = camera.lens_pdf_area() as f64;
    let rev_1 = pdf_towards(scene, &lens, Vec3::ZERO, &prev);
    // (from x_{i−1}'s back edge, to x_{i−2} or the environment's x_0)
    let rev_2 = (i >= 2).then(|| pdf_area_back(scene, &prev, prev.frame.to_local(-to_prev)));
    let delta_light = scene.lights.is_delta(sc.light[0].light);
    let rec = plan.heuristic.map(|h| {
        let light = &sc.light;
        let s = match rev_2 {
            Some(r) => ratio_step(h, prev.ratio_sum, light, i - 2, r, !delta_light),
            None => 0.0,
        };
        let s = ratio_step(h, s, light, i - 1, rev_1, !delta_light);
        let l = step(s, h.ratio(rev_i, fwd_i), !prev.delta);
        recursive::weight(l, 0.0)
    });
    let d = &mut sc.mis;
    if plan.needs_densities() {
        reset(d, i + 1);
        copy_subpaths(d, &sc.light, &sc.eye, Some(i - 1), None, delta_light);
        let z = &mut d.path;
        (z[i].fwd, z[i].rev, z[i].delta) = (fwd_i, rev_i, false);
        z[i - 1].rev = rev_1;
        if let Some(r) = rev_2 {
            z[i - 2].rev = r;
        }
    }
    let px = Some(camera.pixel_index(raster) as u32);
    let st = Strategy::new(i as i32, -1);
    let c = Contribution {
        st,
        splat: px,
        value,
        rec,
    };
    emit(plan, sc, c, Some(lens), sink);
}

/// C_{i,j}, i, j ≥ 0: connect x_i and y_j with one deterministic edge.
fn connect(plan: &Plan, sc: &mut Scratch, i: usize, j: usize, sink: &mut impl Sink) -> u64 {
    let scene = plan.scene;
    let camera = &scene.camera;
    let st = Strategy::new(i as i32, j as i32);
    let (x, y) = (&sc.light[i], &sc.eye[j]);
    // Only surface vertices scatter, so only they can be delta; an eye
    // walk's vertex at infinity (the environment) takes no connection.
    if x.delta || y.delta || y.kind == Kind::Light {
        return 0;
    }
    let d = y.p - x.p;
    let d2 = d.length_squared();
    if !(d2 > 1e-12) {
        return 0;
    }
    let w = d / d2.sqrt(); // from x_i towards y_j

    // The eye end: f at a surface y_j, or W_e at the lens y_0 (splatted).
    // `ly`, `lx`: a surface end's local wi and its density of the edge
    // (`Bsdf::eval_pdf`: the value and density of the same directions that
    // `pdf_area` would evaluate again, reused below).
    let (fy, cos_y, splat, ly) = if let Kind::Surface { material } = y.kind {
        let wi = y.frame.to_local(-w);
        let (f, pd) = scene
            .bsdf(material, y.uv)
            .eval_pdf(y.wo_local, wi, Mode::Radiance);
        (f, wi.z.abs(), None, Some((wi, pd)))
    } else {
        let Some(r) = camera.raster_of(y.p, -w) else {
            return 0;
        };
        let c = camera.forward.dot(-w);
        (
            Rgb::splat(camera.importance(c)),
            c,
            Some(camera.pixel_index(r) as u32),
            None,
        )
    };
    // The light end: f at a surface x_i (with the adjoint correction), or
    // L_e at x_0 (a delta light: I, `Lights::emission`).
    let (fx, cos_x, lx) = if let Kind::Surface { material } = x.kind {
        let wi = x.frame.to_local(w);
        let (f, pd) = scene
            .bsdf(material, x.uv)
            .eval_pdf(x.wo_local, wi, Mode::Importance);
        (
            f * shading_correction(x.ng, x.ns, x.wo, w),
            wi.z.abs(),
            Some((wi, pd)),
        )
    } else {
        let (le, cos) = scene.lights.emission(x.light, x.ng, w);
        (le, cos, None)
    };
    let cos_y = plan.connection_cosine(st, cos_y);
    let value = x.beta * fx * fy * y.beta * (cos_x * cos_y / d2);
    if !(value.max_element() > 0.0) {
        return 0;
    }
    if !scene.visible(x.p, x.ng, y.p, y.ng) {
        return 1;
    }
    // Densities the new edge changes (`pdf_area` / `pdf_area_own` with the
    // frames at hand): p←(x_i) from y_j, p←(x_{i−1}) from x_i (i ≥ 1),
    // p→(y_j) from x_i, p→(y_{j−1}) from y_j (j ≥ 1).
    // (`area_density` of the ends' own densities along ±w: what
    // `pdf_area_own` gives from the positions, as x and y are not delta.)
    let rev_x = match ly {
        Some((_, pd)) => area_density(pd as f64 * y.cont as f64, cos_at(x.ng, -w), d2),
        None => area_density(pdf_dir_own(scene, y, -w), cos_at(x.ng, -w), d2),
    };
    // rev_x1 from x_i's back edge (to x_{i−1}, or the environment's x_0)
    let (rev_x1, fwd_y) = match lx {
        Some((wi, pd)) => (
            Some(pdf_area_back(scene, x, wi)),
            area_density(pd as f64 * x.cont as f64, cos_at(y.ng, w), d2),
        ),
        None => (
            None,
            area_density(pdf_dir_own(scene, x, w), cos_at(y.ng, w), d2),
        ),
    };
    let fwd_y1 = ly.map(|(wi, _)| pdf_area_back(scene, y, wi));
    let delta_light = scene.lights.is_delta(sc.light[0].light);
    let rec = plan.heuristic.map(|h| {
        let (light, eye) = (&sc.light, &sc.eye);
        let s = match rev_x1 {
            Some(r) => {
                let r = plan.reverse_density(r, light[i - 1].pdf_rev);
                ratio_step(h, x.ratio_sum, light, i - 1, r, !delta_light)
            }
            None => 0.0,
        };
        let l = ratio_step(h, s, light, i, rev_x, !delta_light);
        recursive::weight(l, eye_side(plan, h, eye, j, fwd_y1, fwd_y))
    });
    let d = &mut sc.mis;
    if plan.needs_densities() {
        reset(d, st.n());
        copy_subpaths(d, &sc.light, &sc.eye, Some(i), Some(j), delta_light);
        let z = &mut d.path;
        z[i].rev = rev_x;
        if let Some(r) = rev_x1 {
            z[i - 1].rev = r;
        }
        z[i + 1].fwd = fwd_y;
        if let Some(f) = fwd_y1 {
            z[i + 2].fwd = f;
        }
    }
    let c = Contribution {
        st,
        splat,
        value,
        rec,
    };
    emit(plan, sc, c, None, sink);
    1
}

//! C_{0,j} from the environment light's x_0 at infinity
//! (`light::infinite`, docs/notation.md#the-environment-light): x_0 is a
//! direction d, sampled uniformly with p(y) = P_select/(4π) in solid
//! angle. The edge x_0—y_j is the ray from y_j along d, unoccluded to
//! infinity; its geometric factor is |cos θ_y| alone, and the densities it
//! changes are p←(x_0) (y_j's solid-angle density of d, times its P_j),
//! p→(y_j) = |cos θ_y|/(πr²) (the light walk's first hit from d) and
//! p→(y_{j−1}) from y_j, as for any connection.

use crate::geometry::{offset_ray_origin, Ray};
use crate::material::Mode;
use crate::math::{Frame, Rgb};

use super::super::recursive::{self};
use super::super::strategy::Strategy;
use super::super::vertex::{pdf_area_framed, pdf_to_infinity, pdf_to_infinity_framed, Kind};
use super::{copy_subpaths, emit, eye_side, ratio_step, reset, Contribution, Plan, Scratch, Sink};

/// C_{0,j} with x_0 the environment's vertex at infinity. Returns the
/// number of rays traced.
pub(super) fn connect_env(plan: &Plan, sc: &mut Scratch, j: usize, sink: &mut impl Sink) -> u64 {
    let scene = plan.scene;
    let camera = &scene.camera;
    let st = Strategy::new(0, j as i32);
    let (x, y) = (&sc.light[0], &sc.eye[j]);
    if y.delta || y.kind == Kind::Light {
        return 0;
    }
    let Some(env) = scene.lights.env_of(x.light) else {
        return 0;
    };
    let d = x.ng; // from y_j towards the light
    let (fy, cos_y, splat, ly) = if let Kind::Surface { material } = y.kind {
        let frame = Frame::from_normal(y.ns);
        let (wo, wi) = (frame.to_local(y.wo), frame.to_local(d));
        let f = scene.bsdf(material, y.uv).eval(wo, wi, Mode::Radiance);
        (f, wi.z.abs(), None, Some((frame, wo, wi)))
    } else {
        let Some(r) = camera.raster_of(y.p, d) else {
            return 0;
        };
        let c = camera.forward.dot(d);
        (
            Rgb::splat(camera.importance(c)),
            c,
            Some(camera.pixel_index(r) as u32),
            None,
        )
    };
    let cos_y = plan.connection_cosine(st, cos_y);
    let value = x.beta * env.radiance * fy * y.beta * cos_y;
    if !(value.max_element() > 0.0) {
        return 0;
    }
    // The lens is no surface: its rays leave from y_0 itself (as in `walk`).
    let origin = if y.kind == Kind::Lens {
        y.p
    } else {
        offset_ray_origin(y.p, y.ng, d)
    };
    if scene.bvh.occluded(&scene.shapes, &Ray::new(origin, d)) {
        return 1;
    }
    let rev_x = match &ly {
        Some((frame, wo, _)) => pdf_to_infinity_framed(scene, y, frame, *wo, Some(y.cont), d),
        None => pdf_to_infinity(scene, y, y.wo, d),
    };
    let fwd_y = env.pdf_first_hit(y.ng, d);
    let fwd_y1 = ly.as_ref().map(|(frame, _, wi)| {
        let yp = &sc.eye[j - 1];
        pdf_area_framed(scene, y, frame, *wi, None, yp.p, yp.ng)
    });
    let rec = plan.heuristic.map(|h| {
        let (light, eye) = (&sc.light, &sc.eye);
        // x_0 can be hit by the eye walk (an escape): valid_0
        let l = ratio_step(h, 0.0, light, 0, rev_x, true);
        recursive::weight(l, eye_side(plan, h, eye, j, fwd_y1, fwd_y))
    });
    let dens = &mut sc.mis;
    if plan.needs_densities() {
        reset(dens, st.n());
        copy_subpaths(dens, &sc.light, &sc.eye, Some(0), Some(j), false);
        let z = &mut dens.path;
        z[0].rev = rev_x;
        z[1].fwd = fwd_y;
        if let Some(f) = fwd_y1 {
            z[2].fwd = f;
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

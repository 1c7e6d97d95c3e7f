//! The path class of one contribution (README "Path classes", `lpe`): the
//! vertex string of the path z_0..z_{n−1} that strategy C_{i,j} made,
//! light end first — L for z_0, E for z_{n−1}, and for every vertex
//! between them the class its material gives the scattering event
//! (`Bsdf::class_at`, with the directions towards z_{k+1} and z_{k−1}
//! taken from the vertex positions, so that the class is a function of the
//! path alone and the same whichever strategy produced it) — run through
//! the automaton: O(n).

use crate::lpe::{PathClasses, Symbol};
use crate::math::{Frame, Vec3};

use super::plan::Plan;
use super::strategy::Strategy;
use super::vertex::{at_infinity, Kind, Vertex};

/// The path of a contribution as `emit` receives it: the light vertices
/// x_0..x_{c−1}, the lens vertex of a light walk that crossed it, then the
/// eye vertices y_{t−1}..y_0 (reversed).
struct PathView<'a> {
    light: &'a [Vertex],
    lens: Option<&'a Vertex>,
    eye: &'a [Vertex],
}

impl PathView<'_> {
    fn len(&self) -> usize {
        self.light.len() + self.lens.is_some() as usize + self.eye.len()
    }

    /// z_k.
    #[inline]
    fn at(&self, k: usize) -> &Vertex {
        let nl = self.light.len();
        if k < nl {
            return &self.light[k];
        }
        match self.lens {
            Some(v) if k == nl => v,
            Some(_) => &self.eye[self.eye.len() - 1 - (k - nl - 1)],
            None => &self.eye[self.eye.len() - 1 - (k - nl)],
        }
    }
}

/// The class index of the contribution of `st` (`emit`'s arguments; `lens`:
/// the lens vertex of C_{i,−1}).
pub(super) fn classify(
    plan: &Plan,
    classes: &PathClasses,
    light: &[Vertex],
    eye: &[Vertex],
    st: Strategy,
    lens: Option<&Vertex>,
) -> usize {
    // a lens hit is x_i itself: the light vertices are x_0..x_{i−1}
    let light_count = if lens.is_some() {
        st.i() as usize
    } else {
        st.s()
    };
    let z = PathView {
        light: &light[..light_count],
        lens,
        eye: &eye[..st.t()],
    };
    let n = z.len();
    let syms = (0..n).map(|k| {
        if k == 0 {
            Symbol::L
        } else if k + 1 == n {
            Symbol::E
        } else {
            vertex_symbol(plan, z.at(k - 1), z.at(k), z.at(k + 1))
        }
    });
    classes.classify(syms)
}

/// The class of the scattering event at `v` between `to_light` (z_{k−1})
/// and `to_eye` (z_{k+1}).
#[inline]
fn vertex_symbol(plan: &Plan, to_light: &Vertex, v: &Vertex, to_eye: &Vertex) -> Symbol {
    let Kind::Surface { material } = v.kind else {
        // only a path's end points are not surface vertices
        return Symbol::D;
    };
    let bsdf = plan.scene.materials[material as usize].as_ref();
    let class = if bsdf.class_depends_on_directions() {
        let frame = Frame::from_normal(v.ns);
        let dir = |p: Vec3| frame.to_local((p - v.p).normalize_or_zero());
        // the environment's z_0 at infinity is a direction (its `ng`)
        let light_dir = if at_infinity(plan.scene, to_light) {
            frame.to_local(to_light.ng)
        } else {
            dir(to_light.p)
        };
        bsdf.class_at(dir(to_eye.p), light_dir)
    } else {
        bsdf.class_at(Vec3::ZERO, Vec3::ZERO)
    };
    plan.injected_class(class).into()
}

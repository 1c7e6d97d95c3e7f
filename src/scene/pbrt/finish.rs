//! The end of loading a pbrt-v4 scene: the warnings the [`Loader`]
//! collected (blocks never closed, ignored directives and parameters,
//! unused refused materials), the camera from the `Camera` directive (or
//! pbrt's default), and the scene with its BVH.

use anyhow::{bail, Result};
use glam::DVec3;

use super::build::{v3, Loader};
use crate::camera::Camera;
use crate::math::Vec3;
use crate::scene::Scene;

impl Loader {
    /// Finishes: the camera, warnings, the BVH.
    pub fn finish(mut self) -> Result<Scene> {
        if let Some((_, _, l)) = self.stack.last() {
            let l = l.clone();
            self.warn(&l, "AttributeBegin/TransformBegin never closed".into());
        }
        for (what, (loc, n)) in std::mem::take(&mut self.ignored) {
            let more = if n > 1 {
                format!(" ({n} times)")
            } else {
                String::new()
            };
            self.warnings
                .push(format!("{}:{}: ignored {what}{more}", loc.file, loc.line));
        }
        for e in &self.materials {
            if let (Err(msg), None) = (&e.desc, e.index) {
                self.warnings.push(format!(
                    "{}:{}: unused material \"{}\": {msg}",
                    e.loc.file, e.loc.line, e.name
                ));
            }
        }
        let (w, h) = self.resolution;
        let camera = match &self.camera {
            None => {
                self.warnings.push(
                    "no Camera directive: pbrt's default perspective camera at the origin".into(),
                );
                Camera::from_frame(Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, 90.0, w, h, 0.0, 1e6)
            }
            Some(c) => {
                let wfc = c.camera_from_world.inverse();
                let pos = v3(wfc.transform_point3(DVec3::ZERO));
                let axis = |v: DVec3| v3(wfc.transform_vector3(v).normalize_or_zero());
                let (right, up, fwd) = (axis(DVec3::X), axis(DVec3::Y), axis(DVec3::Z));
                if right.dot(up).abs() > 1e-3
                    || up.dot(fwd).abs() > 1e-3
                    || fwd.dot(right).abs() > 1e-3
                    || fwd == Vec3::ZERO
                {
                    bail!(
                        "{}: the camera transform has shear (axes not orthogonal)",
                        c.loc
                    );
                }
                Camera::from_frame(pos, right, up, fwd, c.fov, w, h, c.lens_radius, c.focus)
            }
        };
        for w in std::mem::take(&mut self.warnings) {
            self.b.warn(w);
        }
        self.b.build(camera, self.defaults)
    }
}

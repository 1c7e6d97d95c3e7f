//! `Shape` directives of the pbrt-v4 loader: `sphere` (uniform scale,
//! rotation and translation only), `trianglemesh` and `plymesh`, placed
//! with the current transform, material, area light and orientation (the
//! orientation rules are in `build`'s module doc).

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use glam::DVec3;

use super::build::{swaps_handedness, v3, Loader};
use super::lexer::Loc;
use super::materials::MatDesc;
use super::parser::Directive;
use super::ply::read_ply;
use super::resolve_scene_path;
use crate::math::{Vec2, Vec3};

impl Loader {
    /// The builder index of the current material (built on first use).
    pub(super) fn current_material(&mut self, loc: &Loc) -> Result<(u32, bool)> {
        let e = &mut self.materials[self.state.material];
        let desc = match &e.desc {
            Ok(d) => d.clone(),
            Err(msg) => bail!(
                "{loc}: shape uses material \"{}\" (defined at {}): {msg}",
                e.name,
                e.loc
            ),
        };
        if e.index.is_none() {
            let name = e.name.clone();
            e.index = Some(match &desc {
                MatDesc::Textured(t) => self.b.textured(&name, t.clone()),
                d => self.b.material(&name, d.build()),
            });
        }
        let e = &self.materials[self.state.material];
        Ok((e.index.unwrap(), desc.is_dielectric()))
    }

    pub(super) fn shape(&mut self, d: &Directive, kind: &str, dir: &Path) -> Result<()> {
        let p = &d.params;
        let m = self.state.ctm;
        let emission = self.state.light;
        let flip = self.state.reverse ^ swaps_handedness(&m);
        if let Some(a) = p.float("alpha")? {
            if a != 1.0 {
                bail!("{}: shape alpha other than 1 is not supported", d.loc);
            }
        }
        if p.has("displacement") {
            bail!("{}: displacement is not supported", d.loc);
        }
        let (positions, normals, uvs, mut indices) = match kind {
            "sphere" => {
                let r = p.float("radius")?.unwrap_or(1.0);
                let zmin = p.float("zmin")?.unwrap_or(-r);
                let zmax = p.float("zmax")?.unwrap_or(r);
                let phimax = p.float("phimax")?.unwrap_or(360.0);
                if zmin > -r || zmax < r || phimax < 360.0 {
                    bail!(
                        "{}: partial spheres (zmin/zmax/phimax) are not supported",
                        d.loc
                    );
                }
                if !(r > 0.0 && r.is_finite()) {
                    bail!("{}: sphere radius must be positive, got {r}", d.loc);
                }
                let m3 = glam::DMat3::from_mat4(m);
                let s = m3.determinant().abs().cbrt();
                let gram = m3.transpose() * m3;
                let err = (gram - glam::DMat3::IDENTITY * (s * s))
                    .to_cols_array()
                    .iter()
                    .fold(0f64, |a, v| a.max(v.abs()));
                if m.row(3) != glam::DVec4::W || s <= 0.0 || err > 1e-4 * s * s {
                    bail!("{}: sphere under a non-uniform scale, shear or projection is not supported", d.loc);
                }
                let (mat, dielectric) = self.current_material(&d.loc)?;
                if matches!(
                    self.materials[self.state.material].desc,
                    Ok(MatDesc::Textured(_))
                ) {
                    bail!("{}: a textured material on a sphere is not supported (mislab keeps no sphere object frame for pbrt's (phi, theta) texture coordinates); use a triangle mesh with uv", d.loc);
                }
                if flip && (dielectric || emission.is_some_and(|e| !e.two_sided)) {
                    bail!("{}: inward-facing sphere (ReverseOrientation or mirroring transform) with a one-sided emitter or a dielectric is not supported", d.loc);
                }
                let centre = v3(m.transform_point3(DVec3::ZERO));
                self.b.sphere(centre, (r * s) as f32, mat, emission);
                return Ok(());
            }
            "trianglemesh" => {
                let pos = p
                    .vec3s("P", &["point3", "point"])?
                    .ok_or_else(|| anyhow!("{}: trianglemesh without \"point3 P\"", d.loc))?;
                let idx: Vec<u32> = match p.floats("indices", &["integer"])? {
                    Some(v) => v
                        .iter()
                        .map(|&i| if i < 0.0 { u32::MAX } else { i as u32 })
                        .collect(),
                    None if pos.len() == 3 => vec![0, 1, 2],
                    None => bail!("{}: trianglemesh without \"integer indices\"", d.loc),
                };
                let n = p.vec3s("N", &["normal", "normal3"])?;
                let uv = match p.has("uv") {
                    true => p.floats("uv", &["point2", "float"])?,
                    false => p.floats("st", &["point2", "float"])?,
                };
                let uv = uv.map(|v| {
                    v.chunks_exact(2)
                        .map(|c| Vec2::new(c[0] as f32, c[1] as f32))
                        .collect::<Vec<_>>()
                });
                (pos, n, uv, idx)
            }
            "plymesh" => {
                let f = p
                    .string("filename")?
                    .ok_or_else(|| anyhow!("{}: plymesh without \"string filename\"", d.loc))?;
                let path = resolve_scene_path(f, Some(dir));
                let mesh =
                    read_ply(&path).with_context(|| format!("{}: Shape \"plymesh\"", d.loc))?;
                if mesh.polygons > 0 {
                    self.warn(
                        &d.loc,
                        format!(
                            "{}: {} polygons with more than 4 vertices fan-triangulated",
                            f, mesh.polygons
                        ),
                    );
                }
                (mesh.positions, mesh.normals, mesh.uvs, mesh.indices)
            }
            other => bail!("{}: shape \"{other}\" is not supported", d.loc),
        };
        let (mat, _) = self.current_material(&d.loc)?;
        let positions: Vec<Vec3> = positions
            .iter()
            .map(|q| v3(m.transform_point3(q.as_dvec3())))
            .collect();
        let nm = m.inverse().transpose();
        let sign = if self.state.reverse { -1.0 } else { 1.0 };
        let normals: Option<Vec<Vec3>> = normals.map(|ns| {
            ns.iter()
                .map(|q| v3(nm.transform_vector3(q.as_dvec3()) * sign).normalize_or_zero())
                .collect()
        });
        if normals.is_none() && flip {
            for t in indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        self.b
            .mesh_uv(
                &positions,
                &indices,
                normals.as_deref(),
                uvs.as_deref(),
                mat,
                emission,
            )
            .map_err(|e| anyhow!("{}: Shape \"{kind}\": {e}", d.loc))
    }
}

//! `Texture` directives of the pbrt-v4 loader and the materials that may
//! use a texture: `diffuse` and `coateddiffuse` with `"texture
//! reflectance" "name"` (the coat's roughness and η stay constants).
//!
//! - `Texture "name" "spectrum" "imagemap"`: `string filename` (.png,
//!   .tga or .exr, resolved like every scene path), `string encoding`
//!   (pbrt-v4's default: "sRGB" for PNG, "linear" for every other format;
//!   "gamma g" too),
//!   `string wrap` (repeat, clamp, black), `float scale`, `bool invert`,
//!   `string mapping` "uv" with `uscale`, `vscale`, `udelta`, `vdelta`
//!   (`material::texture` has the lookup conventions). `filter` and
//!   `maxanisotropy` are ignored with a warning: mislab looks up the
//!   full-resolution image bilinearly, while pbrt-v4 picks a MIP level
//!   from the ray differentials (`bilinear`, its default, and
//!   `trilinear`) or filters anisotropically (`ewa`). The two agree where
//!   a texel covers at least a pixel; a minified texture is noisier here
//!   per sample but has the same mean over a region (filtering averages
//!   linear texels), so block means agree.
//! - The looked-up reflectance is clamped to [0, 1] per channel, as
//!   pbrt-v4's diffuse and coated-diffuse materials clamp their texture's
//!   value (`Scene::bsdf`).
//! - Every other texture class or type (float textures, `checkerboard`,
//!   `scale`, `mix`, other mappings, ...) is recorded as unsupported: an
//!   error naming the texture's line when a material uses it.
//! - A texture file that cannot be read is an error when a material uses
//!   it (a scene may define textures it never uses).
//!
//! Texture coordinates come from the shape: `trianglemesh` `point2 uv` (or
//! `st`), a `plymesh`'s per-vertex u, v (or s, t); a triangle without them
//! gets pbrt-v4's default (0, 0), (1, 0), (1, 1). A textured sphere is an
//! error (mislab keeps no sphere object frame to derive pbrt's (φ, θ)
//! parameterisation from).

use std::path::Path;
use std::sync::Arc;

use anyhow::{bail, Result};

use super::build::Loader;
use super::lexer::Loc;
use super::materials::{coat, MatDesc};
use super::parser::{Directive, Params};
use super::resolve_scene_path;
use crate::material::texture::{Encoding, ImageTexture, UvMapping, Wrap};
use crate::scene::{TexturedKind, TexturedMaterial};

/// A named texture: loaded, or why it cannot be used.
pub(super) type TextureEntry = std::result::Result<Arc<ImageTexture>, String>;

/// Reads an `imagemap` texture's parameters and file (`warnings` without
/// the location: the caller adds it).
fn imagemap(p: &Params, loc: &Loc, dir: &Path, warnings: &mut Vec<String>) -> Result<TextureEntry> {
    let Some(file) = p.string("filename")? else {
        bail!("{loc}: imagemap texture without \"string filename\"");
    };
    let path = resolve_scene_path(file, Some(dir));
    let is_png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let encoding = match p.string("encoding")? {
        None if is_png => Encoding::Srgb,
        None => Encoding::Linear,
        Some(s) => Encoding::parse(s)
            .ok_or_else(|| anyhow::anyhow!("{loc}: unknown texture encoding \"{s}\""))?,
    };
    let wrap = match p.string("wrap")?.unwrap_or("repeat") {
        "repeat" => Wrap::Repeat,
        "clamp" => Wrap::Clamp,
        "black" => Wrap::Black,
        other => bail!("{loc}: texture wrap mode \"{other}\" is not supported"),
    };
    let mapping = p.string("mapping")?.unwrap_or("uv");
    if mapping != "uv" {
        return Ok(Err(format!(
            "{loc}: texture mapping \"{mapping}\" is not supported (only \"uv\")"
        )));
    }
    let f = |k: &str, d: f64| p.float(k).map(|v| v.unwrap_or(d) as f32);
    let map = UvMapping {
        su: f("uscale", 1.0)?,
        sv: f("vscale", 1.0)?,
        du: f("udelta", 0.0)?,
        dv: f("vdelta", 0.0)?,
    };
    let scale = f("scale", 1.0)?;
    let invert = p.bool("invert")?.unwrap_or(false);
    let filter = p.string("filter")?;
    let aniso = p.float("maxanisotropy")?;
    if filter.is_some() || aniso.is_some() {
        warnings.push(format!(
            "texture filter {} / maxanisotropy {} ignored (bilinear lookup of the full-resolution image; no MIP map)",
            filter.unwrap_or("-"),
            aniso.map_or("-".to_string(), |a| a.to_string())
        ));
    }
    Ok(match ImageTexture::read(&path, encoding) {
        Ok(mut t) => {
            t.wrap = wrap;
            t.mapping = map;
            t.scale = scale;
            t.invert = invert;
            Ok(Arc::new(t))
        }
        Err(e) => Err(format!("{loc}: texture \"{file}\": {e:#}")),
    })
}

impl Loader {
    /// `Texture "name" "type" "class" ...`.
    pub(super) fn texture(&mut self, d: &Directive, dir: &Path) -> Result<()> {
        let [name, ty, class] = d.strings.as_slice() else {
            bail!("{}: Texture needs a name, a type and a class", d.loc);
        };
        let entry = if ty == "spectrum" && class == "imagemap" {
            let mut w = Vec::new();
            let e = imagemap(&d.params, &d.loc, dir, &mut w)?;
            for w in w {
                self.warn(&d.loc, w);
            }
            e
        } else {
            d.params.mark_all_used();
            Err(format!(
                "{}: {ty} texture \"{class}\" is not supported (only spectrum imagemap textures, for a diffuse reflectance)",
                d.loc
            ))
        };
        if let Err(msg) = &entry {
            self.warn(
                &d.loc,
                format!(
                    "Texture \"{name}\" cannot be used (an error if a material uses it): {msg}"
                ),
            );
        }
        self.textures.insert(name.clone(), entry);
        Ok(())
    }

    /// The description of a material whose `reflectance` is a texture:
    /// None when it has none (the ordinary path, `describe`), else the
    /// textured `diffuse` or `coateddiffuse` material or why it cannot be
    /// used (a `coateddiffuse` also gets its approximation warning).
    pub(super) fn textured_material(
        textures: &std::collections::HashMap<String, TextureEntry>,
        ty: &str,
        p: &Params,
        loc: &Loc,
        warnings: &mut Vec<String>,
    ) -> Option<std::result::Result<MatDesc, String>> {
        let t = p.0.iter().find(|q| q.ty == "texture")?;
        let textured_reflectance = matches!(ty, "diffuse" | "coateddiffuse")
            && t.name == "reflectance"
            && !p.has("displacement")
            && !p.has("normalmap")
            && p.0.iter().filter(|q| q.ty == "texture").count() == 1;
        if !textured_reflectance {
            p.mark_all_used();
            return Some(Err(format!(
                "{}: texture-valued \"{}\" is not supported (only the reflectance of a diffuse or coateddiffuse material may be a texture, without displacement or normal map)",
                t.loc,
                t.decl()
            )));
        }
        let name = match p.texture("reflectance") {
            Ok(Some(n)) => n,
            Ok(None) => unreachable!("found above"),
            Err(e) => return Some(Err(format!("{e}"))),
        };
        let kind = if ty == "coateddiffuse" {
            match coat(p, loc, warnings) {
                Ok((alpha, eta)) => TexturedKind::coated_diffuse(alpha, eta),
                Err(e) => return Some(Err(format!("{e:#}"))),
            }
        } else {
            TexturedKind::Diffuse
        };
        Some(match textures.get(name) {
            None => Err(format!("{}: unknown texture \"{name}\"", t.loc)),
            Some(Err(msg)) => Err(msg.clone()),
            Some(Ok(tex)) => Ok(MatDesc::Textured(TexturedMaterial {
                texture: tex.clone(),
                kind,
            })),
        })
    }
}

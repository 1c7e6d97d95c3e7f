//! The pbrt-v4 graphics state machine: executes directives in order and
//! fills a [`SceneBuilder`].
//!
//! Conventions (pbrt-v4's, which must match for agreement with pbrt):
//! - The transform current at `Camera` is world-to-camera; camera space is
//!   left-handed: raster x runs along camera +x, raster y along camera −y,
//!   the view along +z. The camera is built with `Camera::from_frame` from
//!   those axes mapped back to world space. `fov` is that of the shorter
//!   image axis.
//! - `Transform`/`ConcatTransform` take the matrix in column-major order
//!   (the last four numbers are the translation column).
//! - Triangle orientation: with normals `N` the geometric normal faces the
//!   shading normals (`ReverseOrientation` negates `N`); without normals it
//!   is the winding normal, flipped when `ReverseOrientation` XOR the
//!   transform swaps handedness (the winding is then reversed here).
//! - Area lights are one-sided (emit on the side of the geometric normal)
//!   unless `"bool twosided" true`; radiance is `rgb L` × `scale`, taken as
//!   linear sRGB.
//! - `Integrator "integer maxdepth"` counts scattering events (pbrt-v4:
//!   `path` with maxdepth 1 is direct lighting, camera → surface → light;
//!   `bdpt` bounds s + t − 2 by it), so mislab's maximum number of vertices
//!   is maxdepth + 2 (camera and light vertex included); default maxdepth
//!   5 (7 vertices). `Sampler pixelsamples` → spp (default 16). Film
//!   resolution default 1280 × 720.
//!
//! The directives of a shape, a light and a texture are in `shapes`,
//! `lights` and `textures`; the end of loading (warnings, camera, BVH) in
//! `finish`.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::rc::Rc;

use anyhow::{anyhow, bail, Context, Result};
use glam::{DMat4, DVec3};

use super::lexer::{tokenize, Loc};
use super::materials::{describe, MatDesc};
use super::parser::{parse, Directive};
use super::resolve_scene_path;
use crate::math::{Rgb, Vec3};
use crate::scene::{Emission, SceneBuilder, SceneDefaults};

/// pbrt-v4's default `maxdepth`.
pub const DEFAULT_MAXDEPTH: u32 = 5;

/// mislab's maximum number of vertices for pbrt-v4's `maxdepth` d: d
/// scattering events plus the camera vertex and the light vertex, d + 2.
pub fn max_vertices_for_maxdepth(maxdepth: u32) -> u32 {
    maxdepth + 2
}

#[derive(Clone)]
pub(super) struct GState {
    pub(super) ctm: DMat4,
    pub(super) reverse: bool,
    pub(super) material: usize,
    pub(super) light: Option<Emission>,
}

pub(super) struct MatEntry {
    pub(super) name: String,
    pub(super) desc: std::result::Result<MatDesc, String>,
    pub(super) loc: Loc,
    pub(super) index: Option<u32>,
}

pub(super) struct CameraSpec {
    pub(super) camera_from_world: DMat4,
    pub(super) fov: f32,
    pub(super) lens_radius: f32,
    pub(super) focus: f32,
    pub(super) loc: Loc,
}

pub struct Loader {
    pub(super) b: SceneBuilder,
    pub(super) state: GState,
    pub(super) stack: Vec<(GState, bool, Loc)>,
    coords: HashMap<String, DMat4>,
    pub(super) materials: Vec<MatEntry>,
    named: HashMap<String, usize>,
    pub(super) camera: Option<CameraSpec>,
    pub(super) resolution: (u32, u32),
    pub(super) defaults: SceneDefaults,
    world: bool,
    pub(super) warnings: Vec<String>,
    pub(super) ignored: BTreeMap<String, (Loc, usize)>,
    depth: usize,
    pub(super) textures: HashMap<String, super::textures::TextureEntry>,
}

pub(super) fn v3(v: DVec3) -> Vec3 {
    v.as_vec3()
}

fn nums<const N: usize>(d: &Directive) -> Result<[f64; N]> {
    d.numbers.as_slice().try_into().map_err(|_| {
        anyhow!(
            "{}: {} expects {N} numbers, got {}",
            d.loc,
            d.name,
            d.numbers.len()
        )
    })
}

/// pbrt's `LookAt`: world-to-camera with camera z towards `look` and
/// x = normalize(up × z) (left-handed camera space).
fn look_at(eye: DVec3, look: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (look - eye).normalize_or_zero();
    let right = up.normalize_or_zero().cross(dir);
    if dir == DVec3::ZERO || right.length() < 1e-9 {
        return None;
    }
    let right = right.normalize();
    let new_up = dir.cross(right);
    let world_from_camera = DMat4::from_cols(
        right.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        eye.extend(1.0),
    );
    Some(world_from_camera.inverse())
}

pub(super) fn swaps_handedness(m: &DMat4) -> bool {
    glam::DMat3::from_mat4(*m).determinant() < 0.0
}

impl Loader {
    pub fn new(name: &str) -> Loader {
        let default = MatEntry {
            name: "default".into(),
            desc: Ok(MatDesc::Diffuse(Rgb::splat(0.5))),
            loc: Loc {
                file: Rc::from("<default>"),
                line: 0,
                col: 0,
            },
            index: None,
        };
        Loader {
            b: SceneBuilder::new(name),
            state: GState {
                ctm: DMat4::IDENTITY,
                reverse: false,
                material: 0,
                light: None,
            },
            stack: Vec::new(),
            coords: HashMap::new(),
            materials: vec![default],
            named: HashMap::new(),
            camera: None,
            resolution: (1280, 720),
            defaults: SceneDefaults {
                max_vertices: max_vertices_for_maxdepth(DEFAULT_MAXDEPTH),
                spp: 16,
            },
            world: false,
            warnings: Vec::new(),
            ignored: BTreeMap::new(),
            depth: 0,
            textures: HashMap::new(),
        }
    }

    /// Reads, parses and executes one file (and its includes).
    pub fn run_file(&mut self, path: &Path) -> Result<()> {
        if self.depth > 32 {
            bail!(
                "{}: includes nested more than 32 deep (a cycle?)",
                path.display()
            );
        }
        let src = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        let file: Rc<str> = Rc::from(path.display().to_string());
        let directives = parse(tokenize(&src, &file)?)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        self.depth += 1;
        for d in &directives {
            self.exec(d, &dir)?;
            for p in d.params.unused() {
                let kind = d
                    .strings
                    .first()
                    .map(|s| format!(" \"{s}\""))
                    .unwrap_or_default();
                let key = format!("parameter \"{}\" of {}{kind}", p.decl(), d.name);
                self.ignored.entry(key).or_insert((p.loc.clone(), 0)).1 += 1;
            }
        }
        self.depth -= 1;
        Ok(())
    }

    pub(super) fn warn(&mut self, loc: &Loc, msg: String) {
        self.warnings
            .push(format!("{}:{}: {msg}", loc.file, loc.line));
    }

    fn need_world(&self, d: &Directive, inside: bool) -> Result<()> {
        match (inside, self.world) {
            (true, false) => bail!("{}: {} is only allowed after WorldBegin", d.loc, d.name),
            (false, true) => bail!("{}: {} is only allowed before WorldBegin", d.loc, d.name),
            _ => Ok(()),
        }
    }

    fn concat(&mut self, m: DMat4) {
        self.state.ctm *= m;
    }

    fn exec(&mut self, d: &Directive, dir: &Path) -> Result<()> {
        let kind = d.strings.first().map(String::as_str).unwrap_or("");
        let p = &d.params;
        match d.name.as_str() {
            "Identity" => self.state.ctm = DMat4::IDENTITY,
            "Translate" => self.concat(DMat4::from_translation(DVec3::from_array(nums::<3>(d)?))),
            "Scale" => self.concat(DMat4::from_scale(DVec3::from_array(nums::<3>(d)?))),
            "Rotate" => {
                let [a, x, y, z] = nums::<4>(d)?;
                let axis = DVec3::new(x, y, z);
                if axis.length() == 0.0 {
                    bail!("{}: Rotate about a zero axis", d.loc);
                }
                self.concat(DMat4::from_axis_angle(axis.normalize(), a.to_radians()));
            }
            "LookAt" => {
                let v = nums::<9>(d)?;
                let m = look_at(
                    DVec3::new(v[0], v[1], v[2]),
                    DVec3::new(v[3], v[4], v[5]),
                    DVec3::new(v[6], v[7], v[8]),
                )
                .ok_or_else(|| anyhow!("{}: LookAt with a degenerate eye/look/up", d.loc))?;
                self.concat(m);
            }
            "Transform" | "ConcatTransform" => {
                let m = DMat4::from_cols_array(&nums::<16>(d)?);
                if m.determinant().abs() < 1e-12 {
                    bail!("{}: {} matrix is singular", d.loc, d.name);
                }
                if d.name == "Transform" {
                    self.state.ctm = m;
                } else {
                    self.concat(m);
                }
            }
            "CoordinateSystem" => {
                self.coords.insert(kind.to_string(), self.state.ctm);
            }
            "CoordSysTransform" => {
                self.state.ctm = *self
                    .coords
                    .get(kind)
                    .ok_or_else(|| anyhow!("{}: unknown coordinate system \"{kind}\"", d.loc))?;
            }
            "ReverseOrientation" => self.state.reverse = !self.state.reverse,
            "AttributeBegin" | "TransformBegin" => {
                if d.name == "TransformBegin" {
                    self.warn(
                        &d.loc,
                        "TransformBegin is deprecated in pbrt-v4 (treated as a transform push)"
                            .into(),
                    );
                }
                self.stack.push((
                    self.state.clone(),
                    d.name == "AttributeBegin",
                    d.loc.clone(),
                ));
            }
            "AttributeEnd" | "TransformEnd" => {
                let want = d.name == "AttributeEnd";
                match self.stack.pop() {
                    Some((s, attr, _)) if attr == want => {
                        if attr {
                            self.state = s;
                        } else {
                            self.state.ctm = s.ctm;
                        }
                    }
                    Some((_, _, l)) => {
                        bail!("{}: {} does not match the begin at {l}", d.loc, d.name)
                    }
                    None => bail!("{}: {} without a matching begin", d.loc, d.name),
                }
            }
            "WorldBegin" => {
                self.need_world(d, false)?;
                self.world = true;
                self.state.ctm = DMat4::IDENTITY;
                self.coords.insert("world".into(), DMat4::IDENTITY);
            }
            "WorldEnd" => self.warn(&d.loc, "WorldEnd (pbrt-v3) ignored".into()),
            "Include" | "Import" => {
                let path = resolve_scene_path(kind, Some(dir));
                self.run_file(&path)
                    .with_context(|| format!("{}: in {} \"{kind}\"", d.loc, d.name))?;
            }
            "Camera" => {
                self.need_world(d, false)?;
                if kind != "perspective" {
                    bail!(
                        "{}: camera type \"{kind}\" is not supported (only \"perspective\")",
                        d.loc
                    );
                }
                for key in ["screenwindow", "frameaspectratio"] {
                    if p.has(key) {
                        bail!("{}: camera parameter '{key}' is not supported (it would change the image)", d.loc);
                    }
                }
                let fov = p.float("fov")?.unwrap_or(90.0);
                let lens = p.float("lensradius")?.unwrap_or(0.0);
                let focus = p.float("focaldistance")?.unwrap_or(1e6);
                if !(fov > 0.0 && fov < 180.0) || lens < 0.0 || focus <= 0.0 {
                    bail!(
                        "{}: bad camera (fov {fov}, lensradius {lens}, focaldistance {focus})",
                        d.loc
                    );
                }
                self.coords
                    .insert("camera".into(), self.state.ctm.inverse());
                let spec = CameraSpec {
                    camera_from_world: self.state.ctm,
                    fov: fov as f32,
                    lens_radius: lens as f32,
                    focus: focus as f32,
                    loc: d.loc.clone(),
                };
                self.camera = Some(spec);
            }
            "Film" => {
                self.need_world(d, false)?;
                if kind != "rgb" {
                    self.warn(&d.loc, format!("Film \"{kind}\" treated as \"rgb\""));
                }
                let x = p.int("xresolution")?.unwrap_or(1280);
                let y = p.int("yresolution")?.unwrap_or(720);
                if !(1..=65536).contains(&x) || !(1..=65536).contains(&y) {
                    bail!("{}: bad film resolution {x} x {y}", d.loc);
                }
                self.resolution = (x as u32, y as u32);
                let _ = p.string("filename")?;
                for key in [
                    "cropwindow",
                    "pixelbounds",
                    "whitebalance",
                    "maxcomponentvalue",
                ] {
                    if p.has(key) {
                        bail!("{}: film parameter '{key}' is not supported (it would change the image)", d.loc);
                    }
                }
                if p.float("iso")?.is_some_and(|v| v != 100.0)
                    || p.float("exposuretime")?.is_some_and(|v| v != 1.0)
                {
                    bail!(
                        "{}: film iso/exposuretime other than 100/1 scale the image: not supported",
                        d.loc
                    );
                }
                if p.string("sensor")?.is_some_and(|s| s != "cie1931") {
                    bail!(
                        "{}: film sensor other than \"cie1931\" is not supported",
                        d.loc
                    );
                }
            }
            "Sampler" => {
                self.need_world(d, false)?;
                if let Some(n) = p.int("pixelsamples")? {
                    if n < 1 {
                        bail!("{}: pixelsamples must be positive", d.loc);
                    }
                    self.defaults.spp = n as u32;
                }
                self.warn(&d.loc, format!("Sampler \"{kind}\" ignored (mislab uses its own sampler; pixelsamples → spp)"));
            }
            "Integrator" => {
                self.need_world(d, false)?;
                if kind == "ambientocclusion" || kind == "aov" {
                    bail!(
                        "{}: integrator \"{kind}\" does not compute light transport: not supported",
                        d.loc
                    );
                }
                if let Some(n) = p.int("maxdepth")? {
                    if !(0..=10000).contains(&n) {
                        bail!("{}: bad maxdepth {n}", d.loc);
                    }
                    self.defaults.max_vertices = max_vertices_for_maxdepth(n as u32);
                }
                self.warn(&d.loc, format!("Integrator \"{kind}\" ignored (estimators are mislab's; maxdepth counts scattering events: max vertices = maxdepth + 2)"));
            }
            "PixelFilter" | "Accelerator" | "Option" | "MakeNamedMedium" => {
                p.mark_all_used();
                let what = if d.name == "PixelFilter" {
                    " (mislab uses a box pixel filter)"
                } else {
                    ""
                };
                self.warn(&d.loc, format!("{} \"{kind}\" ignored{what}", d.name));
            }
            "ColorSpace" => {
                if kind != "srgb" {
                    bail!(
                        "{}: colour space \"{kind}\" is not supported (only srgb)",
                        d.loc
                    );
                }
            }
            "Texture" => self.texture(d, dir)?,
            "MediumInterface" => {
                if d.strings.iter().any(|s| !s.is_empty()) {
                    bail!("{}: participating media are not supported", d.loc);
                }
            }
            "Attribute" => bail!("{}: Attribute (default parameters) is not supported", d.loc),
            "ObjectBegin" | "ObjectEnd" | "ObjectInstance" => {
                bail!("{}: object instancing is not supported", d.loc)
            }
            "LightSource" => {
                let why = match kind {
                    "point" | "spot" => {
                        self.need_world(d, true)?;
                        return self.delta_light(d, kind);
                    }
                    "goniometric" | "projection" => {
                        "a delta-position light with an image (goniometric diagram or projected \
                         picture): not implemented; of the delta-position lights only \"point\" \
                         and \"spot\" are"
                    }
                    "distant" => {
                        "a delta-direction light at infinity: mislab's light sampling and MIS \
                         assume emitters at finite positions"
                    }
                    "infinite" => {
                        self.need_world(d, true)?;
                        return self.env_light(d);
                    }
                    _ => "unknown light type",
                };
                bail!(
                    "{}: LightSource \"{kind}\" is not supported ({why}); supported: LightSource \"point\", \"spot\", \"infinite\" (constant L) and AreaLightSource \"diffuse\"",
                    d.loc
                )
            }
            "AreaLightSource" => {
                self.need_world(d, true)?;
                if kind != "diffuse" {
                    bail!(
                        "{}: area light \"{kind}\" is not supported (only \"diffuse\")",
                        d.loc
                    );
                }
                for key in ["filename", "power"] {
                    if p.has(key) {
                        bail!("{}: area light parameter '{key}' is not supported", d.loc);
                    }
                }
                let l = p.rgb("L")?.unwrap_or(Rgb::ONE);
                let scale = p.float("scale")?.unwrap_or(1.0) as f32;
                let two_sided = p.bool("twosided")?.unwrap_or(false);
                let radiance = l * scale;
                if !radiance.is_finite() || radiance.min_element() < 0.0 {
                    bail!(
                        "{}: area light radiance must be finite and non-negative",
                        d.loc
                    );
                }
                self.state.light = Some(Emission {
                    radiance,
                    two_sided,
                });
            }
            "MakeNamedMaterial" | "Material" => {
                self.need_world(d, true)?;
                let (name, ty) = if d.name == "Material" {
                    (format!("{kind}@{}", d.loc.line), kind.to_string())
                } else {
                    let ty = p.string("type")?.ok_or_else(|| {
                        anyhow!(
                            "{}: MakeNamedMaterial \"{kind}\" without \"string type\"",
                            d.loc
                        )
                    })?;
                    (kind.to_string(), ty.to_string())
                };
                let desc = match Loader::textured_material(
                    &self.textures,
                    &ty,
                    p,
                    &d.loc,
                    &mut self.warnings,
                ) {
                    Some(desc) => desc,
                    None => describe(&ty, p, &d.loc, &mut self.warnings)?,
                };
                self.materials.push(MatEntry {
                    name: name.clone(),
                    desc,
                    loc: d.loc.clone(),
                    index: None,
                });
                let idx = self.materials.len() - 1;
                if d.name == "Material" {
                    self.state.material = idx;
                } else if self.named.insert(name, idx).is_some() {
                    self.warn(&d.loc, format!("named material \"{kind}\" redefined"));
                }
            }
            "NamedMaterial" => {
                self.need_world(d, true)?;
                self.state.material = *self
                    .named
                    .get(kind)
                    .ok_or_else(|| anyhow!("{}: unknown named material \"{kind}\"", d.loc))?;
            }
            "Shape" => {
                self.need_world(d, true)?;
                self.shape(d, kind, dir)?;
            }
            other => bail!("{}: directive {other} is not supported", d.loc),
        }
        Ok(())
    }
}

/// Scene name for a path: its file stem, or its directory's name when the
/// stem is a generic `scene*`.
pub fn scene_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    if stem.starts_with("scene") {
        if let Some(d) = path
            .canonicalize()
            .ok()
            .as_deref()
            .and_then(Path::parent)
            .and_then(Path::file_name)
        {
            return d.to_string_lossy().to_string();
        }
    }
    stem
}

//! The scene: shapes, their materials and emitters, the camera, the BVH,
//! and defaults for rendering. Built with [`SceneBuilder`] by the built-in
//! scenes (`builtin`) and by the pbrt-v4 loader (`pbrt`); [`resolve`]
//! turns a scene name into one of them.

pub mod builtin;
pub mod env_furnace;
pub mod pbrt;
pub mod point_furnace;
pub mod textured;
pub mod zoo;

pub use textured::{BsdfAt, TexturedKind, TexturedMaterial};

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::geometry::{shadow_ray, Bvh, Hit, Ray, Shape, SurfacePoint};
use crate::light::{AreaLight, EnvLight, Lights, PointLight};
use crate::material::texture::ImageTexture;
use crate::material::Bsdf;
use crate::math::{Rgb, Vec2, Vec3};
use crate::rng::{hash_key, hash_str};

/// What a scene name refers to (`resolve`).
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSource {
    /// A built-in scene (`builtin::BUILTIN_SCENES`).
    Builtin(String),
    /// A pbrt-v4 file that exists.
    Pbrt(PathBuf),
}

/// Resolves a scene name without loading anything: a built-in name
/// (built-ins win over files of the same name), else a pbrt-v4 file
/// (`*.pbrt`). A relative path is looked up by [`find_file`]: under
/// `base_dir` (the folder of the file that names it: an experiment spec;
/// None on the command line, i.e. the working directory), then under
/// `MISLAB_SCENES`. Unknown names list the built-ins and suggest the
/// closest one.
pub fn resolve(name: &str, base_dir: Option<&Path>) -> Result<SceneSource> {
    if builtin::is_builtin(name) {
        return Ok(SceneSource::Builtin(name.to_string()));
    }
    let path = find_file(name, base_dir);
    let is_pbrt = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pbrt"));
    if is_pbrt {
        if !path.is_file() {
            bail!(
                "scene file {} does not exist (or is not a file)",
                path.display()
            );
        }
        return Ok(SceneSource::Pbrt(path));
    }
    if path.is_file() {
        bail!(
            "unsupported scene file {}: only pbrt-v4 files (*.pbrt) are read",
            path.display()
        );
    }
    let names: Vec<&str> = builtin::BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
    bail!(
        "unknown scene '{name}'{}: not a built-in scene ({}) nor a .pbrt file ({} does not exist)",
        crate::suggest::hint(name, &names),
        names.join(", "),
        path.display()
    )
}

/// The one search order for a relative path named in a scene or a spec:
/// absolute paths as they are; relative ones under `base` (the folder of
/// the naming file, or the working directory when None), then under
/// `pbrt::scenes_dir()` (`MISLAB_SCENES`). Returns the first candidate
/// when none exists, so that the error names the expected place.
pub fn find_file(p: &str, base: Option<&Path>) -> PathBuf {
    pbrt::resolve_scene_path(p, base)
}

impl SceneSource {
    /// Builds or loads the scene.
    pub fn load(&self) -> Result<Scene> {
        match self {
            SceneSource::Builtin(name) => {
                builtin::builtin(name).with_context(|| format!("building built-in scene '{name}'"))
            }
            SceneSource::Pbrt(path) => {
                pbrt::load(path).with_context(|| format!("loading scene file {}", path.display()))
            }
        }
    }

    /// The scene's identity for reference keys and the results store:
    /// `builtin:<name>`, or `file:<path>#<hash of the file's text>` (so
    /// that an edited file is a different scene).
    pub fn identity(&self) -> Result<String> {
        Ok(match self {
            SceneSource::Builtin(name) => format!("builtin:{name}"),
            SceneSource::Pbrt(path) => {
                let bytes = std::fs::read(path)
                    .with_context(|| format!("cannot read scene file {}", path.display()))?;
                format!(
                    "file:{}#{:016x}",
                    path.display(),
                    hash_key(&[hash_str(&String::from_utf8_lossy(&bytes))])
                )
            }
        })
    }
}

/// A scene by name or path, resolved from the working directory
/// ([`resolve`] with no base folder) and loaded.
pub fn load_scene(name_or_path: &str) -> Result<Scene> {
    resolve(name_or_path, None)?.load()
}

/// The closed form of a furnace (a closed sphere of albedo a emitting Le
/// everywhere inside): a path of n vertices contributes Le·a^(n−2) to
/// every pixel, all lengths together Le/(1 − a).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Furnace {
    pub le: f64,
    pub albedo: f64,
}

impl Furnace {
    /// Le·a^(n−2).
    pub fn per_length(&self, n: u32) -> f64 {
        self.le * self.albedo.powi(n as i32 - 2)
    }
}

/// What a reader of results needs to know about the scene without
/// loading it (recorded in the results store).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneFacts {
    /// Does the scene have delta materials (strategies then cover
    /// different paths)?
    pub has_delta: bool,
    /// The analytic answer, when the scene has one.
    pub analytic: Option<Furnace>,
    /// Does the scene have delta-position lights (`point`, `spot`), whose
    /// paths the strategies C[-1,j] cannot produce? (Absent in stores
    /// written before they existed: false.)
    #[serde(default, skip_serializing_if = "is_false")]
    pub delta_lights: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// `light` of a primitive that emits nothing.
pub const NO_LIGHT: u32 = u32::MAX;

/// Per-primitive data beside its shape.
#[derive(Clone, Copy, Debug)]
pub struct Prim {
    pub material: u32,
    pub light: u32,
}

/// Rendering defaults a scene brings (overridable on the command line and
/// in experiment specs).
#[derive(Clone, Copy, Debug)]
pub struct SceneDefaults {
    /// Maximum number of path vertices (camera and light vertex included).
    pub max_vertices: u32,
    pub spp: u32,
}

pub struct Scene {
    pub name: String,
    pub shapes: Vec<Shape>,
    pub prims: Vec<Prim>,
    pub materials: Vec<Box<dyn Bsdf>>,
    pub material_names: Vec<String>,
    pub lights: Lights,
    pub camera: Camera,
    pub bvh: Bvh,
    pub defaults: SceneDefaults,
    /// Degenerate triangles skipped while building.
    pub degenerate_triangles: usize,
    /// Things the loader ignored or approximated, one line each.
    pub warnings: Vec<String>,
    /// The analytic answer, when the scene has one (the furnace).
    pub analytic: Option<Furnace>,
    /// Per material: the image texture of its reflectance and the BSDF it
    /// feeds, if any (`materials[m]` is then a stand-in of the texture's
    /// mean; the BSDF at a point is [`Scene::bsdf`]).
    pub textures: Vec<Option<TexturedMaterial>>,
    /// Per primitive: the (u, v) of its three vertices; empty when no
    /// material is textured (nothing looks them up).
    pub uvs: Vec<[Vec2; 3]>,
    /// Per primitive: its [`Shape::winding_normal`], computed once at
    /// build (every closest hit needs it; `shapes` do not change after).
    winding: Vec<Vec3>,
}

impl Scene {
    /// The (u, v) at a hit: its primitive's vertex uvs blended with the
    /// hit's barycentrics (zero when the scene has no textures).
    #[inline]
    pub fn uv_at(&self, hit: &Hit) -> Vec2 {
        match self.uvs.get(hit.prim as usize) {
            Some(t) => t[0] * (1.0 - hit.b1 - hit.b2) + t[1] * hit.b1 + t[2] * hit.b2,
            None => Vec2::ZERO,
        }
    }

    /// Closest hit and its surface point.
    pub fn intersect(&self, ray: &Ray) -> Option<(Hit, SurfacePoint)> {
        let hit = self.bvh.intersect(&self.shapes, ray)?;
        Some((hit, self.surface_point(ray, &hit)))
    }

    /// The surface point of `hit` (a hit of `ray` on shape `hit.prim`),
    /// with the shape's winding normal from the scene.
    #[inline(always)]
    fn surface_point(&self, ray: &Ray, hit: &Hit) -> SurfacePoint {
        let i = hit.prim as usize;
        self.shapes[i].surface_point_with(ray, hit, self.winding[i])
    }

    /// The hit of `ray` on shape `prim` alone, for a ray whose closest hit
    /// is known to be `prim` (`transport::tape`): bit for bit what
    /// [`Scene::intersect`] gives, as the BVH's closest hit is that shape's
    /// own test (`geometry::bvh`). None if the shape is not hit.
    #[inline]
    pub fn intersect_known(&self, ray: &Ray, prim: u32) -> Option<(Hit, SurfacePoint)> {
        let hit = Hit {
            prim,
            ..self.shapes[prim as usize].intersect(ray)?
        };
        Some((hit, self.surface_point(ray, &hit)))
    }

    /// Is the segment between two surface points unoccluded? Always
    /// inlined (`#[inline]` was not taken): the connections call it with
    /// four vectors that a call passes through memory, and its shadow ray
    /// is a few dozen instructions.
    #[inline(always)]
    pub fn visible(&self, a: Vec3, na: Vec3, b: Vec3, nb: Vec3) -> bool {
        !self.bvh.occluded(&self.shapes, &shadow_ray(a, na, b, nb))
    }

    /// Recomputes the environment light's bounding sphere (and with it
    /// the light selection) for the current camera: call after moving the
    /// camera or widening its lens, which must stay inside the sphere
    /// (`light::infinite`). Nothing changes without an environment light.
    pub fn refit_environment(&mut self) -> Result<()> {
        let Some(env) = &self.lights.env else {
            return Ok(());
        };
        let env = environment_around(&self.shapes, &self.camera, env.radiance);
        self.lights = Lights::with_env(
            self.lights.lights.clone(),
            self.lights.points.clone(),
            Some(env),
        )?;
        Ok(())
    }

    pub fn has_delta_material(&self) -> bool {
        self.materials.iter().any(|m| m.is_delta())
    }

    /// The facts a results reader needs (`SceneFacts`).
    pub fn facts(&self) -> SceneFacts {
        SceneFacts {
            has_delta: self.has_delta_material(),
            analytic: self.analytic,
            delta_lights: self.lights.has_delta(),
        }
    }

    /// One line for listings.
    pub fn summary(&self) -> String {
        format!(
            "{}: {} primitives, {} materials, {} emitters (total power {:.4} W), {}x{}, {}",
            self.name,
            self.shapes.len(),
            self.materials.len(),
            self.lights.count(),
            self.lights.total_power(),
            self.camera.width,
            self.camera.height,
            if self.camera.is_pinhole() {
                "pinhole".to_string()
            } else {
                format!("lens radius {}", self.camera.lens_radius)
            }
        )
    }
}

/// The environment light of radiance `radiance` around the bounding
/// sphere of the shapes and the lens (the lens must lie inside it: a light
/// walk from the environment reaches every point inside with density
/// |cos θ|/(πr²), `light::infinite`): centre the box's centre, radius its
/// half-diagonal, 0.1 % larger (and at least 1e-3).
fn environment_around(shapes: &[Shape], camera: &Camera, radiance: Rgb) -> EnvLight {
    let mut b = shapes
        .iter()
        .fold(crate::geometry::Aabb::EMPTY, |b, s| b.union(&s.bounds()));
    let lens = Vec3::splat(camera.lens_radius);
    b = b.grow(camera.position - lens).grow(camera.position + lens);
    let center = b.centroid();
    let radius = (0.5 * (b.max - b.min).length() * 1.001).max(1e-3);
    EnvLight {
        radiance,
        center,
        radius,
    }
}

/// Emission of a primitive: radiance and sidedness.
#[derive(Clone, Copy, Debug)]
pub struct Emission {
    pub radiance: Rgb,
    pub two_sided: bool,
}

/// Collects shapes, materials and emitters; `build` makes the BVH.
pub struct SceneBuilder {
    name: String,
    shapes: Vec<Shape>,
    prims: Vec<Prim>,
    materials: Vec<Box<dyn Bsdf>>,
    material_names: Vec<String>,
    lights: Vec<AreaLight>,
    points: Vec<PointLight>,
    /// The constant environment radiance (the sum of every one added).
    env: Option<Rgb>,
    degenerate: usize,
    warnings: Vec<String>,
    textures: Vec<Option<TexturedMaterial>>,
    uvs: Vec<[Vec2; 3]>,
}

/// pbrt-v4's (u, v) of a triangle without per-vertex uv: (0, 0), (1, 0),
/// (1, 1).
pub const DEFAULT_TRIANGLE_UV: [Vec2; 3] = [Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::ONE];

impl SceneBuilder {
    pub fn new(name: &str) -> SceneBuilder {
        SceneBuilder {
            name: name.to_string(),
            shapes: Vec::new(),
            prims: Vec::new(),
            materials: Vec::new(),
            material_names: Vec::new(),
            lights: Vec::new(),
            points: Vec::new(),
            env: None,
            degenerate: 0,
            warnings: Vec::new(),
            textures: Vec::new(),
            uvs: Vec::new(),
        }
    }

    /// Adds a diffuse material whose reflectance is the image texture `t`.
    pub fn textured_material(&mut self, name: &str, t: std::sync::Arc<ImageTexture>) -> u32 {
        self.textured(
            name,
            TexturedMaterial {
                texture: t,
                kind: TexturedKind::Diffuse,
            },
        )
    }

    /// Adds a material whose reflectance is an image texture, of any
    /// [`TexturedKind`].
    pub fn textured(&mut self, name: &str, t: TexturedMaterial) -> u32 {
        let m = self.material(name, t.stand_in());
        self.textures.resize(m as usize + 1, None);
        self.textures[m as usize] = Some(t);
        m
    }

    /// Adds a material and returns its index.
    pub fn material(&mut self, name: &str, m: Box<dyn Bsdf>) -> u32 {
        self.materials.push(m);
        self.material_names.push(name.to_string());
        (self.materials.len() - 1) as u32
    }

    /// Adds a delta-position light (`point` or `spot`).
    pub fn point_light(&mut self, l: PointLight) {
        self.points.push(l);
    }

    /// Adds constant environment radiance L (pbrt-v4's `infinite` light
    /// with a constant `L`). Several add up: the sum of constant
    /// environments is one constant environment.
    pub fn environment(&mut self, radiance: Rgb) {
        self.env = Some(self.env.unwrap_or(Rgb::ZERO) + radiance);
    }

    pub fn warn(&mut self, w: String) {
        self.warnings.push(w);
    }

    fn push(&mut self, shape: Shape, material: u32, emission: Option<Emission>) {
        self.push_uv(shape, material, emission, DEFAULT_TRIANGLE_UV);
    }

    fn push_uv(&mut self, shape: Shape, material: u32, emission: Option<Emission>, uv: [Vec2; 3]) {
        if shape.is_degenerate() {
            self.degenerate += 1;
            return;
        }
        let prim = self.shapes.len() as u32;
        let mut light = NO_LIGHT;
        if let Some(e) = emission {
            if e.radiance.max_element() > 0.0 {
                light = self.lights.len() as u32;
                self.lights.push(AreaLight {
                    prim,
                    radiance: e.radiance,
                    two_sided: e.two_sided,
                    area: shape.area(),
                });
            }
        }
        self.shapes.push(shape);
        self.prims.push(Prim { material, light });
        self.uvs.push(uv);
    }

    /// Adds an indexed triangle mesh (indices in triples), optional
    /// per-vertex shading normals. Degenerate triangles are skipped and
    /// counted; an index out of range is an error.
    pub fn mesh(
        &mut self,
        positions: &[Vec3],
        indices: &[u32],
        normals: Option<&[Vec3]>,
        material: u32,
        emission: Option<Emission>,
    ) -> Result<()> {
        self.mesh_uv(positions, indices, normals, None, material, emission)
    }

    /// [`SceneBuilder::mesh`] with optional per-vertex (u, v) (pbrt's
    /// default [`DEFAULT_TRIANGLE_UV`] per triangle without them).
    pub fn mesh_uv(
        &mut self,
        positions: &[Vec3],
        indices: &[u32],
        normals: Option<&[Vec3]>,
        uvs: Option<&[Vec2]>,
        material: u32,
        emission: Option<Emission>,
    ) -> Result<()> {
        if let Some(uv) = uvs {
            if uv.len() != positions.len() {
                anyhow::bail!(
                    "triangle mesh has {} uv pairs for {} positions",
                    uv.len(),
                    positions.len()
                );
            }
        }
        if !indices.len().is_multiple_of(3) {
            anyhow::bail!(
                "triangle mesh has {} indices, not a multiple of 3",
                indices.len()
            );
        }
        if let Some(n) = normals {
            if n.len() != positions.len() {
                anyhow::bail!(
                    "triangle mesh has {} normals for {} positions",
                    n.len(),
                    positions.len()
                );
            }
        }
        for tri in indices.chunks_exact(3) {
            let mut p = [Vec3::ZERO; 3];
            let mut n = [Vec3::ZERO; 3];
            for k in 0..3 {
                let i = tri[k] as usize;
                if i >= positions.len() {
                    anyhow::bail!(
                        "triangle index {} out of range ({} positions)",
                        i,
                        positions.len()
                    );
                }
                p[k] = positions[i];
                if let Some(ns) = normals {
                    n[k] = ns[i].normalize_or_zero();
                }
            }
            let n = normals
                .map(|_| n)
                .filter(|n| n.iter().all(|v| v.length_squared() > 0.0));
            let uv = uvs.map_or(DEFAULT_TRIANGLE_UV, |uv| {
                [0, 1, 2].map(|k| uv[tri[k] as usize])
            });
            self.push_uv(Shape::Triangle { p, n }, material, emission, uv);
        }
        Ok(())
    }

    /// Adds a quad (a, b, c, d in order) as two triangles.
    pub fn quad(
        &mut self,
        a: Vec3,
        b: Vec3,
        c: Vec3,
        d: Vec3,
        material: u32,
        emission: Option<Emission>,
    ) {
        self.push(
            Shape::Triangle {
                p: [a, b, c],
                n: None,
            },
            material,
            emission,
        );
        self.push(
            Shape::Triangle {
                p: [a, c, d],
                n: None,
            },
            material,
            emission,
        );
    }

    pub fn sphere(&mut self, center: Vec3, radius: f32, material: u32, emission: Option<Emission>) {
        self.push(Shape::Sphere { center, radius }, material, emission);
    }

    pub fn build(self, camera: Camera, defaults: SceneDefaults) -> Result<Scene> {
        if self.shapes.is_empty() {
            anyhow::bail!("scene '{}' has no geometry", self.name);
        }
        let env = self
            .env
            .filter(|l| l.max_element() > 0.0)
            .map(|radiance| environment_around(&self.shapes, &camera, radiance));
        let lights = Lights::with_env(self.lights, self.points, env)
            .map_err(|e| anyhow::anyhow!("scene '{}': {e}", self.name))?;
        let bvh = Bvh::build(&self.shapes);
        let mut warnings = self.warnings;
        let mut textures = self.textures;
        textures.resize(self.materials.len(), None);
        // Only textured materials look up uvs.
        let uvs = if textures.iter().any(Option::is_some) {
            self.uvs
        } else {
            Vec::new()
        };
        if self.degenerate > 0 {
            warnings.push(format!("skipped {} degenerate triangles", self.degenerate));
        }
        let winding = self.shapes.iter().map(Shape::winding_normal).collect();
        Ok(Scene {
            name: self.name,
            shapes: self.shapes,
            prims: self.prims,
            materials: self.materials,
            material_names: self.material_names,
            lights,
            camera,
            bvh,
            defaults,
            degenerate_triangles: self.degenerate,
            warnings,
            analytic: None,
            textures,
            uvs,
            winding,
        })
    }
}

//! Render settings, from whichever source they come: the command line
//! (`render`, `bench`, `run --threads`), an experiment spec, or the scene
//! itself (a pbrt file's `Film` resolution, `Integrator` maxdepth,
//! `Sampler` pixelsamples and camera). Every source fills one
//! [`Overrides`], and one [`Overrides::validate`] holds every limit, so
//! that a value is accepted or refused alike wherever it is written.
//! [`Overrides::apply`] validates, applies the overrides to the scene's
//! camera and returns the effective [`Settings`]; the scene's own values
//! that are not overridden go through the same validation (named as the
//! scene's).

use std::ops::RangeInclusive;

use anyhow::{bail, Context, Result};

use crate::scene::Scene;

/// Path vertices, camera and light vertex included: a directly seen
/// light is 2; 64 is far beyond any converged path (the pyramid of 64
/// vertices has 2 141 strategies).
pub const MAX_VERTICES: RangeInclusive<u32> = 2..=64;
/// Largest image side, a guard against typos like 5120000x512.
pub const MAX_SIDE: u32 = 16384;
/// Largest pixel count (8192²).
pub use crate::image::MAX_PIXELS;
/// Samples per pixel of one render.
pub const SPP: RangeInclusive<u32> = 1..=1 << 24;
/// Worker threads.
pub const THREADS: RangeInclusive<usize> = 1..=1024;

/// Where a value comes from, for the error message: a command-line flag
/// (`--max-vertices`), a spec key (`'max_vertices'`) or the scene file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source<'a> {
    Cli,
    Spec,
    /// The scene's own value (its name).
    Scene(&'a str),
}

impl Source<'_> {
    /// The setting as the user wrote it: `spec_key` is the spec's name of
    /// it (`camera.aperture`), the flag is the last part with `-`.
    fn name(&self, spec_key: &str) -> String {
        match self {
            Source::Cli => {
                let last = spec_key.rsplit('.').next().unwrap_or(spec_key);
                format!("--{}", last.replace('_', "-"))
            }
            Source::Spec => format!("'{spec_key}'"),
            Source::Scene(scene) => format!("scene '{scene}': its {spec_key}"),
        }
    }
}

/// Settings that replace the scene's own (None: keep the scene's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// [width, height].
    pub resolution: Option<[u32; 2]>,
    pub max_vertices: Option<u32>,
    pub spp: Option<u32>,
    /// Lens radius in scene units (0 = pinhole).
    pub aperture: Option<f32>,
    /// Distance of the plane in focus, scene units.
    pub focus_distance: Option<f32>,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
}

/// The effective settings of a render, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub width: u32,
    pub height: u32,
    pub max_vertices: u32,
    pub spp: u32,
    pub aperture: f32,
    pub focus_distance: f32,
    pub threads: Option<usize>,
}

impl Overrides {
    /// Every limit of every setting. `source` names the values in the
    /// message (flag, spec key or scene).
    pub fn validate(&self, source: Source) -> Result<()> {
        let name = |k: &str| source.name(k);
        let hint = match source {
            Source::Scene(_) => " (override it on the command line or in the spec)",
            _ => "",
        };
        if let Some([w, h]) = self.resolution {
            if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE || w as u64 * h as u64 > MAX_PIXELS
            {
                bail!(
                    "{} {w}x{h} is out of range: each side in 1..={MAX_SIDE}, at most {MAX_PIXELS} pixels{hint}",
                    name("resolution")
                );
            }
        }
        if let Some(m) = self.max_vertices {
            if !MAX_VERTICES.contains(&m) {
                let why = match source {
                    Source::Scene(_) => " (a pbrt file's maxdepth counts bounces)",
                    _ => " (camera and light vertex included)",
                };
                bail!(
                    "{} {m} must lie in {}..={}{why}{hint}",
                    name("max_vertices"),
                    MAX_VERTICES.start(),
                    MAX_VERTICES.end()
                );
            }
        }
        if let Some(s) = self.spp {
            if !SPP.contains(&s) {
                bail!(
                    "{} {s} must lie in {}..={}{hint}",
                    name("spp"),
                    SPP.start(),
                    SPP.end()
                );
            }
        }
        if let Some(a) = self.aperture {
            if !(a.is_finite() && a >= 0.0) {
                bail!(
                    "{} {a}: the lens radius must be a finite number >= 0{hint}",
                    name("camera.aperture")
                );
            }
        }
        if let Some(f) = self.focus_distance {
            if !(f.is_finite() && f > 0.0) {
                bail!(
                    "{} {f}: the distance in focus must be a finite number > 0{hint}",
                    name("camera.focus_distance")
                );
            }
        }
        if let Some(t) = self.threads {
            if !THREADS.contains(&t) {
                bail!(
                    "{} {t} must lie in {}..={} (omit it to use all cores)",
                    name("threads"),
                    THREADS.start(),
                    THREADS.end()
                );
            }
        }
        Ok(())
    }

    /// The scene's own values for everything this does not override.
    fn scene_values(&self, scene: &Scene) -> Overrides {
        let c = &scene.camera;
        Overrides {
            resolution: self.resolution.is_none().then_some([c.width, c.height]),
            max_vertices: self
                .max_vertices
                .is_none()
                .then_some(scene.defaults.max_vertices),
            spp: self.spp.is_none().then_some(scene.defaults.spp),
            aperture: self.aperture.is_none().then_some(c.lens_radius),
            focus_distance: self.focus_distance.is_none().then_some(c.focus_distance),
            threads: None,
        }
    }

    /// Validates the overrides and the scene's values they leave, applies
    /// the overrides to the scene's camera (the resolution keeps the field
    /// of view of the shorter axis; the aperture keeps the focus distance)
    /// and returns the effective settings.
    pub fn apply(&self, scene: &mut Scene, source: Source) -> Result<Settings> {
        self.validate(source)?;
        self.scene_values(scene)
            .validate(Source::Scene(&scene.name))?;
        if let Some([w, h]) = self.resolution {
            scene.camera = scene.camera.with_resolution(w, h);
        }
        if let Some(a) = self.aperture {
            scene.camera.lens_radius = a;
            // the environment's bounding sphere must contain the new lens
            scene.refit_environment()?;
        }
        if let Some(f) = self.focus_distance {
            scene.camera.focus_distance = f;
        }
        let c = &scene.camera;
        Ok(Settings {
            width: c.width,
            height: c.height,
            max_vertices: self.max_vertices.unwrap_or(scene.defaults.max_vertices),
            spp: self.spp.unwrap_or(scene.defaults.spp),
            aperture: c.lens_radius,
            focus_distance: c.focus_distance,
            threads: self.threads,
        })
    }
}

/// A rayon pool of `threads` workers (None: all cores); the count is
/// validated like every other setting.
pub fn thread_pool(threads: Option<usize>, source: Source) -> Result<rayon::ThreadPool> {
    Overrides {
        threads,
        ..Default::default()
    }
    .validate(source)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(o: Overrides, s: Source) -> String {
        format!("{:#}", o.validate(s).unwrap_err())
    }

    #[test]
    fn one_set_of_limits_named_by_source() {
        let mv = |m| Overrides {
            max_vertices: Some(m),
            ..Default::default()
        };
        assert!(mv(2).validate(Source::Cli).is_ok() && mv(64).validate(Source::Spec).is_ok());
        assert!(err(mv(1), Source::Cli).starts_with("--max-vertices 1 must lie in 2..=64"));
        assert!(err(mv(65), Source::Spec).starts_with("'max_vertices' 65 must lie in 2..=64"));
        let e = err(mv(10001), Source::Scene("big"));
        assert!(e.contains("scene 'big'") && e.contains("maxdepth"), "{e}");
        let cam = |a, f| Overrides {
            aperture: Some(a),
            focus_distance: Some(f),
            ..Default::default()
        };
        assert!(cam(0.0, 1.0).validate(Source::Spec).is_ok());
        assert!(err(cam(-0.1, 1.0), Source::Cli).starts_with("--aperture -0.1"));
        assert!(err(cam(0.1, 0.0), Source::Spec).starts_with("'camera.focus_distance' 0"));
        assert!(cam(f32::NAN, 1.0).validate(Source::Spec).is_err());
        assert!(cam(0.1, f32::INFINITY).validate(Source::Spec).is_err());
        let res = |w, h| Overrides {
            resolution: Some([w, h]),
            ..Default::default()
        };
        assert!(res(8192, 8192).validate(Source::Cli).is_ok());
        assert!(res(16384, 16384).validate(Source::Cli).is_err());
        assert!(res(0, 4).validate(Source::Spec).is_err());
        let spp = Overrides {
            spp: Some(0),
            ..Default::default()
        };
        assert!(err(spp, Source::Cli).starts_with("--spp 0"));
        let t = |t| Overrides {
            threads: Some(t),
            ..Default::default()
        };
        assert!(t(1).validate(Source::Cli).is_ok());
        assert!(err(t(0), Source::Cli).starts_with("--threads 0"));
        assert!(t(100_000).validate(Source::Cli).is_err());
    }

    #[test]
    fn apply_overrides_and_checks_the_scenes_own_values() {
        let mut scene = crate::scene::builtin::builtin("furnace").unwrap();
        let o = Overrides {
            resolution: Some([8, 6]),
            aperture: Some(0.2),
            ..Default::default()
        };
        let s = o.apply(&mut scene, Source::Spec).unwrap();
        assert_eq!((s.width, s.height, s.aperture), (8, 6, 0.2));
        assert_eq!((s.max_vertices, s.spp), (8, 16), "the scene's defaults");
        assert_eq!(scene.camera.lens_radius, 0.2);
        scene.defaults.max_vertices = 10001;
        let e = format!(
            "{:#}",
            Overrides::default()
                .apply(&mut scene, Source::Cli)
                .unwrap_err()
        );
        assert!(e.contains("scene 'furnace': its max_vertices 10001"), "{e}");
        let o = Overrides {
            max_vertices: Some(5),
            ..Default::default()
        };
        assert_eq!(o.apply(&mut scene, Source::Cli).unwrap().max_vertices, 5);
    }
}

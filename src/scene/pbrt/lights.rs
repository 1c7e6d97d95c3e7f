//! `LightSource "point"` and `"spot"` of the pbrt-v4 loader: delta-position
//! lights (`light::point`) placed with the current transform.
//!
//! pbrt-v4's parameters and defaults: `I` (rgb, default 1 1 1), `scale`
//! (1), `power` (unset: I·scale as given; set to Φ > 0: I·scale·Φ/k_e with
//! k_e = 4π for a point light and 2π((1 − cos θ_s) + (cos θ_s − cos θ_e)/2)
//! for a spot, so that an I of rgb (1, 1, 1) emits Φ, pbrt-v4's
//! normalisation of an RGB illuminant), `from` (0 0 0), and for the spot
//! `to` (0 0 1), `coneangle` θ_e (30°) and `conedeltaangle` (5°,
//! θ_s = θ_e − conedeltaangle). `from` is transformed by the CTM as a
//! point, `to − from` as a direction (normalised).
//!
//! `LightSource "infinite"` with a constant `L` (`light::infinite`): `L`
//! (rgb only, as for area lights; default 1 1 1, pbrt-v4's default
//! illuminant), `scale` (1) and `illuminance` E_v (unset: L·scale; set
//! to E_v > 0: L·scale·E_v/π, pbrt-v4's normalisation, so that an L of
//! rgb (1, 1, 1) gives the illuminance E_v on an unoccluded upward
//! surface). The transform is irrelevant for a constant L. Environment
//! maps (`filename`) and `portal` are refused.

use super::build::{v3, Loader};
use super::parser::Directive;
use crate::light::{PointLight, Spot};
use crate::math::{Rgb, Vec3};
use anyhow::{bail, Result};

impl Loader {
    /// Adds the constant environment light of `LightSource "infinite"`.
    pub(super) fn env_light(&mut self, d: &Directive) -> Result<()> {
        let p = &d.params;
        for key in ["filename", "portal"] {
            if p.has(key) {
                bail!(
                    "{}: LightSource \"infinite\" with \"{key}\" is not supported (an environment map needs an importance-sampled distribution and its densities in every strategy; only a constant \"L\" is)",
                    p.loc(key).unwrap_or(&d.loc)
                );
            }
        }
        let l = p.rgb("L")?.unwrap_or(Rgb::ONE);
        let scale = p.float("scale")?.unwrap_or(1.0);
        let factor = match p.float("illuminance")? {
            Some(e) if e > 0.0 => scale * e / std::f64::consts::PI,
            _ => scale,
        };
        let radiance = l * factor as f32;
        if !radiance.is_finite() || radiance.min_element() < 0.0 {
            bail!(
                "{}: LightSource \"infinite\": L must be finite and non-negative",
                d.loc
            );
        }
        self.b.environment(radiance);
        Ok(())
    }

    /// Adds the `point` or `spot` light of directive `d`.
    pub(super) fn delta_light(&mut self, d: &Directive, kind: &str) -> Result<()> {
        let p = &d.params;
        let i = p.rgb("I")?.unwrap_or(Rgb::ONE);
        let scale = p.float("scale")?.unwrap_or(1.0);
        let power = p.float("power")?;
        let one = |name: &str, default: Vec3| -> Result<Vec3> {
            match p.vec3s(name, &["point3", "point"])? {
                None => Ok(default),
                Some(v) if v.len() == 1 => Ok(v[0]),
                Some(_) => bail!(
                    "{}: LightSource \"{kind}\": \"{name}\" needs exactly one point",
                    d.loc
                ),
            }
        };
        let from = one("from", Vec3::ZERO)?;
        let ctm = self.state.ctm;
        let position = v3(ctm.transform_point3(from.as_dvec3()));
        let spot = if kind == "spot" {
            let to = one("to", Vec3::Z)?;
            let axis = ctm.transform_vector3((to - from).as_dvec3());
            if !(axis.length() > 0.0) || !axis.is_finite() {
                bail!("{}: spot light with from = to (no direction)", d.loc);
            }
            let cone = p.float("coneangle")?.unwrap_or(30.0);
            let delta = p.float("conedeltaangle")?.unwrap_or(5.0);
            if !(cone > 0.0 && cone <= 180.0) || !(0.0..=cone).contains(&delta) {
                bail!(
                    "{}: spot light needs 0 < coneangle <= 180 and 0 <= conedeltaangle <= coneangle (got {cone}, {delta})",
                    d.loc
                );
            }
            Some(Spot::new(v3(axis.normalize()), cone as f32, delta as f32))
        } else {
            None
        };
        let k_e = match &spot {
            None => 4.0 * std::f64::consts::PI,
            Some(s) => s.solid_angle_integral() as f64,
        };
        let factor = match power {
            Some(phi) if phi > 0.0 => scale * phi / k_e,
            _ => scale,
        };
        let intensity = i * factor as f32;
        if !intensity.is_finite() || intensity.min_element() < 0.0 || !position.is_finite() {
            bail!(
                "{}: LightSource \"{kind}\": intensity and position must be finite, the intensity non-negative",
                d.loc
            );
        }
        self.b.point_light(PointLight {
            position,
            intensity,
            spot,
        });
        Ok(())
    }
}

//! pbrt-v4 materials → mislab BSDFs.
//!
//! - `diffuse`: `rgb reflectance` (default 0.5, clamped to [0, 1] with a
//!   warning as pbrt-v4 clamps it) → [`Diffuse`].
//! - `conductor`: pbrt-v4's conductor uses the Trowbridge–Reitz (GGX)
//!   distribution, so it maps to [`MicrofacetKind::Ggx`] with α = roughness
//!   (`remaproughness false`) or α = √roughness (`remaproughness true`, the
//!   default: pbrt-v4's roughness-to-alpha mapping); `eta`, `k` as `rgb`,
//!   as a named spectrum of [`super::named_spectra`] or as inline
//!   (λ, value) pairs, spectra projected to linear sRGB by
//!   [`super::spectral`]; each one missing is pbrt-v4's default,
//!   `metal-Cu-eta` / `metal-Cu-k` (silently, as pbrt-v4). Anisotropic
//!   roughness is an error. α < 1e-3 (pbrt-v4 treats it as perfectly
//!   smooth) becomes an ideal [`Mirror`] with the normal-incidence Fresnel
//!   reflectance, with a warning (mislab has no Fresnel mirror).
//! - `dielectric`: `float eta` (default 1.5; a one-number `spectrum eta`
//!   too; a named or tabulated spectrum becomes its luminance-weighted
//!   mean [`super::spectral::luminance_mean`], with a warning that its
//!   dispersion is dropped, once per named spectrum). α (from roughness
//!   as for the conductor) < 1e-3 → the smooth [`Dielectric`]; otherwise
//!   the rough [`RoughDielectric`] (Trowbridge–Reitz, Walter et al. 2007). A rough dielectric of eta 1
//!   is an error.
//! - `diffusetransmission`: `rgb reflectance` and `rgb transmittance`
//!   (pbrt-v4's defaults 0.25 each), both × `float scale` (default 1) →
//!   [`DiffuseTransmission`]; a warning when R + T exceeds 1 in a channel.
//! - `coateddiffuse`: approximated, with a warning on every such material
//!   saying so, by the analytic two-lobe BSDF of
//!   [`crate::material::coated_diffuse`] (GGX dielectric coat of α from
//!   `roughness` as for the conductor, anisotropic an error; `float eta`
//!   default 1.5, a one-number spectrum too; Ashikhmin–Shirley coupled
//!   Lambertian base of `rgb reflectance`, default 0.5, clamped to [0, 1]).
//!   pbrt-v4's random-walk parameters `thickness`, `albedo`, `g`,
//!   `maxdepth`, `nsamples` are ignored (named in the warning); α < 1e-3
//!   (pbrt-v4's default roughness 0: a smooth coat) is raised to 1e-3.
//! - `coatedconductor`: refused. pbrt-v4's layered BSDF is evaluated
//!   stochastically and its pdf has no closed form; every MIS weight in
//!   mislab needs exact densities of every strategy.
//! - A parameter given as a texture (`"texture reflectance" "name"`):
//!   refused here; the loader's `textures` module handles the one
//!   supported case first (a diffuse reflectance from an image texture).
//!
//! Refused and unknown types are an error naming the shape's and the
//! material's file:line when a shape uses them (a scene may define
//! materials it never uses).

use anyhow::{bail, Result};

use super::lexer::Loc;
use super::parser::{Params, Values};
use super::{named_spectra, spectral};
use crate::material::coated_diffuse::{coated_diffuse, COAT_MIN_ALPHA};
use crate::material::texture::ImageTexture;
use crate::material::{
    Bsdf, Conductor, Dielectric, Diffuse, DiffuseTransmission, Microfacet, MicrofacetKind, Mirror,
    RoughDielectric,
};
use crate::math::Rgb;

/// A validated material description.
#[derive(Clone, Debug, PartialEq)]
pub enum MatDesc {
    Diffuse(Rgb),
    Conductor {
        alpha: f32,
        eta: Rgb,
        k: Rgb,
    },
    /// A conductor too smooth for the microfacet model: ideal mirror with
    /// the normal-incidence Fresnel reflectance.
    SmoothConductor(Rgb),
    Dielectric(f32),
    RoughDielectric {
        alpha: f32,
        eta: f32,
    },
    DiffuseTransmission {
        reflectance: Rgb,
        transmittance: Rgb,
    },
    /// `coateddiffuse`'s analytic two-lobe stand-in
    /// ([`crate::material::coated_diffuse`]); `alpha` as given (the
    /// material raises it to its minimum).
    CoatedDiffuse {
        reflectance: Rgb,
        alpha: f32,
        eta: f32,
    },
    /// `diffuse` with an image-texture reflectance (`textures`); built by
    /// `SceneBuilder::textured_material`.
    TexturedDiffuse(std::sync::Arc<ImageTexture>),
}

impl MatDesc {
    pub fn build(&self) -> Box<dyn Bsdf> {
        match *self {
            MatDesc::Diffuse(r) => Box::new(Diffuse::new(r)),
            MatDesc::Conductor { alpha, eta, k } => Box::new(Conductor::new(
                Microfacet::new(MicrofacetKind::Ggx, alpha),
                eta,
                k,
            )),
            MatDesc::SmoothConductor(r) => Box::new(Mirror::new(r)),
            MatDesc::Dielectric(eta) => Box::new(Dielectric::new(eta)),
            MatDesc::RoughDielectric { alpha, eta } => Box::new(RoughDielectric::new(alpha, eta)),
            MatDesc::DiffuseTransmission {
                reflectance,
                transmittance,
            } => Box::new(DiffuseTransmission::new(reflectance, transmittance)),
            MatDesc::CoatedDiffuse {
                reflectance,
                alpha,
                eta,
            } => Box::new(coated_diffuse(reflectance, alpha, eta)),
            MatDesc::TexturedDiffuse(ref t) => Box::new(Diffuse::new(t.mean())),
        }
    }
    /// Oriented materials (inside ≠ outside): the dielectrics.
    pub fn is_dielectric(&self) -> bool {
        matches!(
            self,
            MatDesc::Dielectric(_) | MatDesc::RoughDielectric { .. }
        )
    }
}

/// Conductor Fresnel reflectance at normal incidence, per channel:
/// ((η−1)² + k²) / ((η+1)² + k²).
pub fn conductor_f0(eta: Rgb, k: Rgb) -> Rgb {
    let num = (eta - Rgb::ONE) * (eta - Rgb::ONE) + k * k;
    let den = (eta + Rgb::ONE) * (eta + Rgb::ONE) + k * k;
    num / den.max(Rgb::splat(1e-6))
}

/// An RGB albedo clamped to [0, 1] per channel as pbrt-v4 does (its
/// diffuse material clamps the reflectance it evaluates), with a warning
/// naming the parameter's file and line when it changes anything; an
/// error when a value is not finite.
fn clamp_unit(v: Rgb, at: &Loc, what: &str, warnings: &mut Vec<String>) -> Result<Rgb> {
    if !v.is_finite() {
        bail!("{at}: {what} {v:?} is not finite");
    }
    let c = v.clamp(Rgb::ZERO, Rgb::ONE);
    if c != v {
        warnings.push(format!(
            "{at}: {what} [{} {} {}] clamped to [{} {} {}] (pbrt-v4 clamps reflectance to [0, 1])",
            v.x, v.y, v.z, c.x, c.y, c.z
        ));
    }
    Ok(c)
}

/// A spectral parameter's value: a constant, or a (λ, value) table (a
/// named one, or inline pairs) with how it was written (for messages).
enum Spectrum {
    Constant(f64),
    Table {
        what: String,
        table: std::borrow::Cow<'static, [f32]>,
    },
}

/// Reads a `spectrum`-typed parameter: a name of
/// [`named_spectra::NAMED`], one number (a constant), or (λ, value) pairs
/// with λ strictly increasing. Anything else (an unknown name, which
/// pbrt-v4 would read as a spectrum file) is an error naming the
/// parameter's file:line and the known names.
fn spectrum(p: &Params, name: &str) -> Result<Option<Spectrum>> {
    let Some(q) = p.get(name) else {
        return Ok(None);
    };
    let at = &q.loc;
    let decl = q.decl();
    Ok(Some(match &q.values {
        Values::Str(v) if v.len() == 1 => match named_spectra::lookup(&v[0]) {
            Some(t) => Spectrum::Table {
                what: format!("\"{}\"", v[0]),
                table: t.into(),
            },
            None => bail!(
                "{at}: \"{decl}\": unknown named spectrum \"{}\" (spectrum files are not supported); the known names are: {}",
                v[0],
                named_spectra::known_names()
            ),
        },
        Values::Num(v) if v.len() == 1 => Spectrum::Constant(v[0]),
        Values::Num(v) if v.len() >= 4 && v.len() % 2 == 0 => {
            let table: Vec<f32> = v.iter().map(|x| *x as f32).collect();
            let ok = table.iter().all(|x| x.is_finite())
                && table.chunks(2).all(|c| c[0] > 0.0 && c[1] >= 0.0)
                && table.chunks(2).zip(table.chunks(2).skip(1)).all(|(a, b)| a[0] < b[0]);
            if !ok {
                bail!("{at}: \"{decl}\": (wavelength, value) pairs need finite positive wavelengths in increasing order and non-negative values");
            }
            Spectrum::Table {
                what: format!("[{} pairs]", table.len() / 2),
                table: table.into(),
            }
        }
        _ => bail!(
            "{at}: \"{decl}\": expected a named spectrum, one number, or (wavelength, value) pairs"
        ),
    }))
}

/// A conductor's `eta` or `k` in linear sRGB: `rgb`/`color` as given; a
/// spectrum projected by [`spectral::table_to_rgb`] (a negative channel,
/// possible for a spectrum with sharp features, clamped to 0 with a
/// warning); absent: the named spectrum `default` (pbrt-v4's copper).
fn conductor_rgb(
    p: &Params,
    name: &str,
    default: &str,
    loc: &Loc,
    warnings: &mut Vec<String>,
) -> Result<Rgb> {
    let table = match p.ty(name) {
        None => named_spectra::lookup(default).expect("pbrt-v4's default conductor spectra"),
        Some("spectrum") => match spectrum(p, name)? {
            Some(Spectrum::Constant(c)) if c >= 0.0 && (c as f32).is_finite() => {
                return Ok(Rgb::splat(c as f32))
            }
            Some(Spectrum::Constant(c)) => bail!(
                "{}: conductor {name} {c} must be finite and non-negative",
                p.loc(name).unwrap_or(loc)
            ),
            Some(Spectrum::Table { table, what }) => {
                let rgb = spectral::table_to_rgb(&table);
                // a spectrum ≈ 0 (the k of MgO, TiO2) leaves up to -7e-5
                if rgb.min_element() < -1e-3 {
                    let at = p.loc(name).unwrap_or(loc);
                    warnings.push(format!(
                        "{at}: conductor \"spectrum {name}\" {what} projects to linear sRGB {rgb:?}: negative channels clamped to 0"
                    ));
                }
                return Ok(rgb.max(Rgb::ZERO));
            }
            None => unreachable!("{name} is present"),
        },
        Some(_) => {
            let v = p.rgb(name)?.expect("present");
            if !v.is_finite() || v.min_element() < 0.0 {
                bail!(
                    "{}: conductor {name} {v:?} must be finite and non-negative",
                    p.loc(name).unwrap_or(loc)
                );
            }
            return Ok(v);
        }
    };
    Ok(spectral::table_to_rgb(table))
}

/// pbrt-v4's α below which a microfacet surface is treated as smooth.
const SMOOTH_ALPHA: f32 = 1e-3;

/// α from `roughness` (or equal `uroughness`/`vroughness`) and
/// `remaproughness` (default true: α = √roughness).
fn alpha(p: &Params, loc: &Loc) -> Result<f32> {
    let r = roughness(p, loc)?;
    let remap = p.bool("remaproughness")?.unwrap_or(true);
    Ok(if remap { r.sqrt() } else { r })
}

fn roughness(p: &Params, loc: &Loc) -> Result<f32> {
    let r = p.float("roughness")?.unwrap_or(0.0);
    let u = p.float("uroughness")?.unwrap_or(r);
    let v = p.float("vroughness")?.unwrap_or(r);
    if (u - v).abs() > 1e-6 * u.abs().max(v.abs()).max(1.0) {
        bail!("{loc}: anisotropic roughness (uroughness {u} ≠ vroughness {v}) is not supported");
    }
    if !(u >= 0.0 && (u as f32).is_finite()) {
        bail!("{loc}: roughness must be a non-negative number within f32 range, got {u}");
    }
    Ok(u as f32)
}

/// Converts a material of type `ty`. `Ok(Err(msg))` is a material mislab
/// cannot render (reported when a shape uses it); `Err` a malformed one.
/// Warnings (approximations) are appended to `warnings`.
pub fn describe(
    ty: &str,
    p: &Params,
    loc: &Loc,
    warnings: &mut Vec<String>,
) -> Result<std::result::Result<MatDesc, String>> {
    for key in ["displacement", "normalmap"] {
        if p.has(key) {
            bail!(
                "{}: material parameter '{key}' is not supported (it would change the image)",
                p.loc(key).unwrap_or(loc)
            );
        }
    }
    if let Some(t) = p.0.iter().find(|q| q.ty == "texture") {
        p.mark_all_used();
        return Ok(Err(format!(
            "{}: texture-valued \"{}\" is not supported (mislab's materials are constant per primitive: no texture lookup at hit points); give a constant value",
            t.loc,
            t.decl()
        )));
    }
    let desc = match ty {
        "diffuse" => {
            let r = p.rgb("reflectance")?.unwrap_or(Rgb::splat(0.5));
            let at = p.loc("reflectance").unwrap_or(loc);
            MatDesc::Diffuse(clamp_unit(r, at, "diffuse reflectance", warnings)?)
        }
        "conductor" => {
            if p.has("reflectance") {
                bail!("{loc}: conductor with 'reflectance' is not supported (give rgb eta and k)");
            }
            let eta = conductor_rgb(p, "eta", "metal-Cu-eta", loc, warnings)?;
            let k = conductor_rgb(p, "k", "metal-Cu-k", loc, warnings)?;
            let alpha = alpha(p, loc)?;
            if alpha < SMOOTH_ALPHA {
                let f0 = conductor_f0(eta, k);
                warnings.push(format!(
                    "{loc}: smooth conductor (alpha {alpha}) approximated by an ideal mirror of reflectance {f0:?} (no Fresnel falloff)"
                ));
                MatDesc::SmoothConductor(f0)
            } else {
                MatDesc::Conductor { alpha, eta, k }
            }
        }
        "dielectric" => {
            let eta = match p.ty("eta") {
                None => 1.5,
                Some("spectrum") => match spectrum(p, "eta")? {
                    Some(Spectrum::Constant(e)) => e,
                    Some(Spectrum::Table { what, table }) => {
                        let eta = spectral::luminance_mean(|l| spectral::eval(&table, l));
                        let decl = format!("\"spectrum eta\" {what}");
                        // once per named spectrum; inline tables each time
                        let named = what.starts_with('"');
                        if !spectral::is_constant(&table)
                            && (!named || !warnings.iter().any(|w| w.contains(&decl)))
                        {
                            let at = p.loc("eta").unwrap_or(loc);
                            warnings.push(format!(
                                "{at}: dielectric {decl}: dispersion dropped (mislab renders RGB with one eta per dielectric): eta = {eta:.5}, the spectrum's luminance-weighted mean{}",
                                if named { " (not repeated for other materials with this spectrum)" } else { "" }
                            ));
                        }
                        eta
                    }
                    None => unreachable!("eta is present"),
                },
                Some(_) => p.float("eta")?.unwrap_or(1.5),
            };
            // checked as the f32 the material keeps (3.4e39 is infinite there)
            if !(eta as f32 > 0.0 && (eta as f32).is_finite()) {
                bail!(
                    "{loc}: dielectric eta must be a positive number within f32 range, got {eta}"
                );
            }
            let alpha = alpha(p, loc)?;
            if alpha < SMOOTH_ALPHA {
                MatDesc::Dielectric(eta as f32)
            } else if eta == 1.0 {
                bail!("{loc}: a rough dielectric of eta 1 (an index-matched interface) is not supported");
            } else {
                MatDesc::RoughDielectric {
                    alpha,
                    eta: eta as f32,
                }
            }
        }
        "diffusetransmission" => {
            let scale = p.float("scale")?.unwrap_or(1.0) as f32;
            let r = p.rgb("reflectance")?.unwrap_or(Rgb::splat(0.25)) * scale;
            let t = p.rgb("transmittance")?.unwrap_or(Rgb::splat(0.25)) * scale;
            if !(r.is_finite() && t.is_finite() && r.min_element() >= 0.0 && t.min_element() >= 0.0)
            {
                bail!("{loc}: diffusetransmission reflectance and transmittance must be finite and non-negative");
            }
            if (r + t).max_element() > 1.0 {
                warnings.push(format!(
                    "{loc}: diffusetransmission with reflectance + transmittance {:?} > 1 creates energy",
                    r + t
                ));
            }
            MatDesc::DiffuseTransmission {
                reflectance: r,
                transmittance: t,
            }
        }
        "coateddiffuse" => coated_diffuse_desc(p, loc, warnings)?,
        "coatedconductor" => {
            p.mark_all_used();
            return Ok(Err(format!(
                "material type '{ty}' is not supported: pbrt-v4's layered BSDF is evaluated stochastically and has no closed-form pdf, and mislab's MIS weights need exact densities (refused rather than approximated; only coateddiffuse has an analytic stand-in)"
            )));
        }
        other => {
            p.mark_all_used();
            return Ok(Err(format!("material type '{other}' is not supported")));
        }
    };
    Ok(Ok(desc))
}

/// `coateddiffuse` → [`MatDesc::CoatedDiffuse`], with the warning that it
/// is an approximation (see the module doc).
fn coated_diffuse_desc(p: &Params, loc: &Loc, warnings: &mut Vec<String>) -> Result<MatDesc> {
    let r = p.rgb("reflectance")?.unwrap_or(Rgb::splat(0.5));
    let at = p.loc("reflectance").unwrap_or(loc);
    let reflectance = clamp_unit(r, at, "coateddiffuse reflectance", warnings)?;
    let eta = spectrum_or_float(p, "eta")?.unwrap_or(1.5);
    if !(eta as f32 > 0.0 && (eta as f32).is_finite()) {
        bail!("{loc}: coateddiffuse eta must be a positive number within f32 range, got {eta}");
    }
    let alpha = alpha(p, loc)?;
    let ignored: Vec<&str> = ["thickness", "albedo", "g", "maxdepth", "nsamples"]
        .into_iter()
        .filter(|k| p.has(k))
        .collect();
    for k in ["thickness", "albedo", "g", "maxdepth", "nsamples"] {
        let _ = p.get(k);
    }
    warnings.push(format!(
        "{loc}: coateddiffuse approximated by mislab's analytic two-lobe BSDF (GGX dielectric coat of eta {eta} + Ashikhmin–Shirley coupled Lambertian base), not pbrt-v4's stochastic layered BSDF: the image differs from pbrt-v4's; pbrt-v4's random-walk parameters thickness, albedo, g, maxdepth, nsamples are ignored ({}){}",
        if ignored.is_empty() { "none given".to_string() } else { format!("given: {}", ignored.join(", ")) },
        if alpha < COAT_MIN_ALPHA {
            format!("; coat alpha {alpha} (smooth) raised to {COAT_MIN_ALPHA}")
        } else {
            String::new()
        }
    ));
    Ok(MatDesc::CoatedDiffuse {
        reflectance,
        alpha: alpha.max(COAT_MIN_ALPHA),
        eta: eta as f32,
    })
}

/// A `float` parameter or a one-number `spectrum` (a constant); a tabulated
/// or named spectrum is an error (no dispersion in a coat).
fn spectrum_or_float(p: &Params, name: &str) -> Result<Option<f64>> {
    match p.ty(name) {
        None => Ok(None),
        Some("spectrum") => match spectrum(p, name)? {
            Some(Spectrum::Constant(e)) => Ok(Some(e)),
            Some(Spectrum::Table { what, .. }) => bail!(
                "{}: coateddiffuse \"spectrum {name}\" {what}: only a constant eta is supported for the coat",
                p.loc(name).expect("present")
            ),
            None => unreachable!("{name} is present"),
        },
        Some(_) => p.float(name),
    }
}

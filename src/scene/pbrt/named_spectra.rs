//! pbrt-v4's named spectra for conductor `eta`/`k` and dielectric `eta`
//! (`"spectrum eta" "metal-Au-eta"`, `"spectrum eta" "glass-BK7"`), as
//! measured tables, and the CIE D65 illuminant that [`super::spectral`]
//! weights them with.
//!
//! Provenance (data only, no code): the numbers are those of pbrt-v4's
//! `src/pbrt/util/spectrum.cpp` (github.com/mmp/pbrt-v4, commit 5f7a6068),
//! which takes them from refractiveindex.info (public domain, CC0): the
//! metals' complex refractive index η + i k and the glasses' η (Schott
//! catalogue dispersion formulas sampled there). Each table is
//! interleaved (λ in nm, value) pairs with λ increasing, as in pbrt-v4.
//! pbrt-v4's names `glass-F5`, `glass-F10`, `glass-F11` refer to its SF5,
//! SF10, SF11 tables; the same here. `CIE_D65` is the CIE standard
//! illuminant D65 (relative spectral power, 100 at 560 nm) at 5 nm from
//! 360 to 830 nm, from the same file (CIE 15:2004 values).
//!
//! pbrt-v4 defines other named spectra (the `stdillum-*` illuminants and
//! camera sensor curves); they are not material parameters and are not
//! listed here.
//!
//! The metals' tables are in `metals`, the glasses' in `glasses`; the
//! names, the lookup and D65 here.

#![allow(clippy::excessive_precision, clippy::approx_constant)]

mod glasses;
mod metals;

pub use glasses::{
    GLASS_BAF10, GLASS_BK7, GLASS_FK51A, GLASS_LASF9, GLASS_SF10, GLASS_SF11, GLASS_SF5,
};
pub use metals::{
    AG_ETA, AG_K, AL_ETA, AL_K, AU_ETA, AU_K, CUZN_ETA, CUZN_K, CU_ETA, CU_K, MGO_ETA, MGO_K,
    TIO2_ETA, TIO2_K,
};

/// Every named spectrum accepted for `eta` / `k`, with its table.
pub const NAMED: &[(&str, &[f32])] = &[
    ("metal-Ag-eta", AG_ETA),
    ("metal-Ag-k", AG_K),
    ("metal-Al-eta", AL_ETA),
    ("metal-Al-k", AL_K),
    ("metal-Au-eta", AU_ETA),
    ("metal-Au-k", AU_K),
    ("metal-Cu-eta", CU_ETA),
    ("metal-Cu-k", CU_K),
    ("metal-CuZn-eta", CUZN_ETA),
    ("metal-CuZn-k", CUZN_K),
    ("metal-MgO-eta", MGO_ETA),
    ("metal-MgO-k", MGO_K),
    ("metal-TiO2-eta", TIO2_ETA),
    ("metal-TiO2-k", TIO2_K),
    ("glass-BK7", GLASS_BK7),
    ("glass-BAF10", GLASS_BAF10),
    ("glass-FK51A", GLASS_FK51A),
    ("glass-LASF9", GLASS_LASF9),
    ("glass-F5", GLASS_SF5),
    ("glass-F10", GLASS_SF10),
    ("glass-F11", GLASS_SF11),
];

/// The table of a named spectrum, if pbrt-v4 defines it for materials.
pub fn lookup(name: &str) -> Option<&'static [f32]> {
    NAMED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The known names, comma-separated (for error messages).
pub fn known_names() -> String {
    NAMED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

pub const CIE_D65: [f32; 95] = [
    46.638302, 49.363701, 52.0891, 51.032299, 49.975498, 52.311798, 54.648201, 68.7015, 82.754898,
    87.120399, 91.486, 92.4589, 93.431801, 90.056999, 86.682297, 95.773598, 104.864998, 110.935997,
    117.008003, 117.410004, 117.811996, 116.335999, 114.861, 115.391998, 115.922997, 112.366997,
    108.810997, 109.082001, 109.353996, 108.578003, 107.802002, 106.295998, 104.790001, 106.238998,
    107.689003, 106.046997, 104.404999, 104.224998, 104.045998, 102.023003, 100.0, 98.167099,
    96.334198, 96.061096, 95.788002, 92.236801, 88.6856, 89.345901, 90.006203, 89.802597,
    89.599098, 88.648903, 87.6987, 85.493599, 83.288597, 83.493896, 83.699203, 81.862999,
    80.026802, 80.120697, 80.2146, 81.246201, 82.277802, 80.280998, 78.284203, 74.002701,
    69.721298, 70.665199, 71.6091, 72.978996, 74.348999, 67.976501, 61.604, 65.744797, 69.885597,
    72.486298, 75.086998, 69.339798, 63.592701, 55.005402, 46.418201, 56.611801, 66.805397,
    65.094101, 63.382801, 63.843399, 64.304001, 61.877899, 59.4519, 55.705399, 51.959, 54.699799,
    57.440601, 58.876499, 60.3125,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_are_pairs_with_increasing_wavelengths_over_the_visible() {
        for (name, t) in NAMED {
            assert!(t.len() % 2 == 0 && t.len() >= 40, "{name}");
            let l: Vec<f32> = t.iter().step_by(2).copied().collect();
            assert!(l.windows(2).all(|w| w[0] < w[1]), "{name}");
            assert!(l[0] <= 380.0 && *l.last().unwrap() >= 760.0, "{name}");
            assert!(t.iter().all(|v| v.is_finite() && *v >= 0.0), "{name}");
        }
        assert_eq!(CIE_D65[(560 - 360) / 5], 100.0);
    }
}

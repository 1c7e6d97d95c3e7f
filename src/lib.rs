//! mislab: a research harness for bidirectional path tracing.
//!
//! Every sampling strategy C_{i,j} and every way of combining them,
//! rendered, measured and checked. The mathematics and the notation are in
//! docs/notation.md.
//!
//! # Module map
//!
//! In layer order; a module uses only those above it.
//!
//! - [`math`]: vectors (glam), RGB triples, orthonormal frames, constants.
//! - [`rng`]: random streams derived from a tuple of integers by a hash.
//! - [`suggest`]: "did you mean …?" for mistyped scene and estimator names.
//! - [`sampling`]: warps from the unit square (disk, hemisphere, cone,
//!   triangle, sphere) with their densities; discrete distributions.
//! - [`image`]: images, linear EXR files, PNG previews.
//! - [`geometry`]: rays; [`geometry::shape`] triangles and spheres;
//!   [`geometry::bvh`] the SAH bounding volume hierarchy.
//! - [`material`]: the [`material::Bsdf`] trait and one file per BSDF
//!   (`diffuse`, `diffuse_transmission`, `phong`, `mirror`, `dielectric`,
//!   `rough_dielectric`, `microfacet`, `conductor`, `sum`); `texture`, image
//!   textures for a diffuse reflectance.
//! - [`lpe`]: light path expressions over the vertex classes L, D, G, S,
//!   E, compiled into one automaton (path classes; `parse`, `dfa`).
//! - [`light`]: diffuse area emitters, light sampling p(y) = L(y)/L.
//! - [`camera`]: the thin-lens camera, the lens vertex y_0, the importance W_e.
//! - [`scene`]: shapes, materials, emitters, camera and BVH together;
//!   [`scene::builtin`] the built-in scenes; [`scene::pbrt`] the pbrt-v4
//!   loader (`lexer`, `parser`, `ply`, `materials`, `textures`, `build`, `shapes`);
//!   [`scene::resolve`] the one resolver of scene names and paths.
//! - [`settings`]: render settings from every source (flags, specs, scene
//!   files) with one validation; the thread pool.
//! - [`transport`]: light transport: [`transport::vertex`] path vertices
//!   and their densities; the two walks (private `walk`);
//!   [`transport::bdpt`] the strategies C_{i,j} of one pixel sample;
//!   [`transport::strategy`] the type C_{i,j}; [`transport::mis`] path
//!   densities p_s and the generic MIS weights; [`transport::recursive`]
//!   O(1) balance and power weights; [`transport::estimator`] the
//!   estimator names; [`transport::plan`] what a render asks of the
//!   strategies (plan, sink); [`transport::defect`] the negative controls'
//!   fault injection (feature `negative-controls`);
//!   [`mod@transport::render`] the render loop, the film and the strategy
//!   pyramid.
//! - [`stats`]: [`stats::accum`] streaming per-pixel accumulators;
//!   [`stats::chi2`] the χ² goodness-of-fit test of samplers;
//!   [`stats::sidak`] the Šidák correction.
//! - [`experiment`]: [`experiment::spec`] experiment specs;
//!   [`experiment::prepared`] a spec's scene and settings, validated;
//!   [`mod@experiment::run`] independent seeded runs (their accumulators and
//!   checkpoints in the private `checkpoint`); [`experiment::reference`]
//!   the cached reference image; [`experiment::results`] the results store's
//!   layout, schema version, summary and its typed reader (its writer is the
//!   private `store`); [`experiment::outdir`] the output folder: normalised,
//!   locked, replaced only when it is mislab's;
//!   [`experiment::shard`] units of work, their assignment to shards and
//!   `run --shard K/N`; [`experiment::unit_file`] a unit's file in a shard;
//!   [`experiment::merge`] shards into the store, bit-identical to one machine.
//! - [`check`]: statistical unbiasedness tests of a results store:
//!   [`check::data`] what it reads (the store only), [`check::welch`]
//!   estimates, blocks and Welch's t,
//!   [`check::suite`] the four tests, [`check::report`] the outcome,
//!   [`check::golden`] the regression against a trusted build's runs.
//! - [`plot`]: charts, image sheets and the HTML/Markdown report of a
//!   results store (private modules, one per chart or sheet: `charts` (the
//!   convergence charts), `efficiency`, `variance_by_length`, `classes`,
//!   `decomposition`, `estimators`, `optimum`, `check`, `pyramid`, `sheet`;
//!   and `spread`, `colour`, `report`, `viewer`).
//! - [`metrics`]: image difference metrics of a test image against a
//!   reference (MSE, relMSE, MAE; [`metrics::flip`] LDR-FLIP), used by
//!   `mislab compare`.
//!
//! The binary (`src/main.rs`) parses arguments and dispatches to the
//! binary-private `cli` modules, one per command (`render`, `list`, `run` /
//! `reference` / `show` in `experiment`, `compare`, `plot`, `check`, `golden`,
//! `bench` with `rays`, `completions`; `output` the exit codes and JSON
//! output).

// `!(x > 0.0)` is used on purpose throughout: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod camera;
pub mod check;
pub mod experiment;
pub mod geometry;
pub mod image;
pub mod light;
pub mod lpe;
pub mod material;
pub mod math;
pub mod metrics;
pub mod plot;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod settings;
pub mod stats;
pub mod suggest;
pub mod transport;

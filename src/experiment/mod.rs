//! The experiment harness: specs, repeated independent seeded runs,
//! per-pixel statistics against a reference, and the results store.
//!
//! `spec` (the file format) → `prepared` (the spec's scene and settings,
//! validated) → `reference` (I*, cached) and `run` (the runs, folded into
//! `checkpoint::Accum`) → `store` (the images and figures written) →
//! `results` (the store's layout and its one typed reader); `outdir`
//! (the output folder: normalised, locked, replaced only when mislab's);
//! `classes` (the path classes' images and figures); `decomposition` and
//! `optimum` (the variance decomposition, the distance to `optimal`).

mod checkpoint;
pub mod classes;
pub mod decomposition;
pub mod interrupt;
pub mod merge;
pub mod optimum;
pub mod outdir;
pub mod pilot_cost;
pub mod prepared;
pub mod reference;
pub mod results;
pub mod run;
pub mod shard;
pub mod spec;
mod store;
pub mod unit_file;

pub use prepared::Prepared;
pub use results::{Results, Summary};
pub use run::{run, RunOptions};
pub use spec::Spec;

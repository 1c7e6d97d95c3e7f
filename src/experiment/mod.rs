//! The experiment harness: specs, repeated independent seeded runs,
//! per-pixel statistics against a reference, and the results store.

pub mod merge;
pub mod reference;
pub mod results;
pub mod run;
pub mod shard;
pub mod spec;
mod store;
pub mod unit_file;

pub use results::{Results, Summary};
pub use run::{run, RunOptions};
pub use spec::Spec;

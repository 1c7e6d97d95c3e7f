//! The experiment harness: specs, repeated independent seeded runs,
//! per-pixel statistics against a reference, and the results store.

pub mod reference;
pub mod results;
pub mod run;
pub mod spec;
mod store;

pub use results::{Results, Summary};
pub use run::{run, RunOptions};
pub use spec::Spec;

//! Implementations of the `mislab` subcommands (binary-private).
//!
//! - `render`: one scene, one estimator → EXR + PNG preview (+ pyramid).
//! - `bench`: throughput and peak memory of whole renders, side by side with SmallVCM;
//!   `bench rays` (`rays`, files in `rayfile`): the BVH alone on rays from a file.
//! - `list`: built-in scenes and estimator name forms.
//! - `experiment`: `run`, `reference` and `show` from experiment specs.
//! - `compare`: two EXRs → image and block means, ratios.
//! - `plot`: charts and report of a results folder.
//! - `check`: statistical unbiasedness checks of a results folder.
//! - `golden`: `golden save`, the runs of a trusted build for `check --golden`.
//! - `completions`: shell completion scripts (clap_complete).
//! - `output`: exit codes, JSON output, the broken-pipe behaviour.
//! - `merge`: the shards of a sharded experiment into its results store.
//! - `slurm`: the Slurm job array (and merge job) of a sharded experiment.

pub mod bench;
pub mod check;
pub mod compare;
pub mod completions;
pub mod experiment;
pub mod golden;
pub mod list;
pub mod merge;
pub mod output;
pub mod plot;
pub mod rayfile;
pub mod rays;
pub mod render;
pub mod slurm;
pub mod suite;

#[cfg(test)]
mod tests;

/// Prints `text` to stdout. A closed pipe (`mislab show X | head -1`)
/// ends the program quietly with status 0, as in ripgrep, instead of
/// `println!`'s panic.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => Ok(r?),
    }
}

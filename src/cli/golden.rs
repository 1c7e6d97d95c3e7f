//! `mislab golden save PATH [--out DIR]`: the runs of a build the user
//! trusts, kept for `mislab check --golden DIR` (`mislab::check::golden`).
//! PATH is an experiment spec, run (or reused) with the golden seed into
//! `results/<name>-golden` (`--store`), or a results folder taken as it is.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use mislab::check::golden::{golden_spec, Golden};
use mislab::experiment::{Results, Spec};

use super::check::{path_is_spec, run_or_reuse};
use super::output::usage;

#[derive(Args, Debug)]
pub struct GoldenArgs {
    #[command(subcommand)]
    pub command: GoldenCommand,
}

#[derive(Subcommand, Debug)]
pub enum GoldenCommand {
    /// Store every estimator's and pyramid strategy's per-pixel run mean and variance, and the build's identity.
    Save(SaveArgs),
}

#[derive(Args, Debug)]
pub struct SaveArgs {
    /// An experiment spec (run with the golden seed) or a results folder.
    pub path: PathBuf,
    /// The golden folder to write [default: golden/<experiment name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Results folder of the golden runs of a spec [default: results/<name>-golden].
    #[arg(long)]
    pub store: Option<PathBuf>,
    /// Runs R of the golden [default: the spec's]. More runs than the
    /// check's cost nothing in the golden's size and lower its share of
    /// the Welch variance s²_g/R_g + s²_c/R_c (more power).
    #[arg(long)]
    pub runs: Option<u32>,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

pub fn run(args: &GoldenArgs) -> Result<()> {
    match &args.command {
        GoldenCommand::Save(a) => save(a),
    }
}

fn save(args: &SaveArgs) -> Result<()> {
    let (store, name) = if path_is_spec(&args.path) {
        let spec = Spec::load(&args.path)?;
        let mut g = golden_spec(&spec);
        if let Some(r) = args.runs {
            if r < 2 {
                return Err(usage("--runs must be at least 2"));
            }
            g.runs = r;
        }
        let store = run_or_reuse(&args.path, &g, args.store.clone(), args.quiet, args.threads)?;
        (store, spec.name)
    } else {
        if args.store.is_some() || args.runs.is_some() {
            return Err(usage(
                "--store and --runs apply to an experiment spec, not to a results folder",
            ));
        }
        let r = Results::load(&args.path)?;
        (args.path.clone(), r.summary.experiment)
    };
    let results = Results::load(&store)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("golden").join(&name));
    let golden = Golden::save(&results, &out)?;
    println!("{}", golden.describe(&out));
    println!(
        "from {}: {} estimators, {} strategies",
        store.display(),
        golden.meta.estimators.len(),
        golden.meta.strategies.len()
    );
    Ok(())
}

//! `mislab merge <out>`: the shards of `<out>.shards/` into the results
//! store `<out>` (`experiment::merge`), then the charts.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use mislab::experiment::merge::{merge, MergeOptions};

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The results folder whose shards (<out>.shards/) to merge.
    pub out: PathBuf,
    /// No report lines.
    #[arg(long)]
    pub quiet: bool,
    /// Do not draw the charts and the report at the end.
    #[arg(long)]
    pub no_plots: bool,
    /// Replace <out> even when it is not a mislab results folder.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &MergeArgs) -> Result<()> {
    let opts = MergeOptions {
        quiet: args.quiet,
        force: args.force,
        ..Default::default()
    };
    let out = merge(&args.out, &opts)?;
    if !args.quiet {
        let results = mislab::experiment::Results::load(&out)?;
        print!("{}", super::experiment::summary_table(&results.summary));
        println!("merged into {}", out.display());
    }
    if !args.no_plots {
        super::experiment::plots(&out, args.quiet)?;
    }
    Ok(())
}

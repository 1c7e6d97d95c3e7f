//! `mislab plot results/X`: regenerates every chart and report of a
//! results folder from the stored files alone (no rendering).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;

/// Arguments of `mislab plot`.
#[derive(Args, Debug, Clone)]
pub struct PlotArgs {
    /// The results folder of one experiment (holding summary.json).
    pub dir: PathBuf,
}

pub fn run(args: &PlotArgs) -> Result<()> {
    let t = Instant::now();
    let files = mislab::plot::plot_all(&args.dir)?;
    println!(
        "{}: {} files in {:.2} s; report: {}",
        args.dir.display(),
        files.len(),
        t.elapsed().as_secs_f64(),
        args.dir.join("report.html").display()
    );
    Ok(())
}

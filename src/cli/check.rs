//! `mislab check`: the statistical unbiasedness checks of a results folder
//! (`mislab::check`, which reads only the store), given the folder or an
//! experiment spec: "run what is missing (`experiment::run`), then check
//! the store".

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use mislab::check::{check_dir, CheckConfig, DEFAULT_ALPHA};
use mislab::experiment::{Results, RunOptions, Spec};
use mislab::settings::{thread_pool, Source};

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// An experiment spec (experiments/X.json) or a results folder (results/X).
    pub path: PathBuf,
    /// Results folder of a spec (default results/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Family-wise significance level.
    #[arg(long, default_value_t = DEFAULT_ALPHA)]
    pub alpha: f64,
    /// Block side k of the block tests (1 = per pixel) [default: from the sample count].
    #[arg(long)]
    pub block: Option<u32>,
    /// No progress bars while running a spec.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The results folder of `path`: a folder as it is; for a spec, its
/// results folder, run first unless it holds a current store of exactly
/// this spec (`Results::is_current`).
fn results_dir(args: &CheckArgs) -> Result<PathBuf> {
    if path_is_spec(&args.path) {
        let spec = Spec::load(&args.path)?;
        let opts = RunOptions {
            out: args.out.clone(),
            quiet: args.quiet,
            ..Default::default()
        };
        let out = opts.out_dir(&spec);
        if Results::is_current(&out, &spec) {
            if !args.quiet {
                eprintln!("reusing {}", out.display());
            }
            return Ok(out);
        }
        let dir = args.path.parent().map(Path::to_path_buf);
        let pool = thread_pool(args.threads, Source::Cli)?;
        let out = pool.install(|| mislab::experiment::run(&spec, dir.as_deref(), &opts))?;
        if !args.quiet {
            eprintln!("ran {}", out.display());
        }
        return Ok(out);
    }
    if args.out.is_some() {
        anyhow::bail!("--out applies to an experiment spec, not to a results folder");
    }
    Ok(args.path.clone())
}

fn path_is_spec(p: &Path) -> bool {
    p.is_file() && p.extension().is_some_and(|e| e == "json")
}

/// Runs the check; an Err (exit status 1) when it fails.
pub fn run(args: &CheckArgs) -> Result<()> {
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        anyhow::bail!("--alpha must lie in (0, 1), got {}", args.alpha);
    }
    if args.block == Some(0) {
        anyhow::bail!("--block must be at least 1");
    }
    let dir = results_dir(args)?;
    let config = CheckConfig {
        alpha: args.alpha,
        block: args.block,
        ..Default::default()
    };
    let report = check_dir(&dir, &config)?;
    super::print_out(&format!(
        "{}wrote {}\n",
        report.table(),
        dir.join("check.json").display()
    ))?;
    if report.pass {
        Ok(())
    } else {
        let names: Vec<String> = report
            .failures()
            .iter()
            .map(|r| format!("{} ({}, {})", r.subject, r.test, r.scope))
            .collect();
        anyhow::bail!("check failed for {}: {}", dir.display(), names.join("; "))
    }
}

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

use super::output::{usage, Failed};

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// An experiment spec (experiments/X.json) or a results folder (results/X).
    #[arg(required_unless_present = "suite")]
    pub path: Option<PathBuf>,
    /// Run and check a built-in suite instead ("regression": the specs of
    /// experiments/regression/, results in <out or results/regression>/<name>).
    #[arg(long, conflicts_with = "path")]
    pub suite: Option<String>,
    /// Results folder of a spec (default results/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Family-wise significance level.
    #[arg(long, default_value_t = DEFAULT_ALPHA)]
    pub alpha: f64,
    /// Block side k of the block tests (1 = per pixel) [default: from the sample count].
    #[arg(long)]
    pub block: Option<u32>,
    /// A strategy or estimator whose smallest detectable bias (relative, at
    /// power 0.8) is above this is reported "not tested".
    #[arg(long, default_value_t = mislab::check::power::DEFAULT_MAX_MDB)]
    pub max_mdb: f64,
    /// No progress bars while running a spec.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the report as JSON (the fields of check.json, results/README.md)
    /// instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also compare the runs with a golden folder (`mislab golden save`):
    /// test "golden", Welch per image, block and pyramid strategy.
    #[arg(long)]
    pub golden: Option<PathBuf>,
}

/// The results folder of `path`: a folder as it is; for a spec, its
/// results folder, run first unless it holds a current store of exactly
/// this spec (`Results::is_current`).
fn results_dir(args: &CheckArgs, path: &Path) -> Result<PathBuf> {
    if path_is_spec(path) {
        let spec = Spec::load(path)?;
        return run_or_reuse(path, &spec, args.out.clone(), args.quiet, args.threads);
    }
    if args.out.is_some() {
        return Err(usage(
            "--out applies to an experiment spec, not to a results folder",
        ));
    }
    Ok(path.to_path_buf())
}

/// The results folder of `spec` (read from `spec_path`; default
/// `results/<name>`), run first unless it holds a current store of
/// exactly this spec. Shared with `golden save`.
pub fn run_or_reuse(
    spec_path: &Path,
    spec: &Spec,
    out: Option<PathBuf>,
    quiet: bool,
    threads: Option<usize>,
) -> Result<PathBuf> {
    let opts = RunOptions {
        out,
        quiet,
        ..Default::default()
    };
    let out = opts.out_dir(spec);
    if Results::is_current(&out, spec) {
        if !quiet {
            eprintln!("reusing {}", out.display());
        }
        return Ok(out);
    }
    let dir = spec_path.parent().map(Path::to_path_buf);
    let pool = thread_pool(threads, Source::Cli)?;
    let out = pool.install(|| mislab::experiment::run(spec, dir.as_deref(), &opts))?;
    if !quiet {
        eprintln!("ran {}", out.display());
    }
    Ok(out)
}

pub fn path_is_spec(p: &Path) -> bool {
    p.is_file() && p.extension().is_some_and(|e| e == "json")
}

/// Runs the check; an Err carrying `Failed` (exit status 1) when it
/// fails, `Usage` (2) for bad arguments.
pub fn run(args: &CheckArgs) -> Result<()> {
    if !(args.alpha > 0.0 && args.alpha < 1.0) {
        return Err(usage(format!(
            "--alpha must lie in (0, 1), got {}",
            args.alpha
        )));
    }
    if args.block == Some(0) {
        return Err(usage("--block must be at least 1"));
    }
    let config = CheckConfig {
        alpha: args.alpha,
        block: args.block,
        max_mdb: args.max_mdb,
        ..Default::default()
    };
    let path = match (&args.path, &args.suite) {
        (_, Some(suite)) => {
            return super::suite::run(suite, args.out.clone(), &config, args.quiet, args.threads)
        }
        (Some(p), None) => p,
        (None, None) => return Err(usage("give a spec, a results folder or --suite")),
    };
    let dir = results_dir(args, path)?;
    let report = match &args.golden {
        Some(g) => mislab::check::golden::check_dir(&dir, &config, g)?,
        None => check_dir(&dir, &config)?,
    };
    if args.json {
        super::output::print_json(&report)?;
        eprintln!("wrote {}", dir.join("check.json").display());
    } else {
        print!("{}", report.table());
        println!("wrote {}", dir.join("check.json").display());
    }
    if report.pass {
        Ok(())
    } else {
        let names: Vec<String> = report
            .failures()
            .iter()
            .map(|r| format!("{} ({}, {})", r.subject, r.test, r.scope))
            .collect();
        Err(anyhow::Error::new(Failed(format!(
            "check failed for {}: {}",
            dir.display(),
            names.join("; ")
        ))))
    }
}

//! `mislab run` and `mislab reference`: experiments from specs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use mislab::experiment::run::reference_only;
use mislab::experiment::{run, RunOptions, Spec};
use mislab::settings::{thread_pool, Source};

/// The built-in default experiment (a copy of experiments/quick.json), so
/// that `mislab run` works from any folder on a fresh machine.
const DEFAULT_SPEC: &str = include_str!("../../experiments/quick.json");

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Experiment spec (JSON); default: the built-in `quick` experiment.
    pub spec: Option<PathBuf>,
    /// Results folder (default results/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue an interrupted experiment from its last completed run.
    #[arg(long)]
    pub resume: bool,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    /// Refuse to start above this many MiB of accumulators.
    #[arg(long, value_name = "MIB")]
    pub max_memory: Option<u64>,
    /// Do not draw the charts and the report at the end.
    #[arg(long)]
    pub no_plots: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace --out even when it is not a mislab results folder.
    #[arg(long)]
    pub force: bool,
    /// Render only shard K of N (0 <= K < N) into <out>.shards/K/; `mislab merge <out>` combines them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
}

#[derive(Args, Debug)]
pub struct ReferenceArgs {
    /// Experiment spec (JSON).
    pub spec: PathBuf,
    /// Render again even when a cached reference matches.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The spec and the folder its relative paths start from.
pub fn load(spec: Option<&Path>) -> Result<(Spec, Option<PathBuf>)> {
    match spec {
        None => Ok((
            Spec::parse(DEFAULT_SPEC, "built-in experiments/quick.json")?,
            None,
        )),
        Some(p) => Ok((Spec::load(p)?, p.parent().map(Path::to_path_buf))),
    }
}

pub fn run_cmd(args: &RunArgs) -> Result<()> {
    let shard = args
        .shard
        .as_deref()
        .map(mislab::experiment::shard::parse_shard)
        .transpose()?;
    let (spec, dir) = load(args.spec.as_deref())?;
    let opts = RunOptions {
        out: args.out.clone(),
        resume: args.resume,
        quiet: args.quiet,
        max_memory_mib: args.max_memory,
        force: args.force,
        ..Default::default()
    };
    if let Some((k, n)) = shard {
        let d = thread_pool(args.threads, Source::Cli)?
            .install(|| mislab::experiment::shard::run_shard(&spec, dir.as_deref(), &opts, k, n))?;
        if !args.quiet {
            println!("shard {k}/{n} in {}", d.display());
        }
        return Ok(());
    }
    mislab::experiment::interrupt::install();
    let out = thread_pool(args.threads, Source::Cli)?
        .install(|| run(&spec, dir.as_deref(), &opts))
        .map_err(|e| resume_hint(e, args, &opts.out_dir(&spec)))?;
    let results = mislab::experiment::Results::load(&out)?;
    if !args.quiet {
        print!("{}", summary_table(&results.summary));
        println!("results in {}", out.display());
    }
    if !args.no_plots {
        plots(&out, args.quiet)?;
    }
    Ok(())
}

/// A run stopped by Ctrl-C: its message ends with the command that
/// continues it; other errors are returned as they are.
fn resume_hint(e: anyhow::Error, args: &RunArgs, out: &Path) -> anyhow::Error {
    use mislab::experiment::interrupt::Interrupted;
    match e.downcast_ref::<Interrupted>() {
        Some(i) if i.0.contains("checkpoints") => {
            let spec = args
                .spec
                .as_ref()
                .map_or(String::new(), |p| format!(" {}", p.display()));
            anyhow::Error::new(Interrupted(format!(
                "{}; continue with: mislab run{spec} --out {} --resume",
                i.0,
                out.display()
            )))
        }
        _ => e,
    }
}

/// Charts and report of the results folder (`mislab::plot`).
pub fn plots(out: &Path, quiet: bool) -> Result<()> {
    let files = mislab::plot::plot_all(out)
        .with_context(|| format!("drawing the charts of {}", out.display()))?;
    if !quiet {
        println!("{} charts and the report in {}", files.len(), out.display());
    }
    Ok(())
}

/// `mislab show results/X`: the summary table of a stored experiment.
pub fn show_cmd(dir: &Path) -> Result<()> {
    let r = mislab::experiment::Results::load(dir)?;
    super::print_out(&format!(
        "{}{}\n",
        summary_table(&r.summary),
        r.summary.timings_note
    ))
}

pub fn reference_cmd(args: &ReferenceArgs) -> Result<()> {
    let (spec, dir) = load(Some(&args.spec))?;
    let opts = RunOptions {
        quiet: args.quiet,
        ..Default::default()
    };
    let (path, info) = reference_only(&spec, dir.as_deref(), &opts, args.force)?;
    println!(
        "reference of {}: {} ({} spp of {}, {} batches), mean RGB {:.6} {:.6} {:.6}",
        spec.name,
        info.source,
        info.spp,
        info.estimator,
        info.batches,
        info.mean[0],
        info.mean[1],
        info.mean[2]
    );
    println!("stored in {}", path.display());
    Ok(())
}

/// `f(x)`, or "n/a" when `x` is not finite (the efficiency of an
/// estimator with zero error is undefined).
fn or_na(x: f64, f: impl Fn(f64) -> String) -> String {
    if x.is_finite() {
        f(x)
    } else {
        "n/a".into()
    }
}

/// The per-estimator table printed at the end of a run.
pub fn summary_table(s: &mislab::experiment::Summary) -> String {
    let mut t = format!(
        "{} on {} ({}x{}, {} runs x {} spp, reference {} spp of {}):\n{:<14} {:>10} {:>11} {:>11} {:>22} {:>9} {:>11} {:>8}\n",
        s.experiment, s.scene, s.width, s.height, s.runs, s.spp, s.reference.spp, s.reference.estimator, "estimator", "mean", "MSE", "relMSE", "bias ± s.e.", "time/s", "efficiency", "rel.eff"
    );
    for e in &s.estimators {
        let m = (e.image_mean[0] + e.image_mean[1] + e.image_mean[2]) / 3.0;
        t += &format!(
            "{:<14} {:>10.5} {:>11.3e} {:>11.3e} {:>11.2e} ± {:>8.1e} {:>9.3} {:>11} {:>8}\n",
            e.name,
            m,
            e.mse,
            e.rel_mse,
            e.bias,
            e.bias_se,
            e.time.median_s,
            or_na(e.efficiency, |x| format!("{x:.3e}")),
            or_na(e.relative_efficiency, |x| format!("{x:.3}"))
        );
        for n in &e.notes {
            t += &format!("    note: {n}\n");
        }
        if e.nonfinite > 0 {
            t += &format!(
                "    warning: {} NaN/Inf contributions dropped\n",
                e.nonfinite
            );
        }
    }
    t
}

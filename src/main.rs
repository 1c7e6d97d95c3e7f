//! The `mislab` command line: argument parsing (clap derive) and dispatch.
//! The commands themselves live in the binary-private modules `cli::*`.

mod cli;

use clap::{Parser, Subcommand};

/// mislab: every bidirectional path tracing strategy C[i,j] and every MIS
/// combination, rendered and measured.
#[derive(Parser, Debug)]
#[command(name = "mislab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene with one estimator to a linear float EXR (plus a PNG preview).
    Render(cli::render::RenderArgs),
    /// List the built-in scenes and the estimator name forms.
    List(cli::list::ListArgs),
    /// Measure paths/s, rays/s and peak memory of renders (one child process per configuration).
    Bench(cli::bench::BenchArgs),
    /// Run an experiment spec: R independent runs of every estimator, statistics, results store.
    Run(cli::experiment::RunArgs),
    /// Merge the shards of `mislab run --shard K/N` (<out>.shards/) into the results store <out>.
    Merge(cli::merge::MergeArgs),
    /// Write (and with --submit, submit) the Slurm job array that runs an experiment in N shards, and its merge.
    Slurm(cli::slurm::SlurmArgs),
    /// Render (or find in the cache) the reference of an experiment alone.
    Reference(cli::experiment::ReferenceArgs),
    /// Statistical unbiasedness checks of a results folder or an experiment spec (run if missing).
    Check(cli::check::CheckArgs),
    /// Golden references: `golden save SPEC` stores the runs of this (trusted) build for `check --golden`.
    Golden(cli::golden::GoldenArgs),
    /// Print the summary table of a results folder.
    Show {
        /// A results folder (results/<name>).
        dir: std::path::PathBuf,
        /// Print the summary as JSON (the fields of summary.json, results/README.md).
        #[arg(long)]
        json: bool,
    },
    /// Compare two EXR images: image mean and a grid of block means per channel, ratios A/B.
    Compare(cli::compare::CompareArgs),
    /// Regenerate the charts and report of a results folder (no rendering).
    Plot(cli::plot::PlotArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) to stdout.
    Completions(cli::completions::CompletionsArgs),
}

/// Errors are printed with their chain of causes (no backtrace, whatever
/// RUST_BACKTRACE says); the exit status says what kind of outcome it was
/// (`cli::output`: 0 pass, 1 failed check, 2 usage, 3 input or I/O).
fn main() -> std::process::ExitCode {
    cli::output::die_quietly_on_broken_pipe();
    let result = match Cli::parse().command {
        Command::Render(args) => cli::render::run(&args),
        Command::List(args) => cli::list::run(&args),
        Command::Bench(args) => cli::bench::run(&args),
        Command::Run(args) => cli::experiment::run_cmd(&args),
        Command::Merge(args) => cli::merge::run(&args),
        Command::Slurm(args) => cli::slurm::run(&args),
        Command::Reference(args) => cli::experiment::reference_cmd(&args),
        Command::Check(args) => cli::check::run(&args),
        Command::Golden(args) => cli::golden::run(&args),
        Command::Show { dir, json: false } => cli::experiment::show_cmd(&dir),
        Command::Show { dir, json: true } => cli::output::show_json(&dir),
        Command::Compare(args) => cli::output::as_usage(cli::compare::validate(&args))
            .and_then(|()| cli::compare::run(&args)),
        Command::Plot(args) => cli::plot::run(&args),
        Command::Completions(args) => cli::completions::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::from(cli::output::EXIT_PASS),
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::from(cli::output::exit_code(&e))
        }
    }
}

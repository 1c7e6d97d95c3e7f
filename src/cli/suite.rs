//! `mislab check --suite regression`: runs every experiment of the
//! built-in regression suite (`check::regression`) afresh with the
//! current build into `<out>/<experiment>` (default `results/regression`),
//! checks each, prints each headline, the best smallest detectable bias of
//! every strategy over the suite, the run time and the load average, and
//! the strategies up to `TARGET_VERTICES` vertices that miss the power
//! target `TARGET_MDB` on every scene (a bias of that size there could
//! pass unseen: they are named "not tested at 1 %", not counted as
//! passed). Fails (exit status 1) when any experiment's check fails.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use mislab::check::power_percent;
use mislab::check::regression::{
    best, best_table, missed_target, specs, TARGET_MDB, TARGET_VERTICES,
};
use mislab::check::{check_dir, CheckConfig};
use mislab::experiment::RunOptions;
use mislab::settings::{thread_pool, Source};

use super::output::Failed;

/// The 1-minute load average (/proc/loadavg), for the report of run time.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_owned))
        .unwrap_or_else(|| "unknown".into())
}

/// Runs and checks suite `name`.
pub fn run(
    name: &str,
    out: Option<PathBuf>,
    config: &CheckConfig,
    quiet: bool,
    threads: Option<usize>,
) -> Result<()> {
    let specs = specs(name).map_err(|e| super::output::usage(format!("{e:#}")))?;
    let root = out.unwrap_or_else(|| PathBuf::from("results").join(name));
    let pool = thread_pool(threads, Source::Cli)?;
    let t0 = Instant::now();
    let (mut reports, mut failed) = (Vec::new(), Vec::new());
    for spec in &specs {
        let dir = root.join(&spec.name);
        let opts = RunOptions {
            out: Some(dir.clone()),
            quiet,
            ..Default::default()
        };
        let t = Instant::now();
        pool.install(|| mislab::experiment::run(spec, None, &opts))?;
        let report = check_dir(&dir, config)?;
        println!(
            "{} ({:.0} s, load {}): {}",
            spec.name,
            t.elapsed().as_secs_f64(),
            load_average(),
            report.headline
        );
        for f in report.failures() {
            println!(
                "  FAIL {} ({}, {}): {}",
                f.subject, f.test, f.scope, f.worst
            );
        }
        if !report.pass {
            failed.push(spec.name.clone());
        }
        reports.push(report);
    }
    let best = best(&reports);
    println!("\nbest smallest detectable bias over the suite (power 0.8):");
    print!("{}", best_table(&best));
    let missed = missed_target(&best);
    println!(
        "suite '{name}': {} experiments in {:.0} s (load average {}); results in {}",
        specs.len(),
        t0.elapsed().as_secs_f64(),
        load_average(),
        root.display()
    );
    let power = if missed.is_empty() {
        format!(
            "every strategy up to {TARGET_VERTICES} vertices detectable at {}",
            power_percent(TARGET_MDB)
        )
    } else {
        format!(
            "not tested at {} on any scene: {}",
            power_percent(TARGET_MDB),
            missed.join(", ")
        )
    };
    if failed.is_empty() {
        println!("PASS; {power}");
        return Ok(());
    }
    Err(anyhow::Error::new(Failed(format!(
        "suite '{name}': check failed for {}; {power}",
        failed.join(", ")
    ))))
}

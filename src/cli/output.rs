//! What the command line says to scripts: exit codes, JSON output and the
//! behaviour on a closed pipe (README "Exit codes and JSON output").
//!
//! Exit codes, one per kind of outcome:
//! - 0 ([`EXIT_PASS`]): success (for `check`: every test passed);
//! - 1 ([`EXIT_FAILED`]): a detected bias, i.e. a failed `check`;
//! - 2 ([`EXIT_USAGE`]): a usage error: bad arguments (clap's own parse
//!   errors also exit with 2), an unknown scene or estimator name;
//! - 3 ([`EXIT_INPUT`]): an input or I/O error (a missing or malformed
//!   file, an unwritable folder) and any other error;
//! - 130: `mislab run` stopped by Ctrl-C (`experiment::interrupt`).
//!
//! A command reports the first two kinds by returning an error that
//! carries [`Failed`] or [`Usage`] (anywhere in its chain of causes);
//! every other error exits with 3.

use std::fmt;

use serde::Serialize;

pub const EXIT_PASS: u8 = 0;
pub const EXIT_FAILED: u8 = 1;
pub const EXIT_USAGE: u8 = 2;
pub const EXIT_INPUT: u8 = 3;

/// A failed check (exit code 1); the message says what failed.
#[derive(Debug)]
pub struct Failed(pub String);

/// A usage error (exit code 2): the arguments cannot be right.
#[derive(Debug)]
pub struct Usage(pub String);

impl fmt::Display for Failed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Display for Usage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failed {}
impl std::error::Error for Usage {}

/// A usage error with this message, as an `anyhow::Error`.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(Usage(msg.into()))
}

/// The exit code of an error: 1 if it carries [`Failed`], 2 if it
/// carries [`Usage`] (the outermost of the two wins), else 3.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    use mislab::experiment::interrupt::{Interrupted, EXIT_INTERRUPTED};
    for cause in e.chain() {
        if cause.is::<Interrupted>() {
            return EXIT_INTERRUPTED;
        }
        if cause.is::<Failed>() {
            return EXIT_FAILED;
        }
        if cause.is::<Usage>() {
            return EXIT_USAGE;
        }
    }
    EXIT_INPUT
}

/// Marks the error of `r` as a usage error (exit code 2), keeping its
/// message and causes; for argument parsers that return plain errors
/// (`Estimator::parse`, the scene resolver's unknown names).
pub fn as_usage<T>(r: anyhow::Result<T>) -> anyhow::Result<T> {
    r.map_err(|e| usage(format!("{e:#}")))
}

/// Prints `value` to stdout as pretty JSON, one document, then a newline.
pub fn print_json<T: Serialize + ?Sized>(value: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// `mislab show DIR --json`: the summary of a results folder as JSON, the
/// fields of `summary.json` (results/README.md), read through the typed
/// reader (so a stale or malformed file is an input error, exit 3).
pub fn show_json(dir: &std::path::Path) -> anyhow::Result<()> {
    let r = mislab::experiment::Results::load(dir)?;
    print_json(&r.summary)
}

/// Lets a closed pipe end the process quietly, as for other Unix tools:
/// `mislab show X | head -1` then stops at the first write after `head`
/// exits (by SIGPIPE, which shells report as status 141) instead of
/// panicking in `println!`. The Rust runtime ignores SIGPIPE by default;
/// this restores the default action.
pub fn die_quietly_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: setting the disposition of SIGPIPE to its default before
    // any thread is started; no handler code runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn exit_codes_follow_the_error_kind_through_context() {
        assert_eq!(exit_code(&anyhow::anyhow!("no such file")), EXIT_INPUT);
        assert_eq!(exit_code(&usage("--alpha 2")), EXIT_USAGE);
        let wrapped: anyhow::Result<()> = Err(usage("bad")).context("outer");
        assert_eq!(exit_code(&wrapped.unwrap_err()), EXIT_USAGE);
        let failed = anyhow::Error::new(Failed("bias".into())).context("check");
        assert_eq!(exit_code(&failed), EXIT_FAILED);
        let r: anyhow::Result<()> = as_usage(Err(anyhow::anyhow!("unknown estimator 'x'")));
        let e = r.unwrap_err();
        assert_eq!(exit_code(&e), EXIT_USAGE);
        assert!(e.to_string().contains("unknown estimator 'x'"));
    }
}

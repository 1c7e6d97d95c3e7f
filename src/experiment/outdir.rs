//! The output folder of a run, made safe before anything is rendered:
//!
//! - **Normalised and validated first.** `out/slash/` is `out/slash`,
//!   `./x` is `x`; a path that names no folder (`.`, `..`, `/`) is an
//!   error, and so is a parent that cannot be created or written.
//! - **One run per folder.** An exclusive advisory lock (`flock`, through
//!   `File::try_lock`) on `<out>.lock` beside the folder is held for the
//!   whole run; a second run on the same folder is refused at once,
//!   naming the holder's process id and how long ago it started. The
//!   operating system releases the lock when the holder exits, however it
//!   exits, so a lock is never stale. The lock file stays (it is tiny and
//!   removing it would race with a run that has just opened it).
//! - **Nothing replaced that mislab did not write.** An existing `<out>`
//!   is replaced only when it is empty or a mislab store (`summary.json`
//!   with `mislab_version`), an existing `<out>.partial` is cleared only
//!   when it is mislab's (its `.mislab-partial` marker or its `state/`);
//!   otherwise the run is refused, naming the path, unless `force`. The
//!   previous store is moved aside under a name of this run's own,
//!   `<out>.old.<pid>`, so that no sibling is ever deleted.
//! - **No temporary file is ever installed.** Files are written through a
//!   temporary `.<name>.<random>.tmp.<ext>` renamed into place
//!   (`image::write_atomically`); a run killed mid-write leaves one behind.
//!   They are removed from `<out>.partial/` when a run (or `--resume`)
//!   starts and again right before the folder is installed.
//! - **The install is two renames, and recovers.** `<out>` → `<out>.old.<pid>`,
//!   then `<out>.partial` → `<out>`. A crash between them leaves no
//!   `<out>`: the next run on the folder (with or without `--resume`),
//!   holding the lock, installs the finished `<out>.partial` when it reads
//!   back as a complete store, or else renames the newest `<out>.old.*`
//!   back; a `<out>.old.*` left beside an existing `<out>` (a crash before
//!   its removal) is removed when it is a mislab store ([`OutDir::open`]).

use std::fs::{File, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Component, Path, PathBuf};

use anyhow::{bail, Context, Result};

/// File in `<out>.partial/` that says mislab created the folder.
const PARTIAL_MARKER: &str = ".mislab-partial";

/// The output folder of a run, locked.
#[derive(Debug)]
pub struct OutDir {
    /// The results folder, normalised.
    pub out: PathBuf,
    /// `<out>.partial`: the run in progress.
    pub partial: PathBuf,
    force: bool,
    /// Held for the life of this value.
    _lock: File,
}

/// `p` without `.` components and trailing separators; an error when it
/// names no folder of its own (`.`, `..`, `x/..`, `/`, empty).
pub fn normalise(p: &Path) -> Result<PathBuf> {
    let parts: Vec<Component> = p.components().filter(|c| *c != Component::CurDir).collect();
    match parts.last() {
        Some(Component::Normal(_)) => Ok(parts.iter().collect()),
        _ => bail!(
            "--out {} does not name a folder of its own (give a name such as results/x)",
            p.display()
        ),
    }
}

/// `<p><suffix>` (`results/x` → `results/x.partial`).
fn sibling(p: &Path, suffix: &str) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Is `dir` empty or a results store mislab wrote (of any version)?
pub fn is_store_or_empty(dir: &Path) -> bool {
    if std::fs::read_dir(dir).is_ok_and(|mut e| e.next().is_none()) {
        return true;
    }
    #[derive(serde::Deserialize)]
    struct Marker {
        #[allow(dead_code)]
        mislab_version: String,
    }
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .is_some_and(|t| serde_json::from_str::<Marker>(&t).is_ok())
}

fn is_our_partial(dir: &Path) -> bool {
    dir.join(PARTIAL_MARKER).is_file() || dir.join("state").is_dir()
}

impl OutDir {
    /// Normalises and validates `out`, takes its lock and checks that
    /// whatever a run would replace is mislab's (or `force`). Call before
    /// rendering anything.
    pub fn open(out: &Path, force: bool) -> Result<OutDir> {
        let out = normalise(out)?;
        let parent = match out.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("cannot create the folder {}", parent.display()))?;
        let lock_path = sibling(&out, ".lock");
        let mut lock = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .with_context(|| {
                format!(
                    "cannot create the lock file {} (is {} writable?)",
                    lock_path.display(),
                    parent.display()
                )
            })?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = lock.read_to_string(&mut holder);
                bail!(
                    "{} is in use by another mislab run ({}); wait for it to finish",
                    out.display(),
                    describe_holder(holder.trim())
                );
            }
            Err(TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock {}", lock_path.display()))
            }
        }
        let now = unix_seconds();
        lock.set_len(0)?;
        lock.rewind()?;
        write!(lock, "pid {} started {now}", std::process::id())
            .and_then(|_| lock.flush())
            .with_context(|| format!("cannot write {}", lock_path.display()))?;
        let dir = OutDir {
            partial: sibling(&out, ".partial"),
            out,
            force,
            _lock: lock,
        };
        dir.recover()?;
        dir.check_replaceable()?;
        Ok(dir)
    }

    /// Finishes or undoes the install of a run that died between its two
    /// renames (module doc). Needs the lock: every `<out>.old.*` then
    /// belongs to a run that is gone.
    fn recover(&self) -> Result<()> {
        let name = match self.out.file_name() {
            Some(n) => format!("{}.old.", n.to_string_lossy()),
            None => return Ok(()),
        };
        let parent = match self.out.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let mut olds: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(&parent)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .filter(|e| {
                        // `<out>.old.<pid>` or `<out>.old.<pid>.<k>`, as install names them
                        let f = e.file_name().to_string_lossy().into_owned();
                        f.strip_prefix(&name).is_some_and(|rest| {
                            rest.split('.')
                                .all(|w| !w.is_empty() && w.bytes().all(|b| b.is_ascii_digit()))
                        })
                    })
                    .map(|e| {
                        let t = e.metadata().and_then(|m| m.modified());
                        (
                            t.unwrap_or(std::time::UNIX_EPOCH),
                            self.out.with_file_name(e.file_name()),
                        )
                    })
                    .filter(|(_, p)| p.is_dir() && is_store_or_empty(p))
                    .collect()
            })
            .unwrap_or_default();
        olds.sort();
        if !self.out.exists() {
            let finished = self.partial.is_dir()
                && !self.partial.join("state").exists()
                && super::Results::load(&self.partial).is_ok();
            if finished {
                remove_temp_files(&self.partial);
                std::fs::rename(&self.partial, &self.out).with_context(|| {
                    format!("cannot install the finished {}", self.partial.display())
                })?;
                eprintln!(
                    "note: {} was finished but not installed (an interrupted install): installed it as {}",
                    self.partial.display(),
                    self.out.display()
                );
            } else if let Some((_, newest)) = olds.pop() {
                std::fs::rename(&newest, &self.out)
                    .with_context(|| format!("cannot move {} back", newest.display()))?;
                eprintln!(
                    "note: {} was missing after an interrupted install: moved the previous store {} back",
                    self.out.display(),
                    newest.display()
                );
            }
        }
        for (_, old) in olds {
            std::fs::remove_dir_all(&old).ok();
        }
        Ok(())
    }

    /// Refuses (unless `force`) when `out` or `out.partial` exists and is
    /// not mislab's, or is not a folder.
    fn check_replaceable(&self) -> Result<()> {
        let hint = "give another --out, or --force to replace it";
        if self.out.exists() && !self.force {
            if !self.out.is_dir() {
                bail!(
                    "--out {} exists and is not a folder ({hint})",
                    self.out.display()
                );
            }
            if !is_store_or_empty(&self.out) {
                bail!(
                    "--out {} exists and is not a mislab results folder (no summary.json written by mislab): refusing to replace it ({hint})",
                    self.out.display()
                );
            }
        }
        if self.partial.exists() && !self.force && !is_our_partial(&self.partial) {
            bail!(
                "{} exists and was not made by mislab: refusing to clear it ({hint})",
                self.partial.display()
            );
        }
        Ok(())
    }

    /// Prepares `<out>.partial/` (cleared first unless `resume`) and marks
    /// it as mislab's.
    pub fn start(&self, resume: bool) -> Result<()> {
        if self.partial.exists() && !resume {
            std::fs::remove_dir_all(&self.partial)
                .with_context(|| format!("cannot clear {}", self.partial.display()))?;
        }
        std::fs::create_dir_all(&self.partial)
            .with_context(|| format!("cannot create {}", self.partial.display()))?;
        remove_temp_files(&self.partial);
        std::fs::write(
            self.partial.join(PARTIAL_MARKER),
            std::process::id().to_string(),
        )
        .with_context(|| format!("cannot write into {}", self.partial.display()))
    }

    /// Replaces `<out>` by the finished `<out>.partial`: the previous
    /// store is moved to `<out>.old.<pid>` (a name no one else uses), the
    /// new one renamed in, the previous one removed.
    pub fn install(&self) -> Result<()> {
        let _ = std::fs::remove_file(self.partial.join(PARTIAL_MARKER));
        remove_temp_files(&self.partial);
        let mut old = sibling(&self.out, &format!(".old.{}", std::process::id()));
        let mut k = 0;
        while old.exists() {
            k += 1;
            old = sibling(&self.out, &format!(".old.{}.{k}", std::process::id()));
        }
        let moved = self.out.exists();
        if moved {
            std::fs::rename(&self.out, &old).with_context(|| {
                format!("cannot move the previous {} aside", self.out.display())
            })?;
        }
        std::fs::rename(&self.partial, &self.out).with_context(|| {
            format!(
                "cannot move {} to {}",
                self.partial.display(),
                self.out.display()
            )
        })?;
        if moved {
            if old.is_dir() {
                std::fs::remove_dir_all(&old).ok();
            } else {
                std::fs::remove_file(&old).ok();
            }
        }
        Ok(())
    }
}

/// Is `name` that of a temporary file of `image::write_atomically`
/// (`.<file name>.<random>.tmp.<ext>`, or a `.tmp` end)?
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && (name.contains(".tmp.") || name.ends_with(".tmp"))
}

/// Removes every temporary file (a write cut short: [`is_temp_name`])
/// under `dir`, at any depth.
pub fn remove_temp_files(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.filter_map(|e| e.ok()) {
        let path = e.path();
        match e.file_type() {
            Ok(t) if t.is_dir() => remove_temp_files(&path),
            Ok(_) if is_temp_name(&e.file_name().to_string_lossy()) => {
                std::fs::remove_file(&path).ok();
            }
            _ => {}
        }
    }
}

fn unix_seconds() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// "process 123, started 5 s ago" from the lock file's "pid 123 started T".
fn describe_holder(text: &str) -> String {
    let w: Vec<&str> = text.split_whitespace().collect();
    match w.as_slice() {
        ["pid", pid, "started", t] => match t.parse::<u64>() {
            Ok(t) => format!(
                "process {pid}, started {} s ago",
                unix_seconds().saturating_sub(t)
            ),
            Err(_) => format!("process {pid}"),
        },
        _ => "holder unknown".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_normalised_or_refused() {
        assert_eq!(
            normalise(Path::new("out/slash/")).unwrap(),
            PathBuf::from("out/slash")
        );
        assert_eq!(
            normalise(Path::new("./x/./y")).unwrap(),
            PathBuf::from("x/y")
        );
        for bad in [".", "..", "x/..", "/", "", "./"] {
            assert!(normalise(Path::new(bad)).is_err(), "{bad}");
        }
        assert_eq!(
            sibling(Path::new("r/x"), ".partial"),
            PathBuf::from("r/x.partial")
        );
        assert!(is_temp_name(".variance.exr.12345.7.tmp.exr") && is_temp_name(".x.abc123.tmp."));
        assert!(!is_temp_name(".mislab-partial") && !is_temp_name("mean.exr"));
        assert_eq!(
            describe_holder("pid 42 started 0").split(',').next(),
            Some("process 42")
        );
    }
}

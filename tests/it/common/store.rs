//! Comparing results stores in tests: every file's bytes, summary.json
//! without the figures that are timings (or derived from them) and the
//! reference's origin (rendered or cached); a fresh scratch folder and the
//! quiet run options of the store tests.

use std::path::{Path, PathBuf};

use mislab::experiment::RunOptions;

/// An empty folder `mislab-<module>-<pid>-<name>` under the system's temp
/// folder (removed first if a previous test run left it).
pub fn fresh_dir(module: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mislab-{module}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Quiet run options writing to `out`, with the reference cache in `root/refs`.
pub fn quiet_run(root: &Path, out: &Path) -> RunOptions {
    RunOptions {
        out: Some(out.to_path_buf()),
        references: Some(root.join("refs")),
        quiet: true,
        ..Default::default()
    }
}

/// Every file of a results folder with its bytes, summary.json without
/// its timing fields (and the efficiencies made from them, per path class
/// too).
pub fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                let mut bytes = std::fs::read(&p).unwrap();
                if rel == "summary.json" {
                    let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                    v["reference"]["source"] = serde_json::Value::Null;
                    for e in v["estimators"].as_array_mut().unwrap() {
                        for k in [
                            "time",
                            "efficiency",
                            "efficiency_mse",
                            "relative_efficiency",
                        ] {
                            e[k] = serde_json::Value::Null;
                        }
                        for c in e["convergence"].as_array_mut().unwrap() {
                            c["time_s"] = serde_json::Value::Null;
                            c["runs_time_s"] = serde_json::Value::Null;
                        }
                    }
                    if let Some(cl) = v["path_classes"].as_array_mut() {
                        for c in cl {
                            for e in c["estimators"].as_array_mut().unwrap() {
                                for k in ["time_s", "efficiency", "relative_efficiency"] {
                                    e[k] = serde_json::Value::Null;
                                }
                            }
                        }
                    }
                    if v["pyramid"].is_object() {
                        v["pyramid"]["pass_per_run_s"] = serde_json::Value::Null;
                    }
                    bytes = serde_json::to_vec(&v).unwrap();
                }
                out.push((rel, bytes));
            }
        }
    }
    out.sort();
    out
}

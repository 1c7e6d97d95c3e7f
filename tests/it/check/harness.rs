//! Experiments of the check tests through the harness: their sizes, the
//! spec of one, and a run into a temporary folder (one at a time, one
//! shared reference cache) loaded as check reads it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use mislab::check::CheckInput;
use mislab::experiment::{run, Results, RunOptions, Spec};
use mislab::transport::bdpt::Defect;

pub(crate) static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Harness experiments run one at a time (each uses every core), sharing
/// one reference cache.
static HARNESS: Mutex<()> = Mutex::new(());

fn references() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| tmp("references"))
}

/// A fresh folder under the system temp dir.
pub(crate) fn tmp(tag: &str) -> PathBuf {
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("mislab-check-{}-{tag}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The size of an experiment.
#[derive(Clone, Copy)]
pub(crate) struct Size {
    pub(crate) res: u32,
    pub(crate) max_vertices: u32,
    pub(crate) spp: u32,
    pub(crate) runs: u32,
    pub(crate) ref_spp: u32,
}

/// The "default size" of the power tests: that of experiments/quick.json
/// (Cornell 64×64, 16 runs × 8 spp) with 5 instead of 6 vertices and a
/// reference of 256 instead of 1024 spp (16 batches), for CI time.
pub(crate) const DEFAULT: Size = Size {
    res: 64,
    max_vertices: 5,
    spp: 8,
    runs: 16,
    ref_spp: 256,
};

/// The calibration size: Cornell 24×24, 4 vertices, 8 runs × 8 spp,
/// reference 64 spp in 16 batches.
pub(crate) const SMALL: Size = Size {
    res: 24,
    max_vertices: 4,
    spp: 8,
    runs: 8,
    ref_spp: 64,
};

pub(crate) fn spec(
    name: &str,
    scene: &str,
    size: Size,
    estimators: &[&str],
    seed: u64,
    extra: &str,
) -> Spec {
    let est: Vec<String> = estimators.iter().map(|e| format!("\"{e}\"")).collect();
    let text = format!(
        r#"{{"name":"{name}","scene":"{scene}","resolution":[{r},{r}],"max_vertices":{m},
            "estimators":[{e}],"pyramid":true,"spp":{spp},"runs":{runs},
            "reference":{{"estimator":"balance","spp":{rs},"batches":16}},"seed":{seed}{extra}}}"#,
        r = size.res,
        m = size.max_vertices,
        e = est.join(","),
        spp = size.spp,
        runs = size.runs,
        rs = size.ref_spp,
    );
    Spec::parse(&text, name).unwrap()
}

/// Runs `spec` with `defect` into a folder under `root` (references
/// cached in one folder for all tests) and loads what check reads.
pub(crate) fn run_store(spec: &Spec, defect: Defect, root: &Path) -> (PathBuf, CheckInput) {
    let out = root.join(format!(
        "{}-{:x}",
        spec.name,
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let opts = RunOptions {
        out: Some(out.clone()),
        quiet: true,
        references: Some(references().to_path_buf()),
        defect,
        ..Default::default()
    };
    let guard = HARNESS.lock().unwrap_or_else(|e| e.into_inner());
    let dir = run(spec, None, &opts).unwrap();
    drop(guard);
    let input = CheckInput::load(&Results::load(&dir).unwrap()).unwrap();
    (dir, input)
}

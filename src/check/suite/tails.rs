//! Test 4 of `check`: the heavy-tail figures of every estimator (how much
//! of a pixel's R-run sum its largest run holds), and their warning
//! thresholds.

use crate::check::data::CheckInput;

#[derive(Clone, Debug, PartialEq)]
pub struct TailFigure {
    pub estimator: String,
    /// max over lit pixels and channels of f_p = max_r I_{p,r} / (R·m_p):
    /// the fraction of a pixel's R-run sum held by its largest run
    /// (1/R for a constant pixel, 1 when one run holds everything).
    pub max_fraction: f64,
    pub worst: (u32, u32),
    /// Fraction of lit pixels with f_p > `FRACTION_WARN`.
    pub dominated: f64,
    pub nonfinite: u64,
}

/// A pixel is "dominated by one run" when that run holds more than half
/// of the R-run sum.
pub const FRACTION_WARN: f64 = 0.5;

/// Warn when more than this share of the lit pixels is dominated.
pub const DOMINATED_WARN: f64 = 0.01;

/// Test 4: the heavy-tail figure of every estimator with a max_sample image.
pub fn tails(input: &CheckInput) -> Vec<TailFigure> {
    let r = input.runs.max(1) as f64;
    let mut out = Vec::new();
    for e in &input.estimators {
        let Some(ms) = &e.max_sample else {
            continue;
        };
        let mean = &e.estimate.mean;
        let img_mean = mean.mean().iter().sum::<f64>() / 3.0;
        let tiny = 1e-3 * img_mean.abs().max(1e-30);
        let (mut worst, mut at, mut lit, mut dominated) = (0.0f64, (0, 0), 0usize, 0usize);
        for (k, (m, x)) in mean.data.iter().zip(&ms.data).enumerate() {
            let mut fp = 0.0f64;
            let mut is_lit = false;
            for c in 0..3 {
                let m = m[c] as f64;
                if m > tiny {
                    is_lit = true;
                    fp = fp.max(x[c] as f64 / (r * m));
                }
            }
            if !is_lit {
                continue;
            }
            lit += 1;
            if fp > FRACTION_WARN {
                dominated += 1;
            }
            if fp > worst {
                worst = fp;
                let w = input.width as usize;
                at = ((k % w) as u32, (k / w) as u32);
            }
        }
        out.push(TailFigure {
            estimator: e.name.clone(),
            max_fraction: worst,
            worst: at,
            dominated: if lit > 0 {
                dominated as f64 / lit as f64
            } else {
                0.0
            },
            nonfinite: e.nonfinite,
        });
    }
    out
}

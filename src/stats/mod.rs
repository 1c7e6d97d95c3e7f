//! Statistics: goodness-of-fit tests for samplers (`chi2`), per-pixel
//! accumulators (`accum`) and the multiple-comparison correction
//! (`sidak`). The hypothesis tests of estimators are `check::welch`.

pub mod accum;
pub mod chi2;
pub mod sidak;

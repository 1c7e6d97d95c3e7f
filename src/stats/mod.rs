//! Statistics: goodness-of-fit tests for samplers, accumulators and
//! hypothesis tests for estimators.

pub mod accum;
pub mod chi2;

//! Estimator names (NOTATION.md, "The estimators of the lecture" and
//! "Combining strategies").

use anyhow::Result;

#[derive(Clone, Debug, PartialEq)]
pub enum Estimator {
    Placeholder,
}

impl Estimator {
    pub fn parse(name: &str) -> Result<Estimator> {
        let _ = name;
        Ok(Estimator::Placeholder)
    }
    pub fn name(&self) -> String {
        "nee".into()
    }
}

//! The `mislab` command line (cli helper).
fn main() {}

//! `swarmdeck`: the one binary of the project.
fn main() {}

//! Placeholder: the radio scheduler benchmark.
fn main() {}

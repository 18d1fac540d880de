//! Firmware cost per tick (being written).
fn main() {}

//! Shared test data.
pub mod cases;

//! The paper's flights as scripted, scored scenarios.

//! Cross-crate scenarios: one test binary, one module per scenario.

mod bundled_flights;

//! End-to-end test crate (tests live in main.rs).

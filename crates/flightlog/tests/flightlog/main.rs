//! Integration tests of aerofit-flightlog: one binary, one module per concern.

mod atomic;
mod common;
mod mapping;
mod refusals;
mod roundtrip;
mod shared_flights;

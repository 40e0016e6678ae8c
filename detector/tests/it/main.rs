//! Integration tests of the detector crate; one module per subject.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

mod corpus;
mod determinism;
mod exclusion;
mod files;
mod fuzz_manifest;
mod fuzz_model;
mod hostile_model;
mod inference;
mod learning;
mod methods;
mod pipeline;
mod synthetic;
mod torch_golden;

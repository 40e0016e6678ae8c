//! Integration tests of `copre_robot`; one module per subject.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used)]

mod common;
mod corpus;
mod dynamics_identities;
mod energy;
mod fuzz_mcap;
mod fuzz_urdf;
mod hostile_mcap;
mod hostile_urdf;
mod jacobian;
mod model_tables;
mod recording;
mod replay;
mod urdf_errors;

//! Integration tests of the planner: the differential IK on the shipped arms, and a headless
//! retreat-and-retry loop of candidates, ranking, belief updates, primitives and the state machine.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod diff_ik;
mod retry_loop;

//! Integration tests of the planner: the motion primitives on the shipped ARX, and a headless
//! retreat-and-retry loop of candidates, ranking, belief updates, primitives and the state machine.

// clippy.toml allows unwrap inside #[test] functions only; the helpers here are test code too.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod primitives;
mod retry_loop;

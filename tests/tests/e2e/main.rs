//! End-to-end scenarios. Each module is one scenario.
#![allow(clippy::unwrap_used)]

mod manipulation;
mod record_replay;

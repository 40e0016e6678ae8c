//! End-to-end scenarios. Each module is one scenario.
#![allow(clippy::unwrap_used)]

mod record_replay;

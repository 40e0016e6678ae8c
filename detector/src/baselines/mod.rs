//! The baselines of the benchmark: the NEXT-based neural torque predictor, the nominal
//! inverse-dynamics detector and De Luca's momentum observer, each a
//! [`crate::TorquePredictor`] so that scoring, calibration and streaming are CoPRE's.

pub mod dynamics;
pub mod momentum;
pub mod next;
pub mod nominal;

//! The entity paths of a recording.

/// Root of the 3D scene (right-handed, z up, metres).
pub const WORLD: &str = "world";
/// The arm's links: `world/arm/<link>`, each with its collision shapes as children.
pub const ARM: &str = "world/arm";
/// Scene objects: `world/objects/<name>`.
pub const OBJECTS: &str = "world/objects";
/// The belief map's cells above the display floor (boxes coloured by probability).
pub const BELIEF: &str = "world/belief";
/// The planner's candidates (points labelled with rank and score).
pub const CANDIDATES: &str = "world/candidates";
/// The end effector's path so far (a line strip).
pub const EE_PATH: &str = "world/ee_path";
/// Confirmed contacts: points, with f̂ arrows at `world/contacts/f_hat`.
pub const CONTACTS: &str = "world/contacts";
/// The estimated contact forces at the contacts.
pub const CONTACT_FORCES: &str = "world/contacts/f_hat";
/// The detector's time series.
pub const DETECTOR: &str = "detector";
/// The detector's score divided by its threshold γ.
pub const DETECTOR_SCORE: &str = "detector/normalized_score";
/// The threshold (1 on the normalised scale).
pub const DETECTOR_THRESHOLD: &str = "detector/threshold";
/// Text events (state changes, contacts, results).
pub const EVENTS: &str = "events";
/// The arm's signals as its driver reports them (one scalar series per signal and joint).
pub const SIGNALS: &str = "signals";

/// The time line in simulated (or robot) seconds.
pub const TIME_SECS: &str = "sim_time";
/// The time line counting the arm's samples.
pub const SAMPLE: &str = "sample";

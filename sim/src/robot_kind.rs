//! Which robot a simulated component models.

/// The two robots of the CoPRE paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RobotKind {
    /// ARX L5: six joints, DM-J4340 on joints 1–3 and DM-J4310 on 4–6 (robots.md §1.5).
    Arx,
    /// Unitree G1, right arm: seven joints, 5020 motors on the first five and 4010 on the wrist
    /// pitch and yaw (robots.md §2.3).
    G1,
}

impl RobotKind {
    /// Number of arm joints.
    pub fn dof(self) -> usize {
        match self {
            Self::Arx => 6,
            Self::G1 => 7,
        }
    }

    /// Gear stages of each joint's actuator. G1: two for the 5020 and the 4010 (mjlab's motor
    /// specs, robots.md §2.3). ARX: assumed, as no datasheet gives them: two planetary stages for
    /// the DM-J4340's 40:1, one for the DM-J4310's 10:1 (robots.md §3.1).
    pub fn gear_stages(self) -> &'static [u32] {
        match self {
            Self::Arx => &[2, 2, 2, 1, 1, 1],
            Self::G1 => &[2; 7],
        }
    }

    /// Lower-case name as used on the command line (`arx`, `g1`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Arx => "arx",
            Self::G1 => "g1",
        }
    }
}

//! [`Payload`]: a load held rigidly at the tool that a robot's URDF does not describe (a tool,
//! a gripped object), given by its mass and centre of mass in the tip frame.

use serde::{Deserialize, Serialize};

use crate::Chain;
use crate::math::{Matrix3, Vector3};

/// A point-like load at the tool: `mass_kg` with its centre of mass at `com_in_tip_m` (m, in
/// the chain's tip frame). Its rotational inertia is taken as a solid cube of
/// [`Payload::CUBE_EDGE_M`] (an assumption: the load estimate from gravity torques gives mass
/// and centre of mass only, and a small load's inertia is far below the links').
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Payload {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the tip frame, m.
    pub com_in_tip_m: [f64; 3],
}

impl Payload {
    /// Edge of the cube whose inertia the load gets, m.
    pub const CUBE_EDGE_M: f64 = 0.04;

    /// `mass_kg` centred `along_m` beyond the tip along the tip's x axis (the approach axis).
    pub fn at_tip(mass_kg: f64, along_m: f64) -> Self {
        Self {
            mass_kg,
            com_in_tip_m: [along_m, 0.0, 0.0],
        }
    }

    /// The centre of mass in the tip frame, m.
    pub fn com(&self) -> Vector3 {
        Vector3::new(
            self.com_in_tip_m[0],
            self.com_in_tip_m[1],
            self.com_in_tip_m[2],
        )
    }

    /// The rotational inertia about the centre of mass, tip axes, kg·m².
    pub fn inertia_at_com(&self) -> Matrix3 {
        Matrix3::identity() * (self.mass_kg * Self::CUBE_EDGE_M * Self::CUBE_EDGE_M / 6.0)
    }

    /// What is wrong with the load for a use that allows at most `max_mass_kg` and a centre of
    /// mass at most `max_reach_m` from the tip, in words naming the field; `None` when nothing.
    pub fn problem(&self, max_mass_kg: f64, max_reach_m: f64) -> Option<String> {
        if !(self.mass_kg.is_finite() && self.mass_kg >= 0.0 && self.mass_kg <= max_mass_kg) {
            return Some(format!(
                "mass_kg is {}, expected a mass in [0, {max_mass_kg}] kg",
                self.mass_kg
            ));
        }
        let reach = self.com().norm();
        if !(reach.is_finite() && reach <= max_reach_m) {
            return Some(format!(
                "com_in_tip_m is [{}] ({} m from the tip), expected a centre of mass within \
                 {max_reach_m} m of the tip",
                self.com_in_tip_m
                    .iter()
                    .map(|x| crate::words::number(*x, None))
                    .collect::<Vec<_>>()
                    .join(", "),
                crate::words::number(reach, Some(3))
            ));
        }
        None
    }
}

impl Chain {
    /// The chain with `payload` combined into its last moving body.
    pub fn with_payload(&self, payload: &Payload) -> Chain {
        self.with_tip_payload(payload.mass_kg, payload.com(), payload.inertia_at_com())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_adds_its_weight_to_the_gravity_torques() {
        let chain = crate::models::arx_l5().unwrap();
        let q = [0.3, 1.2, 0.8, -0.5, 0.2, 0.1];
        let g = Vector3::new(0.0, 0.0, -9.81);
        let p = Payload {
            mass_kg: 0.2,
            com_in_tip_m: [0.04, 0.015, -0.01],
        };
        let bare = chain.gravity_torques(&q, &g);
        let loaded = chain.with_payload(&p).gravity_torques(&q, &g);
        // Holding the load's weight m·g at its centre of mass takes τ = −Jᵀ(m·g) there.
        let jac = chain
            .jacobian_at(&q, &p.com())
            .fixed_rows::<3>(0)
            .into_owned();
        let expected = -(jac.transpose() * (g * p.mass_kg));
        for j in 0..chain.dof() {
            assert!(
                (loaded[j] - bare[j] - expected[j]).abs() < 1e-9,
                "joint {j}: {} vs {}",
                loaded[j] - bare[j],
                expected[j]
            );
        }
    }

    #[test]
    fn a_payload_out_of_range_names_the_field() {
        let p = Payload {
            mass_kg: f64::NAN,
            com_in_tip_m: [0.0; 3],
        };
        assert!(p.problem(2.0, 0.3).unwrap().contains("mass_kg"));
        let p = Payload {
            mass_kg: 0.5,
            com_in_tip_m: [0.5, 0.0, 0.0],
        };
        assert!(p.problem(2.0, 0.3).unwrap().contains("com_in_tip_m"));
        assert!(p.problem(2.0, 1.0).is_none());
    }
}

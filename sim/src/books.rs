//! The paper's five book stacks (300, 610, 930, 1270, 1610 g), with sizes from paper density and
//! friction set from physics so that their sliding resistance `μ·m·g` is 1.5, 2.5, 3.5, 4.5 and
//! 5.5 N.
//!
//! # How the friction is set
//! 1. Physics: a stack of mass `m` slides when the push exceeds `μ·m·g`, so the stack–table
//!    coefficient is `μ = F / (m·g)` (0.510, 0.418, 0.384, 0.361, 0.348 for the five targets).
//! 2. Combine rule: the table collider has coefficient 1.0 and rule `Average`; a stack collider has
//!    rule `Multiply`, which has the higher priority, so the pair's coefficient is
//!    `μ_table · μ_collider = μ_collider`.
//! 3. Engine correction: rapier 0.36.1's Coulomb solver caps each contact point's friction impulse
//!    along `K⁻¹·v` (K = the point's 2×2 tangential effective-mass matrix), not along the sliding
//!    velocity `v`. At the four corners of a box's bottom face K is anisotropic, so each corner's
//!    friction is tilted sideways by the same angle (the sideways parts cancel) and the net
//!    resistance is `κ·μ·N` with `κ = cos(tilt) < 1` (0.90–0.93 for these stacks pushed along
//!    their x axis). [`coulomb_corner_factor`] derives κ from the box's inertia; it matched the
//!    engine's deceleration of a freely sliding box to 4 digits for a 0.1 m cube (0.9363),
//!    a 12 mm and a 64 mm book, along both axes. The collider therefore gets `μ / κ`.
//!
//! The correction is exact for pushes along the stack's x axis (the convention of the gauge and
//! of the pushing task); pushed along y the same stack would resist 8–10 % less.

use nalgebra::{Isometry3, Matrix2, Vector2};
use rapier3d::prelude::CoefficientCombineRule;

use crate::{BoxObject, Error, Result};

/// Stack masses used in the paper, kg.
pub const PAPER_STACK_MASSES_KG: [f64; 5] = [0.300, 0.610, 0.930, 1.270, 1.610];

/// The paper's reference sliding resistance of each stack, N.
pub const PAPER_SLIDING_RESISTANCE_N: [f64; 5] = [1.5, 2.5, 3.5, 4.5, 5.5];

/// Density of bound paper, kg/m³ (0.8 g/cm³, typical of uncoated book paper).
pub const PAPER_DENSITY_KG_M3: f64 = 800.0;

/// Footprint of a trade paperback, m: 0.21 along the push (stack x), 0.15 across (stack y).
pub const BOOK_FOOTPRINT_M: [f64; 2] = [0.21, 0.15];

/// A book stack: its size, mass and the friction that gives its sliding resistance.
#[derive(Clone, Debug, PartialEq)]
pub struct BookStack {
    /// Name for reports, e.g. `stack-300g`.
    pub name: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Footprint along the stack's x (the push direction) and y, m.
    pub footprint_m: [f64; 2],
    /// Height, m (from the mass, footprint and paper density).
    pub height_m: f64,
    /// The sliding resistance the stack is built for, N.
    pub target_resistance_n: f64,
    /// The physical stack–table friction coefficient `F / (m·g)`.
    pub mu: f64,
    /// rapier's corner-friction factor κ for a push along x (see the module docs).
    pub engine_factor: f64,
    /// The coefficient put on the stack's collider: `μ / (κ · μ_table)`.
    pub collider_friction: f64,
}

impl BookStack {
    /// A stack of `mass_kg` of paper of `density_kg_m3` on `footprint_m`, whose sliding
    /// resistance on a table of coefficient `table_friction` under `gravity_m_s2` is
    /// `target_resistance_n`. Fails on non-positive inputs.
    pub fn new(
        mass_kg: f64,
        target_resistance_n: f64,
        footprint_m: [f64; 2],
        density_kg_m3: f64,
        gravity_m_s2: f64,
        table_friction: f64,
    ) -> Result<Self> {
        for (name, value) in [
            ("mass_kg", mass_kg),
            ("target_resistance_n", target_resistance_n),
            ("footprint_m", footprint_m[0]),
            ("footprint_m", footprint_m[1]),
            ("density_kg_m3", density_kg_m3),
            ("gravity_m_s2", gravity_m_s2),
            ("table_friction", table_friction),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    expected: "a finite value > 0",
                });
            }
        }
        let height_m = mass_kg / (density_kg_m3 * footprint_m[0] * footprint_m[1]);
        let mu = target_resistance_n / (mass_kg * gravity_m_s2);
        let half = [footprint_m[0] / 2.0, footprint_m[1] / 2.0, height_m / 2.0];
        let engine_factor = coulomb_corner_factor(half, Vector2::new(1.0, 0.0));
        Ok(Self {
            name: format!("stack-{:.0}g", mass_kg * 1000.0),
            mass_kg,
            footprint_m,
            height_m,
            target_resistance_n,
            mu,
            engine_factor,
            collider_friction: mu / (engine_factor * table_friction),
        })
    }

    /// The scene object of this stack (one rigid box: books in a stack do not slide on each other
    /// under pushes of a few newtons, their inter-book friction being about `0.4·m_above·g`).
    pub fn object(&self) -> BoxObject {
        BoxObject {
            name: self.name.clone(),
            half_extents_m: [
                self.footprint_m[0] / 2.0,
                self.footprint_m[1] / 2.0,
                self.height_m / 2.0,
            ],
            mass_kg: self.mass_kg,
            friction: self.collider_friction,
            friction_rule: CoefficientCombineRule::Multiply,
        }
    }

    /// The pose of the stack's centre resting on a table top at height `table_top_z_m`, centred at
    /// `xy_m`, axes aligned with the world.
    pub fn resting_pose(&self, table_top_z_m: f64, xy_m: [f64; 2]) -> Isometry3<f64> {
        Isometry3::translation(xy_m[0], xy_m[1], table_top_z_m + self.height_m / 2.0)
    }
}

/// The paper's five stacks on the default paper and footprint.
pub fn paper_stacks(gravity_m_s2: f64, table_friction: f64) -> Result<Vec<BookStack>> {
    PAPER_STACK_MASSES_KG
        .iter()
        .zip(PAPER_SLIDING_RESISTANCE_N)
        .map(|(&m, f)| {
            BookStack::new(
                m,
                f,
                BOOK_FOOTPRINT_M,
                PAPER_DENSITY_KG_M3,
                gravity_m_s2,
                table_friction,
            )
        })
        .collect()
}

/// The link-contact trials' boxes: the paper's five masses and sliding resistances in boxes of
/// `footprint_m` (x, y), all `height_m` tall (light boxes: the density follows from the mass),
/// named `box-<grams>g`.
///
/// # Errors
/// As [`BookStack::new`].
pub fn paper_boxes(
    gravity_m_s2: f64,
    table_friction: f64,
    footprint_m: [f64; 2],
    height_m: f64,
) -> Result<Vec<BookStack>> {
    PAPER_STACK_MASSES_KG
        .iter()
        .zip(PAPER_SLIDING_RESISTANCE_N)
        .map(|(&m, f)| {
            let density = m / (footprint_m[0] * footprint_m[1] * height_m);
            let mut b = BookStack::new(m, f, footprint_m, density, gravity_m_s2, table_friction)?;
            b.name = format!("box-{:.0}g", m * 1000.0);
            Ok(b)
        })
        .collect()
}

/// rapier's Coulomb corner-friction factor κ of a uniform box with `half_extents_m` sliding on its
/// bottom face in the direction `dir` (box frame, xy): the sliding resistance is `κ·μ·N`.
///
/// For the corner at `r = (±a, ±b, −c)` from the centre of mass, the tangential effective-mass
/// matrix is `K = (1/m)·1 + [r]ₓᵀ I⁻¹ [r]ₓ` restricted to xy, i.e. `m·K = [[1 + 3c²/(a²+c²) +
/// 3b²/(a²+b²), −3·(±a)(±b)/(a²+b²)], [·, 1 + 3c²/(b²+c²) + 3a²/(a²+b²)]]` (the mass cancels).
/// The solver's capped impulse points along `K⁻¹·dir`, so each corner contributes the fraction
/// `dir·K⁻¹dir / |K⁻¹dir|` of its cap along `dir`; κ is the mean over the four corners (they
/// carry equal loads for a push along an axis, where all four fractions are equal).
pub fn coulomb_corner_factor(half_extents_m: [f64; 3], dir: Vector2<f64>) -> f64 {
    let [a, b, c] = half_extents_m;
    let Some(u) = dir.try_normalize(1e-12) else {
        return 1.0;
    };
    let kxx = 1.0 + 3.0 * c * c / (a * a + c * c) + 3.0 * b * b / (a * a + b * b);
    let kyy = 1.0 + 3.0 * c * c / (b * b + c * c) + 3.0 * a * a / (a * a + b * b);
    let mut sum = 0.0;
    for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let kxy = -3.0 * (sx * a) * (sy * b) / (a * a + b * b);
        let k = Matrix2::new(kxx, kxy, kxy, kyy);
        let d = match k.try_inverse() {
            Some(inv) => inv * u,
            None => u,
        };
        sum += u.dot(&d) / d.norm();
    }
    sum / 4.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stacks_have_book_sizes_and_physical_friction() {
        let stacks = paper_stacks(9.81, 1.0).unwrap();
        assert_eq!(stacks.len(), 5);
        // 0.300 kg / (800 kg/m³ · 0.21 · 0.15 m²) = 11.9 mm; 1.610 kg → 63.9 mm.
        assert!((stacks[0].height_m - 0.011905).abs() < 1e-5);
        assert!((stacks[4].height_m - 0.063889).abs() < 1e-5);
        for (s, f) in stacks.iter().zip(PAPER_SLIDING_RESISTANCE_N) {
            assert!((s.mu * s.mass_kg * 9.81 - f).abs() < 1e-12);
            assert!(
                s.engine_factor > 0.85 && s.engine_factor < 1.0,
                "{}",
                s.engine_factor
            );
            assert!((s.collider_friction * s.engine_factor - s.mu).abs() < 1e-12);
        }
        // 1.5 N / (0.3 kg · 9.81 m/s²) = 0.5097.
        assert!((stacks[0].mu - 0.50968).abs() < 1e-4);
    }

    #[test]
    fn corner_factor_of_a_cube_is_the_analytic_tilt() {
        // Cube: m·K = [[4, ∓1.5], [∓1.5, 4]], so the tilt is atan(1.5/4) and κ = 4/√(16 + 2.25)
        // = 0.93633 (rapier measured 0.9363).
        let k = coulomb_corner_factor([0.05; 3], Vector2::new(1.0, 0.0));
        assert!((k - 4.0 / (16.0f64 + 2.25).sqrt()).abs() < 1e-12, "{k}");
        // A thin book resists less when pushed across than along.
        let along = coulomb_corner_factor([0.105, 0.075, 0.006], Vector2::new(1.0, 0.0));
        let across = coulomb_corner_factor([0.105, 0.075, 0.006], Vector2::new(0.0, 1.0));
        assert!(
            (along - 0.9043).abs() < 1e-3 && (across - 0.8187).abs() < 1e-3,
            "{along} {across}"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(BookStack::new(0.0, 1.5, BOOK_FOOTPRINT_M, 800.0, 9.81, 1.0).is_err());
        assert!(BookStack::new(0.3, f64::NAN, BOOK_FOOTPRINT_M, 800.0, 9.81, 1.0).is_err());
    }
}

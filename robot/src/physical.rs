//! Physical validity of a URDF's inertials and joint limits, and the option to skip it.
//!
//! A URDF can be well-formed and still describe no possible body: a negative principal moment,
//! moments that break the triangle inequality (no mass distribution has them), a robot with no
//! mass at all, a reversed or infinite joint limit. The dynamics then produce nonsense torques
//! or a singular mass matrix far from the cause, so [`Chain::from_urdf_str`] refuses them naming
//! the element; [`ChainOptions::allow_nonphysical`] accepts them on purpose.
//!
//! [`Chain::from_urdf_str`]: crate::Chain::from_urdf_str

use crate::math::Matrix3;
use crate::{Error, JointLimit, Result};

/// How strictly a URDF is checked when a [`crate::Chain`] is built from it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct ChainOptions {
    /// Accept inertials and joint limits that fail the physical checks (the default, `false`,
    /// refuses them with [`Error::Nonphysical`]). Structural checks (parse errors, nesting
    /// depth, xacro, non-finite numbers) apply either way.
    pub allow_nonphysical: bool,
}

impl ChainOptions {
    /// The options with [`ChainOptions::allow_nonphysical`] set to `allow`.
    pub fn with_allow_nonphysical(mut self, allow: bool) -> Self {
        self.allow_nonphysical = allow;
        self
    }
}

/// The heaviest link copre accepts as physical, kg.
const MAX_LINK_MASS_KG: f64 = 1e4;
/// The farthest centre of mass from its link frame copre accepts as physical, m.
const MAX_COM_OFFSET_M: f64 = 10.0;
/// The largest inertia element copre accepts as physical, kg·m².
const MAX_MOMENT_KG_M2: f64 = 1e4;
/// The largest joint speed and effort limits copre accepts as physical (rad/s, N·m), and the
/// largest position bound (rad).
const MAX_VELOCITY_RAD_S: f64 = 1e4;
const MAX_EFFORT_NM: f64 = 1e6;
const MAX_POSITION_RAD: f64 = 1e4;

/// Relative tolerance of the inertia checks (rounding in a URDF's printed moments).
const INERTIA_RTOL: f64 = 1e-6;

fn nonphysical(
    origin: &str,
    element: String,
    field: &'static str,
    value: impl ToString,
    expected: &str,
) -> Error {
    Error::Nonphysical {
        origin: origin.to_owned(),
        element,
        field,
        value: value.to_string(),
        expected: expected.to_owned(),
    }
}

/// Checks a link's inertial: a link with mass has a positive semi-definite inertia about its
/// centre of mass whose principal moments satisfy the triangle inequality (I₁ + I₂ ≥ I₃), within
/// a relative tolerance of 1e-6 of the trace; a link without mass has no inertia (mass 0 with
/// inertia 0 is how a URDF writes "no inertial"). A point mass (inertia 0) is accepted: it is
/// the limit of a small body and common in URDFs.
pub(crate) fn check_inertial(origin: &str, link: &urdf_rs::Link) -> Result<()> {
    let inertial = &link.inertial;
    let mass = inertial.mass.value;
    let i = &inertial.inertia;
    let m = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let element = || format!("link `{}` inertial", link.name);
    let written = || {
        format!(
            "ixx {} ixy {} ixz {} iyy {} iyz {} izz {}",
            i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz
        )
    };
    let com = inertial.origin.xyz.0;
    let com_m = com.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(mass.is_finite() && mass <= MAX_LINK_MASS_KG) {
        return Err(nonphysical(
            origin,
            element(),
            "mass",
            mass,
            "a link mass of at most 10 000 kg",
        ));
    }
    if !(com_m.is_finite() && com_m <= MAX_COM_OFFSET_M) {
        return Err(nonphysical(
            origin,
            element(),
            "origin xyz",
            format!("{} {} {}", com[0], com[1], com[2]),
            "a centre of mass within 10 m of the link frame",
        ));
    }
    if !m
        .iter()
        .all(|v| v.is_finite() && v.abs() <= MAX_MOMENT_KG_M2)
    {
        return Err(nonphysical(
            origin,
            element(),
            "inertia",
            written(),
            "finite moments of at most 10 000 kg·m²",
        ));
    }
    if mass <= 0.0 {
        if m.iter().any(|v| *v != 0.0) {
            return Err(nonphysical(
                origin,
                element(),
                "mass",
                mass,
                "a positive mass for a link with an inertia",
            ));
        }
        return Ok(());
    }
    let scale = m.trace().abs().max(m.abs().max());
    let tol = INERTIA_RTOL * scale;
    let mut moments: Vec<f64> = m.symmetric_eigenvalues().iter().copied().collect();
    moments.sort_by(f64::total_cmp);
    if moments[0] < -tol {
        return Err(nonphysical(
            origin,
            element(),
            "inertia",
            written(),
            "a positive semi-definite inertia (every principal moment >= 0)",
        ));
    }
    // Sorted, the only inequality that can fail is I₁ + I₂ ≥ I₃.
    if moments[0] + moments[1] < moments[2] - tol {
        return Err(nonphysical(
            origin,
            element(),
            "inertia",
            written(),
            "principal moments with I1 + I2 >= I3 (the triangle inequality)",
        ));
    }
    Ok(())
}

/// Checks a moving joint's limit: for a revolute joint finite with lower < upper; velocity and
/// effort finite and positive (a continuous joint without `<limit>` has infinite ones, which
/// is how copre writes "none").
pub(crate) fn check_limit(origin: &str, limit: &JointLimit, bounded: bool) -> Result<()> {
    let element = || format!("joint `{}` limit", limit.name);
    if bounded
        && !(limit.lower_rad.is_finite()
            && limit.upper_rad.is_finite()
            && limit.lower_rad < limit.upper_rad
            && limit.lower_rad.abs().max(limit.upper_rad.abs()) <= MAX_POSITION_RAD)
    {
        return Err(nonphysical(
            origin,
            element(),
            "lower, upper",
            format!("{}, {}", limit.lower_rad, limit.upper_rad),
            "finite bounds with lower < upper, within ±10 000 rad",
        ));
    }
    let unlimited = limit.velocity_rad_s == f64::INFINITY && limit.effort_nm == f64::INFINITY;
    if !bounded && unlimited {
        return Ok(());
    }
    for (field, v, max, expected) in [
        (
            "velocity",
            limit.velocity_rad_s,
            MAX_VELOCITY_RAD_S,
            "a finite value > 0, at most 10 000 rad/s",
        ),
        (
            "effort",
            limit.effort_nm,
            MAX_EFFORT_NM,
            "a finite value > 0, at most 1 000 000 N·m",
        ),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(nonphysical(origin, element(), field, v, expected));
        }
    }
    Ok(())
}

/// Refuses a chain whose moving bodies carry no mass at all.
pub(crate) fn check_moving_mass(origin: &str, robot: &str, moving_mass_kg: f64) -> Result<()> {
    if moving_mass_kg > 0.0 {
        return Ok(());
    }
    Err(nonphysical(
        origin,
        format!("robot `{robot}`"),
        "mass",
        moving_mass_kg,
        "links below the first joint with positive <mass> in their <inertial>",
    ))
}

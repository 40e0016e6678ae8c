//! [`Chain`]: a serial kinematic chain loaded from a URDF, from a base link to a tip frame, with
//! its joints ([`ChainJoint`]) and rigid bodies ([`ChainLink`]). Its frames and its policy for
//! joint vectors of the wrong length are documented on [`Chain`]; the URDF loading is in
//! `chain_urdf.rs`, kinematics in `kinematics.rs`, dynamics in `dynamics.rs`.

use std::path::Path;

use crate::collision::CollisionShape;
use crate::inertia::RigidInertia;
use crate::kinematics::Frame;
use crate::math::{Isometry3, Matrix3, UnitVector3, Vector3};
use crate::{ChainOptions, Error, JointLimits, Result};

/// The most moving joints a chain may have (internal buffers are fixed-size arrays on the stack).
pub const MAX_DOF: usize = 16;

/// The kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum JointKind {
    /// A hinge with position limits.
    Revolute,
    /// A hinge without position limits.
    Continuous,
}

impl JointKind {
    /// The URDF `type` attribute of this kind.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Revolute => "revolute",
            Self::Continuous => "continuous",
        }
    }
}

/// One moving joint of a chain.
#[derive(Clone, Debug)]
pub struct ChainJoint {
    pub(crate) name: String,
    pub(crate) kind: JointKind,
    pub(crate) parent_from_joint: Isometry3,
    pub(crate) axis: UnitVector3,
    /// `parent_from_joint` as a matrix and a vector, for the hot paths.
    pub(crate) origin: Frame,
}

impl ChainJoint {
    /// The joint's URDF name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Revolute or continuous.
    pub fn kind(&self) -> JointKind {
        self.kind
    }

    /// Pose of the joint frame (at zero position) in the previous moving body's frame (the base
    /// body for the first joint), fixed joints in between included.
    pub fn parent_from_joint(&self) -> &Isometry3 {
        &self.parent_from_joint
    }

    /// The unit rotation axis in the joint's own frame (positive rotation by the right-hand rule).
    pub fn axis(&self) -> &UnitVector3 {
        &self.axis
    }
}

/// A rigid body of the chain: a URDF link together with every link fixed to it.
#[derive(Clone, Debug)]
pub struct ChainLink {
    pub(crate) name: String,
    pub(crate) inertia: RigidInertia,
    pub(crate) collisions: Vec<CollisionShape>,
    pub(crate) merged_links: Vec<(String, Isometry3)>,
}

impl ChainLink {
    /// The URDF name of the link whose frame this body uses.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Mass properties of the body (merged links included) in the body's frame.
    pub fn inertia(&self) -> &RigidInertia {
        &self.inertia
    }

    /// Collision shapes of the body and of every link merged into it, in the body's frame.
    pub fn collisions(&self) -> &[CollisionShape] {
        &self.collisions
    }

    /// Every URDF link that makes up this body (itself first) with its pose in the body frame:
    /// `(name, body_from_link)`. A viewer places URDF visuals with it.
    pub fn merged_links(&self) -> &[(String, Isometry3)] {
        &self.merged_links
    }
}

/// A serial chain of revolute/continuous joints from a base link to a tip frame, with the mass
/// properties and collision shapes of every body. Build one with [`Chain::from_urdf_file`] or
/// [`Chain::from_urdf_str`].
///
/// Moving body `i` is the child link of moving joint `i`, in that link's URDF frame (which is
/// also the joint's frame). Fixed joints are merged into the body above them (mass combined
/// about the new centre of mass, collision shapes carried along); subtrees hanging off the
/// base→tip path are frozen at zero and merged too, so their mass counts. The tip frame is the
/// tip link's frame, fixed to the last moving body.
///
/// # Input lengths
/// The kinematics and dynamics methods are hot paths (the simulator calls them at ≥ 1 kHz, many
/// times faster than real time), so they return no errors for joint vectors of the wrong
/// length: a `debug_assert!` flags one in debug builds, and in release builds a missing entry
/// reads as 0 and extra entries are ignored, so they never panic. Code that takes vectors from
/// users or files checks them with [`Chain::check_dof`] first.
#[derive(Clone, Debug)]
pub struct Chain {
    pub(crate) robot_name: String,
    pub(crate) urdf_text: String,
    pub(crate) base: ChainLink,
    pub(crate) tip_link: String,
    pub(crate) joints: Vec<ChainJoint>,
    pub(crate) links: Vec<ChainLink>,
    pub(crate) last_from_tip: Isometry3,
    pub(crate) last_from_tip_frame: Frame,
    pub(crate) limits: JointLimits,
}

impl Chain {
    /// Loads a chain from URDF text.
    ///
    /// `origin` names where the text came from (a path, or `"<string>"`) for error messages.
    /// `base` defaults to the URDF's root link; `tip` defaults to the only leaf link below the
    /// base.
    ///
    /// # Errors
    /// [`Error::Urdf`] for text that does not parse or is inconsistent (undeclared links,
    /// non-finite numbers, several roots or leaves when a default is needed, more than
    /// [`MAX_DOF`] moving joints); [`Error::LinkNotFound`] when `base` or `tip` is not a link;
    /// [`Error::NoChain`] when the tip does not descend from the base;
    /// [`Error::UnsupportedJoint`] for a prismatic, floating, planar, spherical or mimic joint on
    /// the base→tip path; [`Error::UrdfTooDeep`] for text nested deeper than
    /// [`crate::MAX_URDF_DEPTH`] (checked before parsing), [`Error::Urdf`] also for another root
    /// tag than `<robot>` or unexpanded xacro; [`Error::Nonphysical`] naming the element for an
    /// inertial or limit that is not physical (see [`ChainOptions`] to accept it on purpose).
    pub fn from_urdf_str(
        urdf_text: &str,
        origin: &str,
        base: Option<&str>,
        tip: Option<&str>,
    ) -> Result<Chain> {
        Self::from_urdf_str_with(urdf_text, origin, base, tip, ChainOptions::default())
    }

    /// [`Chain::from_urdf_str`] with `options`: with [`ChainOptions::allow_nonphysical`] a model
    /// whose inertials or limits fail the physical checks loads on purpose.
    ///
    /// # Errors
    /// As [`Chain::from_urdf_str`], without [`Error::Nonphysical`] when it is allowed.
    pub fn from_urdf_str_with(
        urdf_text: &str,
        origin: &str,
        base: Option<&str>,
        tip: Option<&str>,
        options: ChainOptions,
    ) -> Result<Chain> {
        crate::chain_urdf::load(urdf_text, origin, base, tip, options)
    }

    /// Loads a chain from a URDF file; see [`Chain::from_urdf_str`] for `base` and `tip`.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, [`Error::Urdf`] when it is not UTF-8 text, and
    /// every error of [`Chain::from_urdf_str`], with the path as origin.
    pub fn from_urdf_file(path: &Path, base: Option<&str>, tip: Option<&str>) -> Result<Chain> {
        Self::from_urdf_file_with(path, base, tip, ChainOptions::default())
    }

    /// [`Chain::from_urdf_file`] with `options` (see [`Chain::from_urdf_str_with`]).
    ///
    /// # Errors
    /// As [`Chain::from_urdf_file`], without [`Error::Nonphysical`] when it is allowed.
    pub fn from_urdf_file_with(
        path: &Path,
        base: Option<&str>,
        tip: Option<&str>,
        options: ChainOptions,
    ) -> Result<Chain> {
        let bytes = crate::input::read_bounded(path, crate::input::MAX_TEXT_BYTES, "URDF")?;
        let origin = path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| Error::Urdf {
            origin: origin.clone(),
            message: format!("not UTF-8 text ({e})"),
        })?;
        Self::from_urdf_str_with(&text, &origin, base, tip, options)
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Checks that a vector called `what` has one entry per joint.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] naming `what`, the expected and the given length.
    pub fn check_dof(&self, what: &str, len: usize) -> Result<()> {
        if len == self.dof() {
            Ok(())
        } else {
            Err(Error::DimensionMismatch {
                what: what.into(),
                expected: self.dof(),
                got: len,
            })
        }
    }

    /// The moving joints, base to tip.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// Names of the moving joints, base to tip.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Joint limits from the URDF `<limit>` elements; continuous joints get ±∞ position limits
    /// (and ∞ speed and effort when they have no `<limit>`).
    pub fn limits(&self) -> JointLimits {
        self.limits.clone()
    }

    /// The base link's name (the chain's fixed frame).
    pub fn base_link(&self) -> &str {
        &self.base.name
    }

    /// The tip link's name (the tool frame).
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// The exact URDF text the chain was loaded from. Payloads and mass scaling applied later
    /// ([`Chain::with_tip_payload`], [`Chain::with_scaled_link_masses`]) are not in it.
    pub fn urdf_text(&self) -> &str {
        &self.urdf_text
    }

    /// The URDF `<robot name>`.
    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }

    /// Total mass of the robot as loaded, kg: every moving body plus the base body (the base
    /// link and everything merged into it), payloads included.
    pub fn total_mass_kg(&self) -> f64 {
        self.base.inertia.mass_kg + self.links.iter().map(|l| l.inertia.mass_kg).sum::<f64>()
    }

    /// The moving bodies, one per joint, base to tip.
    pub fn links(&self) -> &[ChainLink] {
        &self.links
    }

    /// The fixed base body: the base link and everything merged into it. Its mass does not
    /// enter the dynamics; its collision shapes are for the simulator and viewer.
    pub fn base(&self) -> &ChainLink {
        &self.base
    }

    /// Pose of the tip frame in the last moving body's frame (in the base frame for a chain
    /// without joints).
    pub fn last_link_from_tip(&self) -> &Isometry3 {
        &self.last_from_tip
    }

    /// The chain with a held object rigidly attached to the tip (the simulator's block or book):
    /// `mass_kg` at `com_in_tip` (m, tip frame) with `inertia_at_com` (kg·m², tip axes) is
    /// combined into the last moving body.
    pub fn with_tip_payload(
        &self,
        mass_kg: f64,
        com_in_tip: Vector3,
        inertia_at_com: Matrix3,
    ) -> Chain {
        let payload = RigidInertia {
            mass_kg,
            com_m: com_in_tip,
            inertia_at_com_kg_m2: inertia_at_com,
        }
        .transformed(&self.last_from_tip);
        let mut out = self.clone();
        let body = match out.links.last_mut() {
            Some(last) => last,
            None => &mut out.base,
        };
        body.inertia = body.inertia.combined(&payload);
        out
    }

    /// The chain with the mass and inertia of each moving body multiplied by its entry of
    /// `scales` (the simulator's model perturbations; centres of mass stay).
    ///
    /// Entries must be finite and ≥ 0 (`debug_assert!`); in release builds a non-finite or
    /// negative entry, a missing entry and extra entries are treated as 1, 1 and ignored.
    pub fn with_scaled_link_masses(&self, scales: &[f64]) -> Chain {
        debug_assert_eq!(
            scales.len(),
            self.dof(),
            "with_scaled_link_masses: one scale per link"
        );
        let mut out = self.clone();
        for (link, &s) in out.links.iter_mut().zip(scales) {
            debug_assert!(
                s.is_finite() && s >= 0.0,
                "mass scale {s} must be finite and >= 0"
            );
            let s = if s.is_finite() && s >= 0.0 { s } else { 1.0 };
            link.inertia = link.inertia.scaled(s);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINKS: &str = r#"<robot name="two">
      <link name="base"><inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <link name="a"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <link name="b"><inertial><origin xyz="0.25 0 0"/><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
      <link name="tool"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
      <joint name="j2" type="continuous"><origin xyz="1 0 0"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
      <joint name="t" type="fixed"><origin xyz="0.5 0 0"/><parent link="b"/><child link="tool"/></joint>
    </robot>"#;

    #[test]
    fn accessors_describe_the_chain() {
        let c = Chain::from_urdf_str(TWO_LINKS, "<string>", None, None).unwrap();
        assert_eq!(c.dof(), 2);
        assert_eq!(c.joint_names(), ["j1", "j2"]);
        assert_eq!(
            (c.base_link(), c.tip_link(), c.robot_name()),
            ("base", "tool", "two")
        );
        assert!((c.total_mass_kg() - 3.5).abs() < 1e-15);
        let lim = c.limits();
        assert_eq!(lim.joints[0].effort_nm, 5.0);
        assert!(
            lim.joints[1].upper_rad.is_infinite() && lim.joints[1].velocity_rad_s.is_infinite()
        );
        assert!(c.check_dof("q", 3).is_err() && c.check_dof("q", 2).is_ok());
    }

    #[test]
    fn payload_adds_mass_at_the_tip() {
        let c = Chain::from_urdf_str(TWO_LINKS, "<string>", None, None).unwrap();
        let p = c.with_tip_payload(0.5, Vector3::zeros(), Matrix3::zeros());
        let last = p.links()[1].inertia();
        assert!((last.mass_kg - 1.0).abs() < 1e-15);
        // 0.5 kg at x = 0.25 and 0.5 kg at x = 0.5 (tip): CoM at 0.375.
        assert!((last.com_m.x - 0.375).abs() < 1e-15);
        assert!((p.total_mass_kg() - 4.0).abs() < 1e-15);
    }

    #[test]
    fn scaling_scales_each_link() {
        let c = Chain::from_urdf_str(TWO_LINKS, "<string>", None, None).unwrap();
        let s = c.with_scaled_link_masses(&[2.0, 0.5]);
        assert!((s.links()[0].inertia().mass_kg - 2.0).abs() < 1e-15);
        assert!((s.links()[1].inertia().mass_kg - 0.25).abs() < 1e-15);
        assert!((s.links()[1].inertia().inertia_at_com_kg_m2[(0, 0)] - 0.005).abs() < 1e-15);
    }
}

//! Turning a parsed URDF tree into a [`Chain`]: finding the base→tip path, merging fixed and
//! off-path links into the bodies they hang from, and validating every number on the way.

use std::collections::{HashMap, HashSet};

use crate::chain::{Chain, ChainJoint, ChainLink, JointKind, MAX_DOF};
use crate::collision::{CollisionShape, Geometry};
use crate::inertia::RigidInertia;
use crate::kinematics::Frame;
use crate::math::{Isometry3, Matrix3, UnitQuaternion, UnitVector3, Vector3};
use crate::physical::{self, ChainOptions};
use crate::urdf_text::check_plain_urdf;
use crate::{Error, JointLimit, JointLimits, Result};

/// Parses `urdf_text` and builds the chain from `base` (default: the root) to `tip` (default:
/// the only leaf below the base). `origin` names the text in errors. Unless
/// `options.allow_nonphysical`, every link's inertial and the moving joints' limits must be
/// physical ([`crate::physical`]).
/// The largest joint offset copre accepts, m (no arm is near this size; larger values are a
/// typo or a unit error, and overflow the dynamics).
pub const MAX_JOINT_OFFSET_M: f64 = 100.0;

/// Checks a joint's origin: finite, within [`MAX_JOINT_OFFSET_M`], finite angles.
fn check_origin(joint: &str, origin: &urdf_rs::Pose) -> std::result::Result<(), String> {
    let xyz = origin.xyz.0;
    let rpy = origin.rpy.0;
    let length = xyz.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(length.is_finite() && length <= MAX_JOINT_OFFSET_M) {
        return Err(format!(
            "joint `{joint}` origin xyz `{} {} {}`: expected an offset of at most \
             {MAX_JOINT_OFFSET_M} m",
            xyz[0], xyz[1], xyz[2]
        ));
    }
    if !rpy.iter().all(|v| v.is_finite() && v.abs() <= 1e3) {
        return Err(format!(
            "joint `{joint}` origin rpy `{} {} {}`: expected finite angles, rad",
            rpy[0], rpy[1], rpy[2]
        ));
    }
    Ok(())
}

pub(crate) fn load(
    urdf_text: &str,
    origin: &str,
    base: Option<&str>,
    tip: Option<&str>,
    options: ChainOptions,
) -> Result<Chain> {
    let err = |message: String| Error::Urdf {
        origin: origin.to_string(),
        message,
    };
    // Before the parser: it recurses per nesting level, and it would read xacro as plain XML.
    check_plain_urdf(urdf_text, origin)?;
    let robot = urdf_rs::read_from_string(urdf_text).map_err(|e| {
        // The parser names neither the line nor the element; the scan finds the attribute.
        err(crate::urdf_text::diagnose(urdf_text).unwrap_or_else(|| {
            let e = e.to_string();
            format!("cannot parse: {}", e.trim_start_matches("custom: "))
        }))
    })?;
    let tree = Tree::new(&robot).map_err(err)?;
    let physical = !options.allow_nonphysical;
    if physical {
        for link in &robot.links {
            physical::check_inertial(origin, link)?;
        }
    }

    // Names given by the user are checked before any default is looked for.
    let base_named = base.map(|name| tree.link(name)).transpose()?;
    let tip_named = tip.map(|name| tree.link(name)).transpose()?;
    let base_idx = match base_named {
        Some(i) => i,
        None => tree.root().map_err(err)?,
    };
    let tip_idx = match tip_named {
        Some(i) => i,
        None => tree.only_leaf_below(base_idx).map_err(err)?,
    };
    let path = tree.path(base_idx, tip_idx)?;

    // Bodies: index 0 is the base; each moving joint starts a new one.
    let mut bodies = vec![BodyAcc::new(tree.link_name(base_idx))];
    let mut joints = Vec::new();
    let mut limits = Vec::new();
    let next_child = |k: usize| path.get(k).map(|&j| tree.child_of(j));
    tree.merge(
        base_idx,
        next_child(0),
        Isometry3::identity(),
        &mut bodies[0],
    )
    .map_err(err)?;
    let mut body_from_frame = Isometry3::identity();
    for (k, &j) in path.iter().enumerate() {
        let joint = &robot.joints[j];
        let child = tree.child_of(j);
        check_origin(&joint.name, &joint.origin).map_err(err)?;
        let joint_origin = pose(&joint.origin);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute if joint.mimic.is_none() => Some(JointKind::Revolute),
            urdf_rs::JointType::Continuous if joint.mimic.is_none() => Some(JointKind::Continuous),
            ref other => {
                let kind = if joint.mimic.is_some() {
                    // A mimic joint is a revolute or continuous one driven by another: not a
                    // joint of its own to read or command.
                    "a mimic joint (it follows another joint)".to_owned()
                } else {
                    format!("{other:?}").to_lowercase()
                };
                return Err(Error::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind,
                });
            }
        };
        match kind {
            None => {
                body_from_frame *= joint_origin;
                let body = bodies.last_mut().ok_or_else(|| err("no body".into()))?;
                tree.merge(child, next_child(k + 1), body_from_frame, body)
                    .map_err(err)?;
            }
            Some(kind) => {
                let parent_from_joint = body_from_frame * joint_origin;
                let raw = Vector3::from(joint.axis.xyz.0);
                let axis = UnitVector3::try_new(raw, 1e-9)
                    .filter(|a| {
                        raw.iter().all(|x| x.is_finite())
                            && a.iter().all(|x| x.is_finite())
                            && (a.norm() - 1.0).abs() < 1e-9
                    })
                    .ok_or_else(|| {
                        err(format!(
                            "joint `{}` axis `{} {} {}`: expected a finite, non-zero direction",
                            joint.name, raw.x, raw.y, raw.z
                        ))
                    })?;
                let limit = joint_limit(joint, kind).map_err(err)?;
                if physical {
                    physical::check_limit(origin, &limit, kind == JointKind::Revolute)?;
                }
                limits.push(limit);
                joints.push(ChainJoint {
                    name: joint.name.clone(),
                    kind,
                    parent_from_joint,
                    axis,
                    origin: Frame::from_isometry(&parent_from_joint),
                });
                let mut body = BodyAcc::new(tree.link_name(child));
                body_from_frame = Isometry3::identity();
                tree.merge(child, next_child(k + 1), body_from_frame, &mut body)
                    .map_err(err)?;
                bodies.push(body);
            }
        }
    }
    if joints.len() > MAX_DOF {
        return Err(err(format!(
            "the chain has {} moving joints; copre supports at most {MAX_DOF}",
            joints.len()
        )));
    }
    if physical && !joints.is_empty() {
        let moving: f64 = bodies[1..].iter().map(|b| b.inertia.mass_kg).sum();
        physical::check_moving_mass(origin, &robot.name, moving)?;
    }
    let mut bodies = bodies.into_iter().map(BodyAcc::finish);
    let base_body = bodies.next().ok_or_else(|| err("no base body".into()))?;
    Ok(Chain {
        robot_name: robot.name.clone(),
        urdf_text: urdf_text.to_string(),
        base: base_body,
        tip_link: tree.link_name(tip_idx).to_string(),
        joints,
        links: bodies.collect(),
        last_from_tip: body_from_frame,
        last_from_tip_frame: Frame::from_isometry(&body_from_frame),
        limits: JointLimits { joints: limits },
    })
}

/// A URDF pose (xyz, then roll-pitch-yaw about fixed x, y, z axes) as an isometry.
fn pose(p: &urdf_rs::Pose) -> Isometry3 {
    Isometry3::from_parts(
        Vector3::from(p.xyz.0).into(),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn joint_limit(joint: &urdf_rs::Joint, kind: JointKind) -> Result<JointLimit, String> {
    let l = &joint.limit;
    let missing = l.lower == 0.0 && l.upper == 0.0 && l.effort == 0.0 && l.velocity == 0.0;
    let (lower_rad, upper_rad, velocity_rad_s, effort_nm) = match kind {
        JointKind::Revolute if missing => {
            return Err(format!("revolute joint `{}` has no <limit>", joint.name));
        }
        JointKind::Revolute => (l.lower, l.upper, l.velocity, l.effort),
        JointKind::Continuous if missing => (
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ),
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY, l.velocity, l.effort),
    };
    if lower_rad.is_nan() || upper_rad.is_nan() || lower_rad > upper_rad {
        return Err(format!(
            "joint `{}`: limit lower {} > upper {}",
            joint.name, l.lower, l.upper
        ));
    }
    if velocity_rad_s.is_nan() || effort_nm.is_nan() || velocity_rad_s < 0.0 || effort_nm < 0.0 {
        return Err(format!(
            "joint `{}`: limit velocity {} and effort {} must be >= 0",
            joint.name, l.velocity, l.effort
        ));
    }
    Ok(JointLimit {
        name: joint.name.clone(),
        lower_rad,
        upper_rad,
        velocity_rad_s,
        effort_nm,
    })
}

/// A body being assembled from merged links.
struct BodyAcc {
    name: String,
    inertia: RigidInertia,
    collisions: Vec<CollisionShape>,
    merged_links: Vec<(String, Isometry3)>,
}

impl BodyAcc {
    fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            inertia: RigidInertia::zero(),
            collisions: Vec::new(),
            merged_links: Vec::new(),
        }
    }

    fn finish(self) -> ChainLink {
        ChainLink {
            name: self.name,
            inertia: self.inertia,
            collisions: self.collisions,
            merged_links: self.merged_links,
        }
    }
}

/// Refuses a link or joint name with a control character (a newline or a terminal escape):
/// no robot names a part so, and every message that names the part would carry it.
fn check_name(what: &str, name: &str) -> Result<(), String> {
    if name.chars().any(char::is_control) {
        return Err(format!(
            "{what} name `{}` has a control character; expected a printable name",
            name.escape_debug()
        ));
    }
    Ok(())
}

/// Index over a parsed URDF: link names, each link's parent joint and child joints.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    index: HashMap<&'a str, usize>,
    parent_joint: Vec<Option<usize>>,
    child_joints: Vec<Vec<usize>>,
    joint_child: Vec<usize>,
    joint_parent: Vec<usize>,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self, String> {
        let mut index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            check_name("link", &l.name)?;
            if index.insert(l.name.as_str(), i).is_some() {
                return Err(format!("link `{}` is declared twice", l.name));
            }
            check_link_numbers(l)?;
        }
        let mut parent_joint = vec![None; robot.links.len()];
        let mut child_joints = vec![Vec::new(); robot.links.len()];
        let (mut joint_child, mut joint_parent) = (Vec::new(), Vec::new());
        let mut joint_names = HashSet::new();
        for (j, joint) in robot.joints.iter().enumerate() {
            check_name("joint", &joint.name)?;
            if !joint_names.insert(joint.name.as_str()) {
                return Err(format!("joint `{}` is declared twice", joint.name));
            }
            let find = |role: &str, name: &str| {
                index.get(name).copied().ok_or_else(|| {
                    format!(
                        "joint `{}`: {role} link `{name}` is not declared",
                        joint.name
                    )
                })
            };
            let p = find("parent", &joint.parent.link)?;
            let c = find("child", &joint.child.link)?;
            if parent_joint[c].is_some() {
                return Err(format!(
                    "link `{}` is the child of two joints",
                    joint.child.link
                ));
            }
            check_joint_numbers(joint)?;
            parent_joint[c] = Some(j);
            child_joints[p].push(j);
            joint_child.push(c);
            joint_parent.push(p);
        }
        let tree = Self {
            robot,
            index,
            parent_joint,
            child_joints,
            joint_child,
            joint_parent,
        };
        tree.check_acyclic()?;
        Ok(tree)
    }

    /// Every link must reach a root by its parents: one that does not sits on a cycle of joints
    /// (or below one), a part of the model that no root can place.
    fn check_acyclic(&self) -> Result<(), String> {
        let n = self.robot.links.len();
        let on_cycle: Vec<&str> = (0..n)
            .filter(|&start| {
                let mut cur = start;
                for _ in 0..=n {
                    match self.parent_joint[cur] {
                        None => return false,
                        Some(j) => cur = self.joint_parent[j],
                    }
                }
                true
            })
            .map(|i| self.link_name(i))
            .collect();
        if on_cycle.is_empty() {
            return Ok(());
        }
        let shown = on_cycle.len().min(8);
        let names = on_cycle[..shown]
            .iter()
            .map(|l| format!("`{l}`"))
            .collect::<Vec<_>>()
            .join(", ");
        let more = if on_cycle.len() > shown {
            format!(" and {} more", on_cycle.len() - shown)
        } else {
            String::new()
        };
        let (links, reach) = if on_cycle.len() == 1 {
            ("link", "does")
        } else {
            ("links", "do")
        };
        Err(format!(
            "{links} {names}{more} {reach} not reach a root link: the joints form a cycle; a \
             URDF is a tree, each link placed by one chain of joints from the root"
        ))
    }

    fn link_name(&self, i: usize) -> &'a str {
        &self.robot.links[i].name
    }

    fn child_of(&self, joint: usize) -> usize {
        self.joint_child[joint]
    }

    fn link(&self, name: &str) -> Result<usize> {
        self.index.get(name).copied().ok_or_else(|| {
            let mut names: Vec<&str> = self.robot.links.iter().map(|l| l.name.as_str()).collect();
            names.sort_unstable();
            Error::LinkNotFound {
                link: name.to_string(),
                available: names.join(", "),
            }
        })
    }

    fn root(&self) -> Result<usize, String> {
        let roots: Vec<usize> = (0..self.robot.links.len())
            .filter(|&i| self.parent_joint[i].is_none())
            .collect();
        match roots.as_slice() {
            [r] => Ok(*r),
            [] => Err("no root link (the joints form a cycle, or there are no links)".into()),
            many => Err(format!(
                "several root links ({}); name the base link",
                many.iter()
                    .map(|&i| self.link_name(i))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    fn only_leaf_below(&self, base: usize) -> Result<usize, String> {
        let mut leaves = Vec::new();
        let mut seen = HashSet::new();
        let mut stack = vec![base];
        while let Some(l) = stack.pop() {
            if !seen.insert(l) {
                continue;
            }
            if self.child_joints[l].is_empty() {
                leaves.push(l);
            }
            stack.extend(self.child_joints[l].iter().map(|&j| self.joint_child[j]));
        }
        match leaves.as_slice() {
            [l] => Ok(*l),
            [] => Err(format!(
                "no leaf link below `{}` (cycle)",
                self.link_name(base)
            )),
            many => {
                let mut names: Vec<&str> = many.iter().map(|&i| self.link_name(i)).collect();
                names.sort_unstable();
                Err(format!(
                    "several leaf links below `{}` ({}); name the tip link",
                    self.link_name(base),
                    names.join(", ")
                ))
            }
        }
    }

    /// The joints from `base` down to `tip`, in that order.
    fn path(&self, base: usize, tip: usize) -> Result<Vec<usize>> {
        let mut path = Vec::new();
        let mut cur = tip;
        while cur != base {
            let joint = self.parent_joint[cur].filter(|_| path.len() <= self.robot.joints.len());
            let Some(j) = joint else {
                return Err(Error::NoChain {
                    base: self.link_name(base).to_string(),
                    tip: self.link_name(tip).to_string(),
                });
            };
            path.push(j);
            cur = self.joint_parent[j];
        }
        path.reverse();
        Ok(path)
    }

    /// Merges `link` (at `body_from_link`) into `body`, with every subtree below it except the
    /// one starting at `skip` (the next link on the path). Off-path joints are frozen at zero.
    fn merge(
        &self,
        link: usize,
        skip: Option<usize>,
        body_from_link: Isometry3,
        body: &mut BodyAcc,
    ) -> Result<(), String> {
        let mut stack = vec![(link, body_from_link)];
        let mut seen = HashSet::new();
        while let Some((l, body_from_l)) = stack.pop() {
            if !seen.insert(l) {
                return Err(format!(
                    "link `{}` is reached twice (cycle)",
                    self.link_name(l)
                ));
            }
            let urdf = &self.robot.links[l];
            body.merged_links.push((urdf.name.clone(), body_from_l));
            let inertial = &urdf.inertial;
            let i = &inertial.inertia;
            let own = RigidInertia {
                mass_kg: inertial.mass.value,
                com_m: Vector3::zeros(),
                inertia_at_com_kg_m2: Matrix3::new(
                    i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
                ),
            };
            body.inertia = body
                .inertia
                .combined(&own.transformed(&(body_from_l * pose(&inertial.origin))));
            for c in &urdf.collision {
                let geometry = Geometry::from_urdf(&c.geometry)
                    .map_err(|e| format!("link `{}`: {e}", urdf.name))?;
                body.collisions.push(CollisionShape {
                    source_link: urdf.name.clone(),
                    body_from_shape: body_from_l * pose(&c.origin),
                    geometry,
                });
            }
            for &j in &self.child_joints[l] {
                let c = self.joint_child[j];
                if l == link && Some(c) == skip {
                    continue;
                }
                stack.push((c, body_from_l * pose(&self.robot.joints[j].origin)));
            }
        }
        Ok(())
    }
}

fn finite(what: &str, values: &[f64]) -> Result<(), String> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(format!("{what} has a non-finite value ({v})")),
        None => Ok(()),
    }
}

fn check_pose(what: &str, p: &urdf_rs::Pose) -> Result<(), String> {
    finite(&format!("{what} origin xyz"), &p.xyz.0)?;
    finite(&format!("{what} origin rpy"), &p.rpy.0)
}

fn check_link_numbers(l: &urdf_rs::Link) -> Result<(), String> {
    let what = format!("link `{}` inertial", l.name);
    let inertial = &l.inertial;
    check_pose(&what, &inertial.origin)?;
    let i = &inertial.inertia;
    finite(
        &what,
        &[
            inertial.mass.value,
            i.ixx,
            i.ixy,
            i.ixz,
            i.iyy,
            i.iyz,
            i.izz,
        ],
    )?;
    if inertial.mass.value < 0.0 {
        return Err(format!("{what}: negative mass {}", inertial.mass.value));
    }
    for c in &l.collision {
        check_pose(&format!("link `{}` collision", l.name), &c.origin)?;
    }
    Ok(())
}

fn check_joint_numbers(j: &urdf_rs::Joint) -> Result<(), String> {
    let what = format!("joint `{}`", j.name);
    check_pose(&what, &j.origin)?;
    finite(&format!("{what} axis"), &j.axis.xyz.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn urdf(joints: &str) -> String {
        format!(
            r#"<robot name="t">
              <link name="base"/>
              <link name="a"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
              <link name="side"><inertial><origin xyz="0 1 0"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
                <collision><geometry><sphere radius="0.1"/></geometry></collision></link>
              <link name="b"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
              {joints}
            </robot>"#
        )
    }

    const REV: &str = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

    #[test]
    fn off_path_fixed_child_merges_into_its_parent() {
        let text = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>{REV}</joint>
               <joint name="s" type="fixed"><origin xyz="1 0 0"/><parent link="a"/><child link="side"/></joint>
               <joint name="j2" type="revolute"><origin xyz="0 0 1"/><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>{REV}</joint>"#
        ));
        let c = Chain::from_urdf_str(&text, "<string>", None, Some("b")).unwrap();
        assert_eq!(c.dof(), 2);
        let a = c.links()[0].inertia();
        assert!((a.mass_kg - 2.0).abs() < 1e-15);
        // 1 kg at 0 and 1 kg at (1, 1, 0): CoM (0.5, 0.5, 0).
        assert!((a.com_m - Vector3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
        // The side link's sphere moved with it to (1, 0, 0) in a's frame.
        let s = &c.links()[0].collisions()[0];
        assert_eq!(s.source_link, "side");
        assert!(
            (s.body_from_shape.translation.vector - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15
        );
        // With two leaves the default tip is ambiguous.
        let e = Chain::from_urdf_str(&text, "<string>", None, None).unwrap_err();
        assert!(e.to_string().contains("several leaf links"), "{e}");
    }

    #[test]
    fn fixed_joint_on_the_path_folds_into_the_next_origin() {
        let text = urdf(
            r#"<joint name="f" type="fixed"><origin xyz="0 0 0.5"/><parent link="base"/><child link="a"/></joint>
               <joint name="j" type="continuous"><origin xyz="0 0 0.25"/><parent link="a"/><child link="b"/><axis xyz="0 0 2"/></joint>
               <joint name="s" type="fixed"><parent link="b"/><child link="side"/></joint>"#,
        );
        let c = Chain::from_urdf_str(&text, "<string>", None, Some("side")).unwrap();
        assert_eq!(c.dof(), 1);
        assert!((c.joints()[0].parent_from_joint().translation.vector.z - 0.75).abs() < 1e-15);
        assert!((c.joints()[0].axis().z - 1.0).abs() < 1e-15);
        assert!((c.base().inertia().mass_kg - 1.0).abs() < 1e-15);
        assert!((c.total_mass_kg() - 3.0).abs() < 1e-15);
    }

    #[test]
    fn refuses_bad_trees() {
        let dup = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/>{REV}</joint>
               <joint name="j2" type="revolute"><parent link="b"/><child link="a"/>{REV}</joint>"#
        ));
        let e = Chain::from_urdf_str(&dup, "x.urdf", None, None).unwrap_err();
        assert!(
            e.to_string().contains("child of two joints") && e.to_string().contains("x.urdf"),
            "{e}"
        );

        // base → a is a chain; side and b place each other, cut off from the root.
        let cycle = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/>{REV}</joint>
               <joint name="c1" type="fixed"><parent link="side"/><child link="b"/></joint>
               <joint name="c2" type="fixed"><parent link="b"/><child link="side"/></joint>"#
        ));
        let e = Chain::from_urdf_str(&cycle, "x.urdf", Some("base"), Some("a")).unwrap_err();
        assert!(
            e.to_string().contains("cycle") && e.to_string().contains("`side`, `b`"),
            "{e}"
        );

        let ghost = urdf(
            r#"<joint name="j1" type="fixed"><parent link="base"/><child link="nope"/></joint>"#,
        );
        let e = Chain::from_urdf_str(&ghost, "x.urdf", None, None).unwrap_err();
        assert!(e.to_string().contains("`nope` is not declared"), "{e}");

        let nolimit = urdf(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/></joint>"#,
        );
        let e = Chain::from_urdf_str(&nolimit, "x.urdf", Some("base"), Some("a")).unwrap_err();
        assert!(e.to_string().contains("no <limit>"), "{e}");

        let nan = urdf(&format!(
            r#"<joint name="j1" type="revolute"><origin xyz="nan 0 0"/><parent link="base"/><child link="a"/>{REV}</joint>"#
        ));
        let e = Chain::from_urdf_str(&nan, "x.urdf", Some("base"), Some("a")).unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");

        let zero_axis = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 0"/>{REV}</joint>"#
        ));
        let e = Chain::from_urdf_str(&zero_axis, "x.urdf", Some("base"), Some("a")).unwrap_err();
        assert!(e.to_string().contains("non-zero direction"), "{e}");
        // An axis whose squared length overflows normalises to nothing (a dead joint).
        let huge_axis = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1e200 1e200"/>{REV}</joint>"#
        ));
        assert!(Chain::from_urdf_str(&huge_axis, "x.urdf", Some("base"), Some("a")).is_err());
        let far = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="1e308 0 0"/><axis xyz="0 0 1"/>{REV}</joint>"#
        ));
        let e = Chain::from_urdf_str(&far, "x.urdf", Some("base"), Some("a")).unwrap_err();
        assert!(e.to_string().contains("at most 100 m"), "{e}");
    }

    #[test]
    fn mimic_joints_are_unsupported() {
        let text = urdf(&format!(
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="a"/>{REV}<mimic joint="x"/></joint>"#
        ));
        let e = Chain::from_urdf_str(&text, "<string>", Some("base"), Some("a")).unwrap_err();
        assert!(
            matches!(e, Error::UnsupportedJoint { ref joint, ref kind } if joint == "j1" && kind.contains("mimic"))
        );
    }
}

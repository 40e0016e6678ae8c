//! Hostile but well-formed URDFs (issue 15): physically impossible inertials and limits, the
//! wrong root, xacro and absurd nesting are refused naming the element, never a crash; a model
//! that fails the physical checks still loads on purpose with `ChainOptions::allow_nonphysical`.

use copre_robot::{Chain, ChainOptions, Error, MAX_URDF_DEPTH};

/// A two-joint arm whose second link's inertial and second joint's limit are given.
fn arm(inertial_b: &str, limit_j2: &str) -> String {
    format!(
        r#"<robot name="arm">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="b">{inertial_b}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><origin xyz="0 0 1"/><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>{limit_j2}</joint>
</robot>"#
    )
}

const GOOD_INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;
const GOOD_LIMIT: &str = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

fn load(text: &str) -> copre_robot::Result<Chain> {
    Chain::from_urdf_str(text, "arm.urdf", None, None)
}

fn nonphysical(e: &Error) -> Option<(&str, &str)> {
    match e {
        Error::Nonphysical { element, field, .. } => Some((element, field)),
        _ => None,
    }
}

fn allow() -> ChainOptions {
    ChainOptions::default().with_allow_nonphysical(true)
}

#[test]
fn the_reference_arm_loads() {
    assert_eq!(load(&arm(GOOD_INERTIAL, GOOD_LIMIT)).unwrap().dof(), 2);
}

/// Regression: a negative or non-positive-definite inertia, or moments breaking the triangle
/// inequality (no body has them), loaded and gave the dynamics nonsense torques. Each is now
/// refused naming the link; `allow_nonphysical` loads it on purpose.
#[test]
fn impossible_inertias_are_refused_naming_the_link() {
    for inertia in [
        r#"ixx="-0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        r#"ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1""#,
        r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5""#,
    ] {
        let text = arm(
            &format!(r#"<inertial><mass value="1"/><inertia {inertia}/></inertial>"#),
            GOOD_LIMIT,
        );
        let e = load(&text).unwrap_err();
        assert_eq!(
            nonphysical(&e),
            Some(("link `b` inertial", "inertia")),
            "{inertia}: {e:?}"
        );
        assert!(e.to_string().contains("arm.urdf"), "{e}");
        Chain::from_urdf_str_with(&text, "arm.urdf", None, None, allow()).unwrap();
    }
    // Inertia without mass.
    let text = arm(
        r#"<inertial><mass value="0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#,
        GOOD_LIMIT,
    );
    let e = load(&text).unwrap_err();
    assert_eq!(
        nonphysical(&e),
        Some(("link `b` inertial", "mass")),
        "{e:?}"
    );
}

/// Regression: a URDF whose links all have mass 0, or no inertials at all, loaded; the mass
/// matrix was singular only later, far from the cause. It is now refused at load.
#[test]
fn a_massless_robot_is_refused() {
    let none = r#"<robot name="ghost"><link name="base"/><link name="a"/>
      <joint name="j" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint></robot>"#;
    let zeros = arm(
        r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        GOOD_LIMIT,
    )
    .replace(r#"<mass value="1"/>"#, r#"<mass value="0"/>"#)
    .replace(r#"ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1""#, r#"ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0""#);
    for text in [none.to_owned(), zeros] {
        let e = load(&text).unwrap_err();
        assert_eq!(nonphysical(&e).map(|f| f.1), Some("mass"), "{e:?}");
        Chain::from_urdf_str_with(&text, "arm.urdf", None, None, allow()).unwrap();
    }
}

/// Regression: infinite or reversed limits, and an infinite or zero velocity or effort, loaded
/// (the sim and the driver then clamped to nothing). Revolute limits must now be finite with
/// lower < upper and velocity and effort finite and positive.
#[test]
fn infinite_reversed_or_zero_limits_are_refused_naming_the_joint() {
    for (limit, field) in [
        (
            r#"<limit lower="-1" upper="inf" effort="1" velocity="1"/>"#,
            "lower, upper",
        ),
        (
            r#"<limit lower="1" upper="1" effort="1" velocity="1"/>"#,
            "lower, upper",
        ),
        (
            r#"<limit lower="-1" upper="1" effort="1" velocity="inf"/>"#,
            "velocity",
        ),
        (
            r#"<limit lower="-1" upper="1" effort="0" velocity="1"/>"#,
            "effort",
        ),
    ] {
        let text = arm(GOOD_INERTIAL, limit);
        let e = load(&text).unwrap_err();
        assert_eq!(
            nonphysical(&e),
            Some(("joint `j2` limit", field)),
            "{limit}: {e:?}"
        );
        Chain::from_urdf_str_with(&text, "arm.urdf", None, None, allow()).unwrap();
    }
}

/// Regression: a file whose root is not `<robot>` (an SDF, a launch file) or that still holds
/// xacro macros was read by the parser as if it were a URDF. Both are now refused with the line
/// and what to do, whatever the options.
#[test]
fn another_root_tag_or_unexpanded_xacro_is_refused() {
    for (text, needle) in [
        (
            r#"<sdf version="1.6"><model name="m"/></sdf>"#.to_owned(),
            "<sdf>",
        ),
        (
            arm(GOOD_INERTIAL, GOOD_LIMIT).replace(
                "<link name=\"base\"/>",
                "<xacro:property name=\"l\" value=\"1\"/><link name=\"base\"/>",
            ),
            "xacro",
        ),
        (
            arm(GOOD_INERTIAL, GOOD_LIMIT)
                .replace(r#"<origin xyz="0 0 1"/>"#, r#"<origin xyz="0 0 ${l}"/>"#),
            "xacro",
        ),
    ] {
        for options in [ChainOptions::default(), allow()] {
            let e = Chain::from_urdf_str_with(&text, "arm.urdf", None, None, options).unwrap_err();
            assert!(
                matches!(e, Error::Urdf { .. }) && e.to_string().contains(needle),
                "{e}"
            );
            assert!(e.to_string().contains("line "), "{e}");
        }
    }
}

/// Regression: a URDF nested 30 000 elements deep (250 KB) overflowed the XML parser's stack
/// and aborted the process. The nesting is now measured by a byte scan before parsing and
/// refused past `MAX_URDF_DEPTH`, naming the line.
#[test]
fn a_urdf_nested_30000_deep_is_refused_without_overflowing() {
    let n = 30_000;
    let text = format!(
        "<robot name=\"deep\">\n<link name=\"a\">{}{}</link></robot>",
        "<visual>".repeat(n),
        "</visual>".repeat(n)
    );
    let e = load(&text).unwrap_err();
    assert!(
        matches!(
            e,
            Error::UrdfTooDeep {
                line: 2,
                limit: MAX_URDF_DEPTH,
                ..
            }
        ),
        "{e:?}"
    );
}

/// Regression: a joint or link name with a control character (here a tab and a newline, as
/// XML character references; XML forbids the terminal escape itself) loaded, and every message naming the part then
/// carried it to the user's terminal. Such a name is refused, shown escaped.
#[test]
fn a_name_with_a_control_character_is_refused_escaped() {
    let good = arm(GOOD_INERTIAL, GOOD_LIMIT);
    for (from, to, shown) in [
        (
            r#"joint name="j2""#,
            r#"joint name="j2&#9;x""#,
            r"joint name `j2\tx`",
        ),
        (
            r#"link name="b""#,
            r#"link name="b&#10;x""#,
            r"link name `b\nx`",
        ),
    ] {
        let text = good.replace(from, to);
        assert_ne!(text, good);
        let e = load(&text).unwrap_err().to_string();
        assert!(
            e.contains(shown) && e.contains("control character"),
            "{shown:?} missing in: {e}"
        );
    }
}

/// Regression: a value the parser cannot read came out as its bare message ("custom: invalid
/// float literal"), naming no line, element or attribute. The attribute is now named with its
/// line and value.
#[test]
fn an_unreadable_number_is_named_with_its_line_and_attribute() {
    let text = arm(
        GOOD_INERTIAL,
        r#"<limit lower="-1" upper="one" effort="1" velocity="1"/>"#,
    );
    let e = load(&text).unwrap_err().to_string();
    for want in [
        "arm.urdf",
        "line 6: <limit> attribute `upper` is `one`; expected a number",
    ] {
        assert!(e.contains(want), "{want:?} missing in: {e}");
    }
    assert!(!e.contains("custom:"), "{e}");
}

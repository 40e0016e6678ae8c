//! Bad URDF input gives an error value that names the problem, never a panic.

use crate::common::model_path;
use copre_robot::{Chain, Error};

const ARM: &str = r#"<robot name="arm">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="b"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="other"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="0.1" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn unsupported_joint_on_the_path_is_named() {
    let e = Chain::from_urdf_str(ARM, "<string>", Some("base"), Some("b")).unwrap_err();
    match e {
        Error::UnsupportedJoint { joint, kind } => {
            assert_eq!((joint.as_str(), kind.as_str()), ("slide", "prismatic"))
        }
        other => panic!("expected UnsupportedJoint, got {other:?}"),
    }
    // Off the path the prismatic joint is frozen at zero and its link merged (mass counts).
    let c = Chain::from_urdf_str(ARM, "<string>", Some("base"), Some("a")).unwrap();
    assert_eq!(c.dof(), 1);
    assert!((c.links()[0].inertia().mass_kg - 2.0).abs() < 1e-15);
}

#[test]
fn missing_link_is_named_with_the_alternatives() {
    let e = Chain::from_urdf_str(ARM, "<string>", None, Some("hand")).unwrap_err();
    match &e {
        Error::LinkNotFound { link, available } => {
            assert_eq!(link, "hand");
            assert!(available.contains("base") && available.contains("other"));
        }
        other => panic!("expected LinkNotFound, got {other:?}"),
    }
    let e = Chain::from_urdf_str(ARM, "<string>", Some("nope"), Some("a")).unwrap_err();
    assert!(matches!(e, Error::LinkNotFound { ref link, .. } if link == "nope"));
}

#[test]
fn tip_not_below_base_is_no_chain() {
    let e = Chain::from_urdf_str(ARM, "<string>", Some("a"), Some("base")).unwrap_err();
    assert!(
        matches!(e, Error::NoChain { ref base, ref tip } if base == "a" && tip == "base"),
        "{e:?}"
    );
    // Two roots (base and other): the base must be named.
    let e = Chain::from_urdf_str(ARM, "<string>", None, Some("a")).unwrap_err();
    assert!(e.to_string().contains("several root links"), "{e}");
}

#[test]
fn garbage_text_is_a_urdf_error_with_the_origin() {
    for text in [
        "",
        "not xml at all",
        "<robot",
        "<robot name='x'><link name='a'><inertial><mass value='heavy'/></inertial></link></robot>",
        "\u{0}\u{1}\u{2}",
    ] {
        match Chain::from_urdf_str(text, "garbage.urdf", None, None) {
            Err(Error::Urdf { origin, .. }) => assert_eq!(origin, "garbage.urdf"),
            other => panic!("{text:?}: expected Error::Urdf, got {other:?}"),
        }
    }
}

#[test]
fn every_truncation_of_a_real_model_is_an_error() {
    let text = std::fs::read_to_string(model_path("arx_l5.urdf")).unwrap();
    let end = text.rfind("</robot>").unwrap();
    let mut cut = 0;
    while cut < end {
        if text.is_char_boundary(cut) {
            let e = Chain::from_urdf_str(&text[..cut], "arx_l5.urdf (truncated)", None, None);
            assert!(e.is_err(), "cut at {cut} parsed");
        }
        cut += 37;
    }
}

#[test]
fn a_truncated_or_binary_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(model_path("g1_right_arm.urdf")).unwrap();
    let truncated = dir.path().join("truncated.urdf");
    std::fs::write(&truncated, &text[..text.len() / 2]).unwrap();
    let e = Chain::from_urdf_file(&truncated, None, None).unwrap_err();
    assert!(
        matches!(e, Error::Urdf { .. }) && e.to_string().contains("truncated.urdf"),
        "{e}"
    );

    let binary = dir.path().join("binary.urdf");
    std::fs::write(&binary, [0xff_u8, 0xfe, 0x00, 0x80]).unwrap();
    let e = Chain::from_urdf_file(&binary, None, None).unwrap_err();
    assert!(
        e.to_string().contains("binary.urdf") && e.to_string().contains("UTF-8"),
        "{e}"
    );

    let e = Chain::from_urdf_file(&dir.path().join("absent.urdf"), None, None).unwrap_err();
    assert!(
        matches!(e, Error::Io { .. }) && e.to_string().contains("absent.urdf"),
        "{e}"
    );
}

#[test]
fn urdf_text_is_kept_verbatim() {
    let text = std::fs::read_to_string(model_path("arx_l5.urdf")).unwrap();
    let c = Chain::from_urdf_str(&text, "<string>", None, None).unwrap();
    assert_eq!(c.urdf_text(), text);
    assert_eq!(c.robot_name(), "arx_l5");
}

#[test]
fn random_mutations_of_a_real_model_never_panic() {
    // Each mutant either loads or gives an error value; a panic fails the test.
    let text = std::fs::read_to_string(model_path("g1_right_arm.urdf")).unwrap();
    let bytes = text.as_bytes();
    let mut rng = crate::common::Rng::new(99);
    let alphabet = b"<>/=\"' 0123456789.-eEnaifxyz";
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..400 {
        let mut m = bytes.to_vec();
        for _ in 0..1 + (rng.uniform(0.0, 4.0) as usize) {
            let at = rng.uniform(0.0, m.len() as f64) as usize;
            let ch = alphabet[rng.uniform(0.0, alphabet.len() as f64) as usize];
            if rng.uniform(0.0, 1.0) < 0.5 {
                m[at] = ch;
            } else {
                m.remove(at);
            }
        }
        let s = String::from_utf8_lossy(&m);
        match Chain::from_urdf_str(&s, "mutant.urdf", None, None) {
            Ok(c) => {
                loaded += 1;
                // Whatever loaded must still evaluate without panicking.
                let q = vec![0.1; c.dof()];
                let _ = c.gravity_torques(&q, &copre_robot::math::default_gravity());
                let _ = c.forward_dynamics(&q, &q, &q, &copre_robot::math::default_gravity(), None);
            }
            Err(_) => refused += 1,
        }
    }
    assert!(
        loaded > 0 && refused > 0,
        "loaded {loaded}, refused {refused}"
    );
}

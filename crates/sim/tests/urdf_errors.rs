//! Bad URDF input gets a typed error that names the file and the element, never a panic.

use std::path::Path;

use sacsim_sim::{RobotDescription, UrdfError};

fn load(text: &str) -> Result<RobotDescription, UrdfError> {
    RobotDescription::from_str_with_base(text, "robot.urdf", Path::new("."))
}

fn two_links(joint: &str) -> String {
    format!(
        r#"<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>{joint}</robot>"#
    )
}

fn message(r: Result<RobotDescription, UrdfError>) -> String {
    let e = r.expect_err("must be rejected");
    let m = e.to_string();
    assert!(
        m.contains("robot.urdf"),
        "error does not name the file: {m}"
    );
    m
}

#[test]
fn missing_file_names_the_path() {
    let e = RobotDescription::from_file("/nonexistent/arm.urdf").unwrap_err();
    assert!(matches!(e, UrdfError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/arm.urdf"), "{e}");
}

#[test]
fn malformed_xml_is_a_parse_error() {
    let m = message(load("<robot name=\"r\"><link name=\"a\"></robot>"));
    assert!(m.contains("malformed"), "{m}");
    let m = message(load("<robot name=\"r\"><link name=\"a\">"));
    assert!(m.contains("malformed"), "{m}");
}

#[test]
fn unknown_joint_type_names_the_joint() {
    let m = message(load(&two_links(
        r#"<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>"#,
    )));
    assert!(m.contains("'j'") && m.contains("'hinge'"), "{m}");
}

#[test]
fn joint_naming_a_missing_link() {
    let m = message(load(&two_links(
        r#"<joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint>"#,
    )));
    assert!(m.contains("'j'") && m.contains("'ghost'"), "{m}");
}

#[test]
fn cycle_is_rejected() {
    let m = message(load(&two_links(
        r#"<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint>"#,
    )));
    assert!(m.contains("cycle"), "{m}");
    let three = r#"<robot name="r"><link name="root"/><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    let m = message(load(three));
    assert!(m.contains("cycle") || m.contains("tree"), "{m}");
}

#[test]
fn nan_attribute_names_the_element() {
    let m = message(load(&two_links(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
           <origin xyz="0 NaN 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>"#,
    )));
    assert!(
        m.contains("joint name=\"j\"") && m.contains("origin") && m.contains("xyz"),
        "{m}"
    );
    let m = message(load(
        &two_links("").replace("<mass value=\"1\"/>", "<mass value=\"inf\"/>"),
    ));
    assert!(m.contains("mass") && m.contains("link name=\"b\""), "{m}");
}

#[test]
fn second_parent_and_second_root_are_rejected() {
    let m = message(load(
        r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="c"/></joint>
        <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#,
    ));
    assert!(
        m.contains("'c'") && m.contains("j1") && m.contains("j2"),
        "{m}"
    );
    let m = message(load(
        r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#,
    ));
    assert!(m.contains("root"), "{m}");
}

#[test]
fn bad_limits_and_extension_values() {
    let m = message(load(&two_links(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
           <axis xyz="0 0 1"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#,
    )));
    assert!(m.contains("limit") && m.contains("lower"), "{m}");
    let m = message(load(&two_links(
        r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/>
           <axis xyz="0 0 1"/><sacsim:armature value="-2"/></joint>"#,
    )));
    assert!(m.contains("armature"), "{m}");
}

#[test]
fn unsupported_but_known_joint_types() {
    let m = message(load(&two_links(
        r#"<joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>"#,
    )));
    assert!(
        m.contains("floating") && m.contains("does not simulate"),
        "{m}"
    );
}

#[test]
fn meshes_are_kept_for_rendering_and_warned_about_for_collision() {
    let text = two_links(r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
           <axis xyz="0 0 1"/></joint>"#)
    .replace(
        "</inertial>",
        r#"</inertial><visual><geometry><mesh filename="package://pkg/meshes/b.stl"/></geometry></visual>
           <collision><geometry><mesh filename="meshes/b.stl"/></geometry></collision>"#,
    );
    let d = load(&text).expect("meshes are not an error");
    assert!(
        d.warnings.iter().any(|w| w.contains("mesh")),
        "{:?}",
        d.warnings
    );
    // A revolute joint without <limit> is simulated unlimited, with a warning.
    assert!(
        d.warnings.iter().any(|w| w.contains("without <limit>")),
        "{:?}",
        d.warnings
    );
    assert_eq!(d.dof(), 1);
}

/// Bad `<sacsim:soft_limit>` elements are refused with the file, the element and what was
/// expected; a good one is read with MuJoCo's defaults for what it leaves out.
#[test]
fn bad_soft_limits_are_refused_with_their_element() {
    let robot = |joint_type: &str, limit: &str, soft: &str| {
        format!(
            r#"<robot name="r" xmlns:sacsim="urn:sacsim"><link name="a"/><link name="b"/>
<joint name="j" type="{joint_type}"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>{limit}{soft}</joint></robot>"#
        )
    };
    let limit = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#;
    let cases = [
        (
            robot("revolute", limit, r#"<sacsim:soft_limit solref="0.02"/>"#),
            "expected 2 numbers (timeconst dampratio)",
        ),
        (
            robot("revolute", limit, r#"<sacsim:soft_limit solref="-0.02 1"/>"#),
            "expected a time constant > 0",
        ),
        (
            robot("revolute", limit, r#"<sacsim:soft_limit solref="0.02 x"/>"#),
            "expected a number",
        ),
        (
            robot("revolute", limit, r#"<sacsim:soft_limit solimp="0.9 1.2 0.001 0.5 2"/>"#),
            "0 < dmin <= dmax < 1",
        ),
        (
            robot("revolute", limit, r#"<sacsim:soft_limit solimp="0.9 0.95 0 0.5 2"/>"#),
            "width > 0",
        ),
        (
            robot("continuous", "", r#"<sacsim:soft_limit/>"#),
            "no position limit",
        ),
        (
            r#"<robot name="r" xmlns:sacsim="urn:sacsim"><link name="a"><sacsim:soft_limit/></link></robot>"#.to_string(),
            "belongs directly inside a <joint>",
        ),
    ];
    for (text, want) in cases {
        let e = sacsim_sim::RobotDescription::from_str_with_base(
            &text,
            "soft.urdf",
            std::path::Path::new("."),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("soft.urdf") && e.contains(want), "{want}: {e}");
    }
    let ok = robot(
        "revolute",
        limit,
        r#"<sacsim:soft_limit solref="0.03 0.9"/>"#,
    );
    let d =
        sacsim_sim::RobotDescription::from_str_with_base(&ok, "ok.urdf", std::path::Path::new("."))
            .unwrap();
    let s = d.joints[0].soft_limit.unwrap();
    assert_eq!((s.timeconst, s.dampratio), (0.03, 0.9));
    assert_eq!(
        (s.dmin, s.dmax, s.width, s.midpoint, s.power),
        (0.9, 0.95, 0.001, 0.5, 2.0)
    );
    // MuJoCo's impedance: dmin at zero violation, dmax from `width` on, the sigmoid between.
    assert_eq!(s.impedance(0.0), 0.9);
    assert_eq!(s.impedance(0.002), 0.95);
    assert!((s.impedance(0.0005) - 0.925).abs() < 1e-12);
    assert!((s.impedance(0.00025) - (0.9 + 0.05 * 0.125)).abs() < 1e-12);
}

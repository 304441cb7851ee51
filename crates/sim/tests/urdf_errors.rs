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
    assert!(
        e.line().is_some() && m.contains("line "),
        "error does not say where: {m}"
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
            "expected a time constant >= 1e-6 s",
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

#[test]
fn engine_qualified_soft_limits_and_substeps() {
    let robot = |top: &str, soft: &str| {
        format!(
            r#"<robot name="r" xmlns:sacsim="urn:sacsim">{top}<link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/>{soft}</joint></robot>"#
        )
    };
    let load = |text: &str| {
        sacsim_sim::RobotDescription::from_str_with_base(
            text,
            "engines.urdf",
            std::path::Path::new("."),
        )
    };
    let cases = [
        (
            robot("", r#"<sacsim:soft_limit engine="mujoco"/>"#),
            r#"'engine' is "mujoco": expected "rapier" or "chain""#,
        ),
        (
            robot(
                "",
                r#"<sacsim:soft_limit engine="rapier"/><sacsim:soft_limit engine="rapier"/>"#,
            ),
            r#"a second <sacsim:soft_limit> on engine "rapier" for joint "j""#,
        ),
        (
            robot("", r#"<sacsim:soft_limit/><sacsim:soft_limit/>"#),
            "a second <sacsim:soft_limit> naming no engine",
        ),
        (
            robot(r#"<sacsim:substeps value="4"/>"#, ""),
            "'engine' is missing",
        ),
        (
            robot(r#"<sacsim:substeps engine="rapier" value="0"/>"#, ""),
            "expected a whole number of substeps from 1 to 1000",
        ),
        (
            robot(r#"<sacsim:substeps engine="rapier" value="2.5"/>"#, ""),
            "expected a whole number of substeps",
        ),
        (
            robot(
                r#"<sacsim:substeps engine="chain" value="2"/><sacsim:substeps engine="chain" value="3"/>"#,
                "",
            ),
            r#"a second <sacsim:substeps> for engine "chain""#,
        ),
        (
            robot("", r#"<sacsim:substeps engine="chain" value="2"/>"#),
            "belongs directly inside <robot>",
        ),
    ];
    for (text, want) in cases {
        let e = load(&text).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("engines.urdf") && m.contains(want) && e.line().is_some(),
            "{want}: {m}"
        );
    }
    let d = load(&robot(
        r#"<sacsim:substeps engine="chain" value="3"/>"#,
        r#"<sacsim:soft_limit solref="0.03 1"/><sacsim:soft_limit engine="rapier" solref="0.05 0.7"/>"#,
    ))
    .unwrap();
    use sacsim_sim::EngineKind::{Chain, Rapier};
    assert_eq!(d.substeps_on(Chain), Some(3));
    assert_eq!(d.substeps_on(Rapier), None);
    let j = &d.joints[0];
    assert_eq!(j.soft_limit_on(Rapier).unwrap().timeconst, 0.05);
    assert_eq!(j.soft_limit_on(Chain).unwrap().timeconst, 0.03);
    let mut j = j.clone();
    j.set_soft_limit(sacsim_sim::SoftLimit::default());
    assert_eq!(
        j.soft_limit_on(Rapier),
        Some(sacsim_sim::SoftLimit::default())
    );
}

#[test]
fn unexpanded_xacro_is_refused_with_the_line_and_a_hint() {
    let text = two_links(
        "<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/>\n<origin xyz=\"$(optenv HUSKY_IMU_XYZ 0.19 0 0.149)\"/></joint>",
    );
    let m = message(load(&text));
    assert!(
        m.contains("line 3") && m.contains("<origin") && m.contains("xacro"),
        "{m}"
    );
}

#[test]
fn a_mechanical_reduction_that_is_not_a_number_is_gear_1_with_a_warning() {
    let text = two_links(
        r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>
<transmission name="t"><type>transmission_interface/SimpleTransmission</type>
<joint name="j"/><actuator name="m"><mechanicalReduction>reduction</mechanicalReduction></actuator></transmission>"#,
    );
    let d = load(&text).unwrap();
    assert_eq!(d.joints[0].gear, 1.0);
    assert!(
        d.warnings.iter().any(|w| w.contains("line 4")
            && w.contains("mechanicalReduction")
            && w.contains("gear 1")),
        "{:?}",
        d.warnings
    );
}

#[test]
fn a_missing_mesh_costs_its_visual_with_a_warning() {
    let text = r#"<robot name="r"><link name="a"><visual><geometry><mesh filename="package://arm/meshes/gone.stl"/></geometry></visual>
<visual><geometry><box size="1 1 1"/></geometry></visual></link></robot>"#;
    let d = load(text).unwrap();
    assert_eq!(d.links[0].visuals.len(), 1, "the box stays");
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("gone.stl") && w.contains("not found")),
        "{:?}",
        d.warnings
    );
}

#[test]
fn package_paths_resolve_through_the_search_path_and_the_ancestors() {
    let root = std::env::temp_dir().join(format!("sacsim-pkg-{}", std::process::id()));
    let pkg = root.join("share").join("myarm");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::write(
        pkg.join("meshes").join("link.stl"),
        b"solid x\nendsolid x\n",
    )
    .unwrap();
    // Up from the URDF's folder: <ancestor named myarm>/meshes/link.stl.
    let found = sacsim_sim::resolve_resource("package://myarm/meshes/link.stl", &pkg.join("urdf"));
    assert_eq!(found, pkg.join("meshes").join("link.stl"));
    assert!(found.is_file(), "{}", found.display());
    // Through SACSIM_PACKAGE_PATH from anywhere.
    let elsewhere = root.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    // SAFETY: this test alone reads and writes the variable.
    unsafe { std::env::set_var("SACSIM_PACKAGE_PATH", root.join("share")) };
    let found = sacsim_sim::resolve_resource("package://myarm/meshes/link.stl", &elsewhere);
    unsafe { std::env::remove_var("SACSIM_PACKAGE_PATH") };
    assert_eq!(found, pkg.join("meshes").join("link.stl"));
    let _ = std::fs::remove_dir_all(&root);
}

/// A small deterministic generator for the mutations.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One mutation of a robot file: a bad number, a missing, duplicated or truncated element, a
/// dropped attribute, a xacro expression.
fn mutate(base: &str, rng: &mut Lcg) -> String {
    let lines: Vec<&str> = base.lines().collect();
    let mut lines: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let k = rng.below(lines.len());
    let bad_numbers = [
        "abc", "1 2", "", "1e999", "nan", "1,2,3", "0 0 0 0", "--1", "0x10",
    ];
    match rng.below(7) {
        0 => {
            // Replace an attribute value with a bad number.
            let l = &lines[k];
            if let Some(i) = l.find("=\"")
                && let Some(j) = l[i + 2..].find('"')
            {
                let bad = bad_numbers[rng.below(bad_numbers.len())];
                lines[k] = format!("{}{}{}", &l[..i + 2], bad, &l[i + 2 + j..]);
            }
        }
        1 => {
            lines.remove(k);
        }
        2 => {
            let l = lines[k].clone();
            lines.insert(k, l);
        }
        3 => {
            let text = lines.join("\n");
            let cut = rng.below(text.len());
            return text[..cut].to_string();
        }
        4 => {
            // Drop one attribute.
            let l = lines[k].clone();
            if let Some(i) = l.find(" ")
                && let Some(j) = l[i..].find("\" ")
            {
                lines[k] = format!("{}{}", &l[..i], &l[i + j + 1..]);
            }
        }
        5 => {
            let l = lines[k].clone();
            if let Some(i) = l.find("=\"") {
                lines[k] = format!("{}$(find arm){}", &l[..i + 2], &l[i + 2..]);
            }
        }
        _ => {
            // Replace a tag name.
            let l = lines[k].clone();
            lines[k] = l
                .replacen("<link", "<lnk", 1)
                .replacen("<origin", "<orign", 1);
        }
    }
    lines.join("\n")
}

/// 300 mutated robot files: loading never panics, and every refusal names the file and the line;
/// what loads builds and steps on both engines without panicking.
#[test]
fn mutated_robot_files_never_panic_and_every_refusal_says_where() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/urdf");
    let bases: Vec<String> = ["reacher.urdf", "arm7.urdf", "planar3.urdf"]
        .iter()
        .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
        .collect();
    let mut rng = Lcg(12345);
    let (mut refused, mut loaded) = (0, 0);
    for i in 0..300 {
        let text = mutate(&bases[i % bases.len()], &mut rng);
        let outcome = std::panic::catch_unwind(|| {
            let r = load(&text);
            if let Ok(d) = &r {
                // What loads also builds and steps, on both engines.
                for engine in [sacsim_sim::Engine::Rapier, sacsim_sim::Engine::Chain] {
                    let params = sacsim_sim::SimParameters {
                        engine,
                        ..sacsim_sim::SimParameters::default()
                    };
                    if let Ok(mut sim) = sacsim_sim::Simulation::new(d.clone(), params) {
                        let zeros = vec![0.0; sim.dof()];
                        sim.step(&zeros).unwrap();
                        let _ = sim.link_pose(0);
                    }
                }
            }
            r.map(|_| ()).map_err(|e| (e.to_string(), e.line()))
        });
        match outcome {
            Err(_) => panic!("mutation {i} panicked:\n{text}"),
            Ok(Ok(())) => loaded += 1,
            Ok(Err((m, line))) => {
                refused += 1;
                assert!(m.contains("robot.urdf"), "mutation {i}: no file in: {m}");
                assert!(
                    line.is_some() && m.contains("line "),
                    "mutation {i}: no line in: {m}\n{text}"
                );
            }
        }
    }
    eprintln!("{refused} refused, {loaded} loaded");
    assert!(
        refused > 100,
        "the mutations must break most files: {refused} refused"
    );
}

#[test]
fn a_zero_subnormal_or_huge_gear_is_refused_with_its_line() {
    for gear in ["0", "-0", "1e-310", "1e-7", "1e13", "-1e300"] {
        let text = two_links(&format!(
            r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/>
<limit effort="5" velocity="1"/></joint>
<transmission name="t"><type>transmission_interface/SimpleTransmission</type>
<joint name="j"/><actuator name="m"><mechanicalReduction>{gear}</mechanicalReduction></actuator></transmission>"#
        ));
        let m = message(load(&text));
        assert!(
            m.contains("line 5") && m.contains("mechanicalReduction") && m.contains("gear"),
            "gear {gear}: {m}"
        );
    }
    // A large but sane gear (a harmonic drive's 160) and a negative one (a reversed motor) load.
    for gear in ["160", "-2"] {
        let text = two_links(&format!(
            r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>
<transmission name="t"><type>transmission_interface/SimpleTransmission</type>
<joint name="j"/><actuator name="m"><mechanicalReduction>{gear}</mechanicalReduction></actuator></transmission>"#
        ));
        assert_eq!(
            load(&text).unwrap().joints[0].gear,
            gear.parse::<f64>().unwrap()
        );
    }
}

#[test]
fn numbers_outside_the_range_the_physics_integrates_are_refused_with_their_line() {
    let cases = [
        r#"<limit lower="-1.7e308" upper="1.7e308" effort="1" velocity="1"/>"#,
        r#"<limit lower="-1" upper="1e39" effort="1" velocity="1"/>"#,
        r#"<limit lower="-1" upper="1" effort="1e300" velocity="1"/>"#,
        r#"<origin xyz="0 0 1e20"/>"#,
        r#"<dynamics damping="1e40"/>"#,
    ];
    for extra in cases {
        let text = two_links(&format!(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
{extra}</joint>"#
        ));
        let m = message(load(&text));
        assert!(
            m.contains("line 3") && m.contains("magnitude"),
            "{extra}: {m}"
        );
    }
    let heavy = r#"<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1e39"/>
<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#;
    let m = message(load(heavy));
    assert!(m.contains("line 1") && m.contains("mass"), "{m}");
    let armature = two_links(
        r#"<joint name="j" type="continuous" xmlns:sacsim="urn:sacsim"><parent link="a"/><child link="b"/>
<sacsim:armature value="1e30"/></joint>"#,
    );
    assert!(message(load(&armature)).contains("magnitude"));
}

#[test]
fn package_paths_stay_inside_their_package() {
    let base = Path::new("/opt/robots/my_arm/urdf");
    for uri in [
        "package://my_arm/../../etc/passwd",
        "package://my_arm//etc/passwd",
        "package://my_arm/meshes/../../../x.stl",
    ] {
        assert!(sacsim_sim::leaves_package(uri), "{uri}");
        let p = sacsim_sim::resolve_resource(uri, base);
        assert!(
            p.starts_with("/opt/robots/my_arm"),
            "{uri} resolved to {}",
            p.display()
        );
    }
    assert!(!sacsim_sim::leaves_package(
        "package://my_arm/meshes/../meshes/link.stl"
    ));
    let text = two_links(
        r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>"#,
    )
    .replace(
        r#"<link name="a"/>"#,
        r#"<link name="a"><visual><geometry><mesh filename="package://p/../../secret.stl"/></geometry></visual></link>"#,
    );
    let d = load(&text).unwrap();
    assert!(
        d.warnings.iter().any(|w| w.contains("leaves its package")),
        "{:?}",
        d.warnings
    );
}

/// `<sacsim:reference value>` is where a joint starts (MuJoCo's `qpos0`): read on a movable joint
/// (a simulation starts there), refused naming the file and the element on a fixed joint,
/// outside a `<joint>`, or with a value that is not a number.
#[test]
fn a_joints_reference_is_read_or_refused_with_its_element() {
    let robot = |joint_type: &str, reference: &str| {
        format!(
            r#"<robot name="r" xmlns:sacsim="urn:sacsim"><link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j" type="{joint_type}"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{reference}</joint></robot>"#
        )
    };
    let parse = |text: &str| {
        sacsim_sim::RobotDescription::from_str_with_base(
            text,
            "ref.urdf",
            std::path::Path::new("."),
        )
    };
    for (text, want) in [
        (
            robot("fixed", r#"<sacsim:reference value="0.3"/>"#),
            "no coordinate to start at",
        ),
        (
            robot("revolute", r#"<sacsim:reference value="x"/>"#),
            "expected a number",
        ),
        (
            r#"<robot name="r" xmlns:sacsim="urn:sacsim"><link name="a"><sacsim:reference value="1"/></link></robot>"#.to_string(),
            "belongs directly inside a <joint>",
        ),
    ] {
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains("ref.urdf") && e.contains(want), "{want}: {e}");
    }
    let d = parse(&robot("revolute", r#"<sacsim:reference value="0.25"/>"#)).unwrap();
    assert_eq!(d.joints[0].reference, 0.25);
    let sim = sacsim_sim::Simulation::new(
        d,
        sacsim_sim::SimParameters {
            dt: 0.01,
            substeps: 1,
            gravity: [0.0; 3],
            engine: sacsim_sim::EngineKind::Rapier,
            ..sacsim_sim::SimParameters::default()
        },
    )
    .unwrap();
    assert_eq!(sim.q(), [0.25], "the simulation starts at the reference");
    // Without the extension a joint starts at 0.
    assert_eq!(
        parse(&robot("revolute", "")).unwrap().joints[0].reference,
        0.0
    );
}

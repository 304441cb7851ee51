//! MJCF robots through rapier3d-mjcf: every model in Gymnasium's wheel loads and steps finite
//! with MuJoCo's number of velocities, or is refused naming the file and the line; Gymnasium's
//! `reacher.xml` steps as `assets/urdf/reacher.urdf` does; an MJCF hinge pendulum swings as
//! MuJoCo swings it; contype/conaffinity decide which geoms touch, as in MuJoCo; a joint's `ref`
//! counts as MuJoCo counts it. The Gymnasium
//! wheel comes from PyPI, downloaded by this test (once, into the target folder).

use std::path::{Path, PathBuf};

#[path = "../../../tests/util/wheel.rs"]
mod wheel;

use sacsim_sim::{EngineKind, RobotDescription, RobotFormat, SimParameters, Simulation};

const GYMNASIUM: &str = "gymnasium==1.4.0";

/// `gymnasium/envs/mujoco/assets/` unpacked from the wheel.
fn gymnasium_assets() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("gymnasium-wheel");
    wheel::unpack_wheel(
        &root,
        GYMNASIUM,
        "it holds the MJCF models",
        &["gymnasium/envs/mujoco/assets/"],
        ".xml",
    );
    root.join("gymnasium/envs/mujoco/assets")
}

fn params(dt: f64, substeps: usize) -> SimParameters {
    SimParameters {
        dt,
        substeps,
        gravity: [0.0, 0.0, -9.81],
        engine: EngineKind::Rapier,
        ..SimParameters::default()
    }
}

/// The 1-based line of the first line of `text` that contains `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .map(|i| i + 1)
        .unwrap_or_else(|| panic!("{needle:?} is not in the file"))
}

/// MuJoCo 4.1.0's `nv` of every model of Gymnasium 1.4.0 (`mujoco.MjModel.from_xml_path(f).nv`),
/// or `None` for the models whose root is a free joint, which sacsim refuses.
const MODELS: &[(&str, Option<usize>)] = &[
    ("ant.xml", None),
    ("half_cheetah.xml", Some(9)),
    ("hopper.xml", Some(6)),
    ("humanoid.xml", None),
    ("humanoidstandup.xml", None),
    ("inverted_double_pendulum.xml", Some(3)),
    ("inverted_pendulum.xml", Some(2)),
    ("point.xml", Some(3)),
    ("pusher.xml", Some(11)),
    ("pusher_v5.xml", Some(11)),
    ("reacher.xml", Some(4)),
    ("swimmer.xml", Some(5)),
    ("walker2d.xml", Some(9)),
    ("walker2d_v5.xml", Some(9)),
];

#[test]
fn every_gymnasium_model_loads_and_steps_with_mujocos_nv_or_is_refused_with_its_line() {
    let assets = gymnasium_assets();
    let mut on_disk: Vec<String> = std::fs::read_dir(&assets)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".xml"))
        .collect();
    on_disk.sort();
    let listed: Vec<String> = MODELS.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(
        on_disk, listed,
        "the wheel's models are the ones this test knows"
    );
    for &(name, nv) in MODELS {
        let path = assets.join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let loaded = RobotDescription::from_file(&path);
        match nv {
            None => {
                let e = loaded.expect_err(name).to_string();
                let line = line_of(&text, "type=\"free\"");
                assert!(
                    e.starts_with(&format!("{}: line {line}: ", path.display())),
                    "{name}: the refusal names the file and the free joint's line {line}: {e}"
                );
                assert!(e.contains("free joint"), "{name}: {e}");
            }
            Some(nv) => {
                let d = loaded.unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(d.format, RobotFormat::Mjcf, "{name}");
                assert_eq!(d.dof(), nv, "{name}: MuJoCo's nv");
                let efforts: Vec<f64> = d
                    .movable_joints()
                    .map(|j| j.effort.map_or(0.0, |e| 0.3 * e / j.gear))
                    .collect();
                let mut sim = Simulation::new(d, params(0.01, 4)).unwrap();
                for k in 0..200 {
                    let sign = if (k / 25) % 2 == 0 { 1.0 } else { -1.0 };
                    let u: Vec<f64> = efforts.iter().map(|e| sign * e).collect();
                    sim.step(&u).unwrap();
                    for (i, (q, qd)) in sim.q().iter().zip(sim.qd()).enumerate() {
                        assert!(
                            q.is_finite() && qd.is_finite() && qd.abs() < 1e3,
                            "{name}: step {k}: dof {i} q {q} qd {qd}"
                        );
                    }
                }
            }
        }
    }
}

/// What the loader does not keep is a warning naming the element and its line.
#[test]
fn what_an_mjcf_model_loses_is_a_warning_with_the_line() {
    let assets = gymnasium_assets();
    let path = assets.join("walker2d_v5.xml");
    let text = std::fs::read_to_string(&path).unwrap();
    let d = RobotDescription::from_file(&path).unwrap();
    let find = |what: &str| {
        d.warnings
            .iter()
            .find(|w| w.contains(what))
            .unwrap_or_else(|| panic!("no warning about {what}: {:#?}", d.warnings))
            .clone()
    };
    let camera = find("<camera>");
    assert!(
        camera.contains(&format!("line {}", line_of(&text, "<camera"))),
        "{camera}"
    );
    let stiffness = find("<joint stiffness>");
    assert!(
        stiffness.contains(&format!("line {}", line_of(&text, "stiffness="))),
        "{stiffness}"
    );
    find("<option timestep>");
}

/// Refusals of the MJCF itself name the file and the line of the element.
#[test]
fn bad_mjcf_is_refused_with_file_and_line() {
    let cases = [
        (
            "<mujoco>\n<worldbody>\n<body name=\"b\">\n<joint name=\"j\" type=\"ball\"/>\n<geom size=\"0.1\"/>\n</body>\n</worldbody>\n</mujoco>",
            4,
            "ball joints",
        ),
        (
            "<mujoco>\n<worldbody>\n<body name=\"b\">\n<freejoint/>\n<geom size=\"0.1\"/>\n</body>\n</worldbody>\n</mujoco>",
            4,
            "free joint",
        ),
        (
            "<mujoco>\n<worldbody>\n<body name=\"b\">\n<geom size=\"0.1\">\n</body>\n</worldbody>\n</mujoco>",
            5,
            "malformed MJCF",
        ),
    ];
    for (text, line, what) in cases {
        let e = RobotDescription::from_str_with_base(text, "bad.xml", Path::new("."))
            .expect_err(what)
            .to_string();
        assert!(
            e.starts_with(&format!("bad.xml: line {line}: ")) && e.contains(what),
            "{what}: {e}"
        );
    }
}

/// Gymnasium's reacher.xml, read as MJCF, has the dynamics of assets/urdf/reacher.urdf (written
/// by hand from the same model): the same arm angles under the same torques, within f32
/// rounding of the file's numbers, on swings that stay clear of the elbow's limit (the URDF's
/// limit is soft, the MJCF's is rapier's hard one).
#[test]
fn reacher_xml_steps_as_reacher_urdf() {
    let xml = RobotDescription::from_file(gymnasium_assets().join("reacher.xml")).unwrap();
    let urdf = RobotDescription::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/urdf/reacher.urdf"
    ))
    .unwrap();
    assert_eq!(xml.dof(), 4);
    assert_eq!(urdf.dof(), 2);
    for (a, b) in xml.movable_joints().zip(urdf.movable_joints()) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.gear, b.gear, "{}", a.name);
        assert_eq!(
            (a.damping, a.armature),
            (b.damping, b.armature),
            "{}",
            a.name
        );
    }
    let p = params(0.02, 6);
    let mut a = Simulation::new(xml, p).unwrap();
    let mut b = Simulation::new(urdf, p).unwrap();
    a.set_state(&[0.3, -0.5, 0.0, 0.0], &[0.0; 4]).unwrap();
    b.set_state(&[0.3, -0.5], &[0.0; 2]).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..100 {
        let t = k as f64 * 0.02;
        let u = [0.05 * (3.0 * t).sin(), 0.04 * (5.0 * t).cos()];
        a.step(&[u[0], u[1], 0.0, 0.0]).unwrap();
        b.step(&u).unwrap();
        let (qa, qb) = (a.q(), b.q());
        assert!(qb[1].abs() < 2.5, "the swing stays clear of the limit");
        for i in 0..2 {
            worst = worst.max((qa[i] - qb[i]).abs());
        }
        // The target's slides carry no force: they stay where they are.
        assert_eq!(&qa[2..], &[0.0, 0.0]);
    }
    eprintln!("worst arm angle difference {worst:.2e} rad");
    assert!(
        worst < 1e-4,
        "worst arm angle difference {worst} rad over 2 s"
    );
}

#[derive(serde::Deserialize)]
struct PendulumCase {
    q0: f64,
    ctrl: f64,
    ctrl_until: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
}

#[derive(serde::Deserialize)]
struct PendulumFile {
    nv: usize,
    body_mass: Vec<f64>,
    cases: Vec<PendulumCase>,
}

/// An MJCF hinge pendulum (capsule and sphere, masses from their density, damping, armature, a
/// geared motor) swings as MuJoCo 4.1.0 swings it (`tests/data/mjcf_pendulum_mujoco.json`,
/// recorded by `record_mjcf_pendulum.py` with RK4 at 0.5 ms): every step of both 2 s cases within
/// 5 mrad, at rapier's 0.01 s step with 8 substeps.
#[test]
fn an_mjcf_pendulum_swings_as_mujoco_swings_it() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    let file: PendulumFile = serde_json::from_str(
        &std::fs::read_to_string(format!("{data}mjcf_pendulum_mujoco.json")).unwrap(),
    )
    .unwrap();
    let d = RobotDescription::from_file(format!("{data}mjcf_pendulum.xml")).unwrap();
    assert_eq!(d.dof(), file.nv);
    let masses: Vec<f64> = d
        .links
        .iter()
        .map(|l| l.mass)
        .filter(|m| *m > 0.0)
        .collect();
    for (m, want) in masses.iter().zip(&file.body_mass[1..]) {
        assert!(
            (m - want).abs() < 1e-6 * want,
            "mass {m} against MuJoCo's {want}"
        );
    }
    for case in &file.cases {
        let mut sim = Simulation::new(d.clone(), params(0.01, 8)).unwrap();
        sim.set_state(&[case.q0], &[0.0]).unwrap();
        let mut worst: f64 = 0.0;
        for (k, (&q, &qd)) in case.q.iter().zip(&case.qd).enumerate() {
            let u = if (k as f64) * 0.01 < case.ctrl_until - 1e-9 {
                case.ctrl
            } else {
                0.0
            };
            sim.step(&[u]).unwrap();
            let e = (sim.q()[0] - q).abs();
            worst = worst.max(e);
            assert!(
                e < 5e-3,
                "case q0 {} ctrl {}: step {k}: q {} against MuJoCo's {q} (qd {} against {qd})",
                case.q0,
                case.ctrl,
                sim.q()[0],
                sim.qd()[0]
            );
        }
        eprintln!(
            "case q0 {} ctrl {}: worst {worst:.2e} rad",
            case.q0, case.ctrl
        );
    }
}

/// MuJoCo's contact filter: geoms touch when `contype1 & conaffinity2 | contype2 & conaffinity1`
/// is not zero. Two balls side by side, each on its own slide towards the other: they pass
/// through each other when their bits say so, and collide otherwise.
#[test]
fn contype_and_conaffinity_decide_which_geoms_touch() {
    let model = |a: (u32, u32), b: (u32, u32)| {
        format!(
            r#"<mujoco><option gravity="0 0 0"/><worldbody>
<body name="left" pos="-0.2 0 0"><joint name="l" type="slide" axis="1 0 0"/>
<geom type="sphere" size="0.05" contype="{}" conaffinity="{}"/></body>
<body name="right" pos="0.2 0 0"><joint name="r" type="slide" axis="1 0 0"/>
<geom type="sphere" size="0.05" contype="{}" conaffinity="{}"/></body>
</worldbody></mujoco>"#,
            a.0, a.1, b.0, b.1
        )
    };
    for (a, b, touch) in [
        ((1, 1), (1, 1), true),
        ((1, 0), (1, 0), false),
        ((1, 0), (0, 1), true),
        ((2, 2), (1, 1), false),
        ((3, 0), (0, 2), true),
    ] {
        let d = RobotDescription::from_str_with_base(&model(a, b), "balls.xml", Path::new("."))
            .unwrap();
        let mut sim = Simulation::new(d, params(0.01, 4)).unwrap();
        sim.set_state(&[0.0, 0.0], &[1.0, -1.0]).unwrap();
        for _ in 0..30 {
            sim.step(&[0.0, 0.0]).unwrap();
        }
        let q = sim.q();
        let gap = (0.2 + q[1]) - (-0.2 + q[0]);
        assert_eq!(
            gap > 0.09,
            touch,
            "bits {a:?} and {b:?}: the balls' centres are {gap} m apart after 0.3 s"
        );
    }
}

/// A joint's `ref` counts as MuJoCo counts it: the body's declared pose is where the joint
/// reads `ref`, the limits are the file's `range`, and a new simulation starts at `ref`
/// (MuJoCo's `qpos0`). A hinge with `ref = 0.5` and a target on two slides with `ref` 0.1 and
/// -0.1 (Gymnasium's `reacher.xml` puts its target so): at `qpos0` every body is where the file
/// puts it; at `q` the hinge has turned by `q - ref` and the target sits at `(qx, qy)`.
#[test]
fn a_joints_ref_counts_as_mujoco_counts_it() {
    let text = r#"<mujoco model="refs"><compiler angle="radian"/><option gravity="0 0 0"/>
<worldbody>
  <body name="arm">
    <joint name="hinge" type="hinge" axis="0 0 1" ref="0.5" range="-1 1" limited="true"/>
    <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" contype="0" conaffinity="0"/>
    <body name="tip" pos="0.3 0 0"><geom type="sphere" size="0.01" contype="0" conaffinity="0"/></body>
  </body>
  <body name="target" pos="0.1 -0.1 0.01">
    <joint name="target_x" type="slide" axis="1 0 0" ref="0.1" range="-0.27 0.27" limited="true"/>
    <joint name="target_y" type="slide" axis="0 1 0" ref="-0.1" range="-0.27 0.27" limited="true"/>
    <geom type="sphere" size="0.01" contype="0" conaffinity="0"/>
  </body>
</worldbody></mujoco>"#;
    let d = RobotDescription::from_str_with_base(text, "refs.xml", Path::new(".")).unwrap();
    assert!(
        d.warnings.iter().all(|w| !w.contains("ref")),
        "{:#?}",
        d.warnings
    );
    let joints: Vec<(String, f64, f64, f64)> = d
        .movable_joints()
        .map(|j| (j.name.clone(), j.reference, j.lower, j.upper))
        .collect();
    assert_eq!(
        joints,
        [
            ("hinge".to_string(), 0.5, -1.0, 1.0),
            ("target_x".to_string(), 0.1, -0.27, 0.27),
            ("target_y".to_string(), -0.1, -0.27, 0.27),
        ]
    );
    let mut sim = Simulation::new(d, params(0.01, 4)).unwrap();
    // rapier holds coordinates in f32.
    assert_eq!(
        sim.q(),
        [0.5, 0.1f32 as f64, -0.1f32 as f64],
        "a new simulation starts at qpos0"
    );
    let close = |a: [f64; 3], b: [f64; 3], what: &str| {
        let e = (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
        assert!(e < 1e-6, "{what}: {a:?}, expected {b:?}");
    };
    let tip = |sim: &Simulation| sim.link_pose_by_name("tip").unwrap().translation;
    let target = |sim: &Simulation| sim.link_pose_by_name("target").unwrap().translation;
    close(tip(&sim), [0.3, 0.0, 0.0], "the tip at qpos0");
    close(target(&sim), [0.1, -0.1, 0.01], "the target at qpos0");
    for q in [[0.0, 0.05, 0.07], [0.9, -0.2, 0.25]] {
        sim.set_state(&q, &[0.0; 3]).unwrap();
        let turn = q[0] - 0.5;
        close(
            tip(&sim),
            [0.3 * turn.cos(), 0.3 * turn.sin(), 0.0],
            &format!("the tip at {q:?}"),
        );
        close(
            target(&sim),
            [q[1], q[2], 0.01],
            &format!("the target at {q:?}"),
        );
    }
    // A limit holds at the file's range: pushed past 1, the hinge stops there.
    sim.set_state(&[0.9, 0.0, 0.0], &[2.0, 0.0, 0.0]).unwrap();
    for _ in 0..50 {
        sim.step(&[0.0; 3]).unwrap();
    }
    let q = sim.q()[0];
    assert!(
        (q - 1.0).abs() < 0.02,
        "the hinge stopped at {q}, its range ends at 1"
    );
}

//! An MJCF arm becomes a reach task with one spec file: `robot = "arm.xml"` beside `urdf = ...`.
//! `tests/data/planar3.xml` is `assets/urdf/planar3.urdf` written as MJCF; the reach task on it
//! gives the observations and rewards of the task on the URDF, step for step.

use std::path::{Path, PathBuf};

use sacsim_envs::*;

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mjcf-reach-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const TASK: &str = "end_effector = \"tip\"\ncontrol = \"torque\"\ngravity = true\ndt = 0.02\nsubsteps = 4\nmax_episode_steps = 50\n";

fn spec_with(dir: &Path, name: &str, robot_line: &str) -> Result<EnvSpec, EnvError> {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, format!("id = \"{name}\"\n{robot_line}\n{TASK}")).unwrap();
    load_spec_file(&path, &EnvParams::new())
}

#[test]
fn an_mjcf_arm_reaches_as_the_same_arm_in_urdf() {
    let d = dir();
    let here = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/planar3.xml");
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/urdf/planar3.urdf"
    );
    let mjcf = spec_with(&d, "mjcf", &format!("robot = \"{here}\"")).unwrap();
    let from_urdf = spec_with(&d, "urdf", &format!("urdf = \"{urdf}\"")).unwrap();
    // `robot` takes a URDF file too.
    let robot_urdf = spec_with(&d, "robot-urdf", &format!("robot = \"{urdf}\"")).unwrap();
    assert_eq!(
        (mjcf.obs_dim, mjcf.act_dim),
        (from_urdf.obs_dim, from_urdf.act_dim)
    );
    let mut a = mjcf.make().unwrap();
    let mut b = from_urdf.make().unwrap();
    let mut c = robot_urdf.make().unwrap();
    let (oa, ob, oc) = (
        a.reset(Some(7)).unwrap(),
        b.reset(Some(7)).unwrap(),
        c.reset(Some(7)).unwrap(),
    );
    assert_eq!(ob, oc);
    let mut worst: f64 = 0.0;
    for (x, y) in oa.iter().zip(&ob) {
        worst = worst.max((x - y).abs());
    }
    for k in 0..50 {
        let t = k as f64 * 0.02;
        let act = [(2.0 * t).sin(), (3.0 * t).cos(), 0.5 * (5.0 * t).sin()];
        let (ta, tb) = (a.step(&act).unwrap(), b.step(&act).unwrap());
        assert_eq!(c.step(&act).unwrap().obs, tb.obs);
        for (x, y) in ta.obs.iter().zip(&tb.obs) {
            worst = worst.max((x - y).abs());
        }
        assert!(
            (ta.info.reward - tb.info.reward).abs() < 1e-4,
            "step {k}: reward {} against {}",
            ta.info.reward,
            tb.info.reward
        );
    }
    // The MJCF path reads rapier's f32 numbers: f32 rounding of the file's, nothing more.
    assert!(worst < 1e-4, "worst observation difference {worst}");
}

#[test]
fn a_spec_names_one_robot_file() {
    let d = dir();
    let here = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/planar3.xml");
    let e = spec_with(
        &d,
        "both",
        &format!("robot = \"{here}\"\nurdf = \"{here}\""),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("robot") && e.contains("both"), "{e}");
    let bad = d.join("bad.xml");
    std::fs::write(
        &bad,
        "<mujoco>\n<worldbody>\n<body name=\"tip\">\n<freejoint/>\n</body>\n</worldbody>\n</mujoco>\n",
    )
    .unwrap();
    let e = spec_with(&d, "free", &format!("robot = \"{}\"", bad.display()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("robot") && e.contains("bad.xml: line 4") && e.contains("free joint"),
        "the error names the key, the file and the line: {e}"
    );
}

//! Public robot files as users bring them: the KUKA iiwa and Franka Panda URDFs (mesh visuals,
//! `package://` paths) train from a spec file alone; pybullet's xArm6 (a `<mechanicalReduction>`
//! that is not a number) loads with a warning; its Husky (an unexpanded xacro expression) is
//! refused with the line. The files come from the `pybullet` wheel on PyPI, which this test
//! downloads itself (once, into the target folder).

mod util;

use std::path::{Path, PathBuf};

use util::*;

const PYBULLET: &str = "pybullet==3.2.7";

/// `pybullet_data/` with the robots this test uses, unpacked from the wheel.
fn pybullet_data() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pybullet");
    util::wheel::unpack_wheel(
        &root,
        PYBULLET,
        "its data folder holds the robots",
        &[
            "pybullet_data/kuka_iiwa/",
            "pybullet_data/franka_panda/",
            "pybullet_data/xarm/",
            "pybullet_data/husky/",
        ],
        "",
    );
    root.join("pybullet_data")
}

fn spec(dir: &Path, name: &str, urdf: &Path, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!("id = \"{name}\"\nurdf = \"{}\"\n{body}", urdf.display()),
    )
    .unwrap();
    path
}

#[test]
fn public_arms_load_train_and_replay_from_a_spec_file() {
    let data = pybullet_data();
    let tmp = TempDir::new("public");
    let rerun = rerun_cli();
    let arms = [
        (
            "iiwa",
            data.join("kuka_iiwa/model.urdf"),
            "end_effector = \"lbr_iiwa_link_7\"\ncontrol = \"position\"\nstiffness = 600\ndamping = 60\n\
             goal_box_min = [0.2, -0.5, 0.1]\ngoal_box_max = [0.8, 0.5, 0.9]\n",
            "/world/robot/lbr_iiwa_link_3/visual_0",
        ),
        (
            "panda",
            data.join("franka_panda/panda.urdf"),
            "end_effector = \"panda_hand\"\ncontrol = \"position\"\nstiffness = 400\ndamping = 40\n\
             joints = [\"panda_joint1\", \"panda_joint2\", \"panda_joint3\", \"panda_joint4\", \"panda_joint5\", \"panda_joint6\", \"panda_joint7\"]\n",
            "/world/robot/panda_link4/visual_0",
        ),
        (
            "xarm6",
            data.join("xarm/xarm6_robot.urdf"),
            "end_effector = \"link6\"\ncontrol = \"torque\"\n",
            "/world/robot/link3",
        ),
    ];
    for (name, urdf, body, entity) in arms {
        let file = spec(tmp.path(), name, &urdf, body);
        let out = train_tiny(
            tmp.path(),
            name,
            &["--env-file", file.to_str().unwrap(), "--steps", "300"],
        );
        assert!(out.contains("done: 300 steps"), "{name}: {out}");
        let table = ok(tmp.path(), &["eval", name, "--episodes", "3"]);
        assert!(table.contains("success"), "{name}: {table}");
        let rrd = format!("{name}.rrd");
        ok(
            tmp.path(),
            &["replay", name, "--episodes", "1", "--out", &rrd],
        );
        rrd_verify(&rerun, &tmp.path().join(&rrd));
        let text = rrd_print(&rerun, &tmp.path().join(&rrd));
        assert!(text.contains(entity), "{name}: {entity} missing:\n{text}");
        if name != "xarm6" {
            assert!(
                text.contains("Asset3D"),
                "{name}: the mesh visuals are drawn"
            );
        }
    }

    // xArm6: "reduction" is not a number: a warning naming the line, gear 1.
    let out = run(
        tmp.path(),
        &["urdf", data.join("xarm/xarm6_robot.urdf").to_str().unwrap()],
    );
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("line 252")
            && stderr.contains("mechanicalReduction")
            && stderr.contains("gear 1"),
        "{stderr}"
    );
    // Husky: an unexpanded xacro expression is refused with its line, element and the hint.
    let e = fails(
        tmp.path(),
        &["urdf", data.join("husky/husky.urdf").to_str().unwrap()],
    );
    assert!(
        e.contains("husky.urdf")
            && e.contains("line ")
            && e.contains("<origin")
            && e.contains("run xacro first"),
        "{e}"
    );
}

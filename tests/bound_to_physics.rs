//! A run is bound to the physics it was trained on: the run folder records its env (resolved
//! parameters, content hashes of the spec and robot files) and keeps copies of those files;
//! `--resume` refuses a changed env unless allowed; `eval` and `replay` run on the saved copy
//! unless `--current-env`; a policy that does not fit the env is refused naming both shapes.
//! Also the smaller trust items of the run folder and spec files.

mod util;

use std::path::{Path, PathBuf};

use util::*;

/// A copy of the planar arm's spec and URDF in `dir/arm/`, returning the spec's path.
fn planar_arm(dir: &Path) -> PathBuf {
    let arm = dir.join("arm");
    std::fs::create_dir_all(arm.join("envs")).unwrap();
    std::fs::copy(
        repo().join("assets/urdf/planar3.urdf"),
        arm.join("planar3.urdf"),
    )
    .unwrap();
    let spec = std::fs::read_to_string(repo().join("assets/envs/reach-planar3.toml"))
        .unwrap()
        .replace("../urdf/planar3.urdf", "../planar3.urdf")
        .replace("id = \"reach-planar3\"", "id = \"my-arm\"");
    let path = arm.join("envs/my-arm.toml");
    std::fs::write(&path, spec).unwrap();
    path
}

/// The names of the planar arm's revolute joints, in file order.
fn revolute_joints(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("arm/planar3.urdf"))
        .unwrap()
        .lines()
        .filter(|l| l.contains("<joint") && l.contains("revolute"))
        .filter_map(|l| {
            l.split("name=\"")
                .nth(1)?
                .split('"')
                .next()
                .map(str::to_string)
        })
        .collect()
}

/// Rewrites the spec `text` at `spec` to actuate only `joints`, in this order.
fn actuate(spec: &Path, text: &str, joints: [&str; 2]) {
    let line = format!("end_effector = \"tip\"\njoints = {joints:?}");
    std::fs::write(spec, text.replace("end_effector = \"tip\"", &line)).unwrap();
}

const ARM_TINY: &[&str] = &[
    "--steps",
    "400",
    "--quiet",
    "--set",
    "learning_starts=100",
    "--set",
    "hidden=16,16",
    "--set",
    "batch_size=32",
    "--set",
    "eval_interval=200",
    "--set",
    "eval_episodes=2",
    "--set",
    "checkpoint_interval=200",
];

fn train_arm(dir: &Path, spec: &Path, out: &str) {
    let mut args = vec!["train", "--env-file", spec.to_str().unwrap(), "--out", out];
    args.extend_from_slice(ARM_TINY);
    ok(dir, &args);
}

fn mean_return(eval_json: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_str(eval_json.trim()).unwrap();
    v["mean_return"].as_f64().unwrap()
}

#[test]
fn a_resume_refuses_changed_physics_unless_allowed_and_eval_uses_the_saved_copy() {
    let tmp = TempDir::new("bound-physics");
    let spec = planar_arm(tmp.path());
    train_arm(tmp.path(), &spec, "run");
    let run = tmp.path().join("run");
    for f in [
        "env/record.json",
        "env/spec-my-arm.toml",
        "env/robot-planar3.urdf",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "run", "--episodes", "4", "--json"];
        args.extend_from_slice(extra);
        mean_return(&ok(tmp.path(), &args))
    };
    let before = eval(&[]);

    // dt changed after training: --resume refuses, saying what changed, and touches nothing.
    let text = std::fs::read_to_string(&spec).unwrap();
    std::fs::write(&spec, text.replace("dt = 0.02 ", "dt = 0.05 ")).unwrap();
    let untouched = snapshot(&run);
    let e = fails(tmp.path(), &["train", "--resume", "run", "--steps", "600"]);
    assert!(
        e.contains("dt is 0.05, was 0.02") && e.contains("--allow-env-change"),
        "{e}"
    );
    assert_eq!(
        snapshot(&run),
        untouched,
        "a refused resume changed the run folder"
    );

    // eval runs on the saved copy: the same returns as before the change; --current-env
    // runs on the changed file.
    assert_eq!(eval(&[]), before);
    assert_ne!(eval(&["--current-env"]), before);

    // A changed robot file is caught too (a joint's damping).
    std::fs::write(&spec, &text).unwrap();
    let urdf = tmp.path().join("arm/planar3.urdf");
    let robot = std::fs::read_to_string(&urdf).unwrap();
    std::fs::write(&urdf, robot.replacen("damping=\"", "damping=\"1", 1)).unwrap();
    let e = fails(tmp.path(), &["train", "--resume", "run", "--steps", "600"]);
    assert!(e.contains("robot file") && e.contains("has changed"), "{e}");
    std::fs::write(&urdf, &robot).unwrap();

    // Unchanged again: the resume goes through; with the change allowed, too, and it says so.
    ok(
        tmp.path(),
        &["train", "--resume", "run", "--steps", "600", "--quiet"],
    );
    std::fs::write(&spec, text.replace("dt = 0.02 ", "dt = 0.05 ")).unwrap();
    let out = run_cmd(
        tmp.path(),
        &[
            "train",
            "--resume",
            "run",
            "--steps",
            "800",
            "--quiet",
            "--allow-env-change",
        ],
    );
    assert!(out.0, "{}", out.2);
    assert!(out.2.contains("continuing on a changed env"), "{}", out.2);
}

fn run_cmd(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let o = run(dir, args);
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_policy_that_does_not_fit_its_env_is_refused_naming_both_shapes() {
    let tmp = TempDir::new("bound-shapes");
    let spec = planar_arm(tmp.path());
    train_arm(tmp.path(), &spec, "run");
    // Actuate two of the three joints after training: the action is 2-d, the policy's 3-d.
    let text = std::fs::read_to_string(&spec).unwrap();
    let movable = revolute_joints(tmp.path());
    actuate(&spec, &text, [&movable[0], &movable[1]]);
    let e = fails(
        tmp.path(),
        &["eval", "run", "--episodes", "1", "--current-env"],
    );
    assert!(
        e.contains("18-d observation and gives a 3-d action")
            && e.contains("18-d observation and a 2-d action"),
        "{e}"
    );
    // By default it runs on the saved copy, which fits.
    ok(tmp.path(), &["eval", "run", "--episodes", "1"]);
}

#[test]
fn toml_errors_name_the_line_they_are_on() {
    let tmp = TempDir::new("bound-toml-line");
    let spec = planar_arm(tmp.path());
    let text = std::fs::read_to_string(&spec).unwrap();
    // A duplicate key on line 2 (the first line is a comment in the shipped file).
    let lines: Vec<&str> = text.lines().collect();
    let id_line = lines.iter().position(|l| l.starts_with("id =")).unwrap();
    let mut doubled = lines.clone();
    doubled.insert(id_line + 1, "id = \"again\"");
    std::fs::write(&spec, doubled.join("\n")).unwrap();
    let out = ok(
        tmp.path(),
        &["envs", "--dir", spec.parent().unwrap().to_str().unwrap()],
    );
    let want = format!("line {}", id_line + 2);
    assert!(out.contains(&want), "expected {want}: {out}");
}

#[test]
fn relative_urdf_paths_keep_every_parent_step() {
    // From tmp/a/envs with --dir ., "../../urdf/one.urdf" is tmp/urdf/one.urdf; popping a kept
    // ".." would make it urdf/one.urdf below the current folder, where a decoy waits.
    let tmp = TempDir::new("bound-normalize");
    let envs = tmp.path().join("a/envs");
    std::fs::create_dir_all(envs.join("urdf")).unwrap();
    std::fs::create_dir_all(tmp.path().join("urdf")).unwrap();
    let real = std::fs::read_to_string(repo().join("assets/urdf/planar3.urdf")).unwrap();
    std::fs::write(tmp.path().join("urdf/one.urdf"), &real).unwrap();
    std::fs::write(envs.join("urdf/one.urdf"), "<robot name=\"decoy\"/>").unwrap();
    let spec = std::fs::read_to_string(repo().join("assets/envs/reach-planar3.toml"))
        .unwrap()
        .replace("../urdf/planar3.urdf", "../../urdf/one.urdf")
        .replace("id = \"reach-planar3\"", "id = \"one\"");
    std::fs::write(envs.join("one.toml"), spec).unwrap();
    let out = ok(&envs, &["envs", "--dir", ".", "--json"]);
    let row = out
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|r| r["id"] == "one")
        .unwrap();
    assert!(row["error"].is_null(), "{row}");
    assert_eq!(row["act_dim"], 3, "{row}");
}

#[test]
fn a_bad_sac_table_in_a_spec_is_reported_by_envs_naming_the_file() {
    let tmp = TempDir::new("bound-sac-table");
    let spec = planar_arm(tmp.path());
    let text = std::fs::read_to_string(&spec).unwrap();
    for (bad, key) in [
        ("tau = 1.5", "tau"),
        ("batch_size = 0", "batch_size"),
        ("no_such_key = 1", "no_such_key"),
    ] {
        std::fs::write(&spec, text.replace("[sac]", &format!("[sac]\n{bad}"))).unwrap();
        let out = ok(
            tmp.path(),
            &["envs", "--dir", spec.parent().unwrap().to_str().unwrap()],
        );
        let err = out
            .lines()
            .find(|l| l.trim_start().starts_with("error:"))
            .unwrap_or_else(|| panic!("{bad}: no error in {out}"));
        assert!(
            err.contains(spec.to_str().unwrap()) && err.contains(key),
            "{bad}: {err}"
        );
    }
}

#[test]
fn an_env_file_in_a_config_is_relative_to_the_config_and_names_the_run() {
    let tmp = TempDir::new("bound-config-file");
    planar_arm(tmp.path());
    std::fs::write(
        tmp.path().join("arm/run.toml"),
        "[env]\nfile = \"envs/my-arm.toml\"\n[sac]\ntotal_steps = 300\nlearning_starts = 100\nhidden = [8, 8]\nbatch_size = 16\neval_interval = 0\ncheckpoint_interval = 0\n",
    )
    .unwrap();
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let out = ok(
        &elsewhere,
        &["train", "--config", "../arm/run.toml", "--quiet"],
    );
    assert!(out.contains("runs/my-arm-sac-s0-"), "{out}");
    let run_dir = std::fs::read_dir(elsewhere.join("runs"))
        .unwrap()
        .flatten()
        .next()
        .unwrap()
        .path();
    // The run folder names the file absolutely: eval works from any folder.
    let config = std::fs::read_to_string(run_dir.join("config.toml")).unwrap();
    assert!(
        config.contains(tmp.path().join("arm/envs/my-arm.toml").to_str().unwrap()),
        "{config}"
    );
    ok(
        tmp.path(),
        &["eval", run_dir.to_str().unwrap(), "--episodes", "1"],
    );
}

#[test]
fn a_malformed_actions_file_is_an_error_on_resume_never_a_panic() {
    let tmp = TempDir::new("bound-actions");
    train_tiny(tmp.path(), "run", &[]);
    let path = tmp.path().join("run/actions.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["bins"] = serde_json::json!(0);
    std::fs::write(&path, v.to_string()).unwrap();
    let e = fails(tmp.path(), &["train", "--resume", "run", "--steps", "900"]);
    assert!(e.contains("actions.json") && e.contains("bins"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["early"] = serde_json::json!([]);
    std::fs::write(&path, v.to_string()).unwrap();
    let e = fails(tmp.path(), &["train", "--resume", "run", "--steps", "900"]);
    assert!(e.contains("actions.json") && e.contains("early"), "{e}");
}

#[test]
fn threads_beyond_the_cap_are_refused_by_name() {
    let tmp = TempDir::new("bound-threads");
    let e = fails(
        tmp.path(),
        &[
            "train",
            "--threads",
            "100000",
            "--out",
            "run",
            "--steps",
            "10",
        ],
    );
    assert!(e.contains("--threads 100000") && e.contains("256"), "{e}");
    assert!(!tmp.path().join("run").exists());
    let e = fails(
        tmp.path(),
        &[
            "train",
            "--out",
            "run",
            "--set",
            "buffer_size=4611686018427387904",
        ],
    );
    assert!(e.contains("buffer_size"), "{e}");
    assert!(!tmp.path().join("run").exists());
}

#[test]
fn replay_names_the_action_plots_by_the_actuated_joints_in_action_order() {
    let tmp = TempDir::new("bound-replay-names");
    let spec = planar_arm(tmp.path());
    let text = std::fs::read_to_string(&spec).unwrap();
    let joints = revolute_joints(tmp.path());
    assert_eq!(joints.len(), 3);
    // The third joint first, the first second, the second not actuated.
    actuate(&spec, &text, [&joints[2], &joints[0]]);
    train_arm(tmp.path(), &spec, "run");
    ok(tmp.path(), &["replay", "run", "--episodes", "1"]);
    let text = rrd_print(&rerun_cli(), &tmp.path().join("run/replay.rrd"));
    for name in [&joints[2], &joints[0]] {
        let entity = format!("/plots/actions/{name}");
        assert!(text.contains(&entity), "{entity} missing:\n{text}");
    }
    for absent in [
        format!("/plots/actions/{}", joints[1]),
        "/plots/actions/0".into(),
    ] {
        assert!(!text.contains(&absent), "{absent} drawn:\n{text}");
    }
}

/// A Reacher run recorded on `reacher.urdf`'s text from before its per-engine facts moved into
/// the file (the same physics, a different hash) evaluates and resumes with no env change; a
/// record of any other text is still refused.
#[test]
fn a_reacher_run_recorded_on_the_earlier_robot_file_still_matches() {
    let tmp = TempDir::new("bound-earlier-urdf");
    train_tiny(tmp.path(), "run", &["--env", "reacher"]);
    let before = ok(tmp.path(), &["eval", "run", "--episodes", "3", "--json"]);
    // Rewrite the run as the earlier build wrote it: the record's hash and the saved copy.
    let earlier = std::fs::read_to_string(
        repo().join("crates/envs/tests/data/reacher_before_engine_facts.urdf"),
    )
    .unwrap();
    let record_path = tmp.path().join("run/env/record.json");
    let record = std::fs::read_to_string(&record_path).unwrap();
    let now_hash = sacsim_envs::fnv1a64(sacsim_envs::REACHER_URDF.as_bytes());
    let old_hash = sacsim_envs::REACHER_URDF_EARLIER[0];
    assert!(record.contains(&now_hash), "{record}");
    let as_earlier = record.replace(&now_hash, old_hash).replace(
        &format!("\"bytes\": {}", sacsim_envs::REACHER_URDF.len()),
        &format!("\"bytes\": {}", earlier.len()),
    );
    std::fs::write(&record_path, &as_earlier).unwrap();
    std::fs::write(tmp.path().join("run/env/robot-reacher.urdf"), &earlier).unwrap();
    let (done, after, err) = run_cmd(tmp.path(), &["eval", "run", "--episodes", "3", "--json"]);
    assert!(done && !err.contains("changed"), "{err}");
    assert_eq!(mean_return(&after), mean_return(&before));
    let (done, _, err) = run_cmd(tmp.path(), &["train", "--resume", "run", "--steps", "700"]);
    assert!(done && !err.contains("changed"), "{err}");

    // Another text of the file is a change: eval is refused, naming the file.
    let other = earlier.replace("damping=\"1.0\"", "damping=\"1.5\"");
    let other_record = as_earlier
        .replace(old_hash, &sacsim_envs::fnv1a64(other.as_bytes()))
        .replace(
            &format!("\"bytes\": {}", earlier.len()),
            &format!("\"bytes\": {}", other.len()),
        );
    std::fs::write(&record_path, other_record).unwrap();
    std::fs::write(tmp.path().join("run/env/robot-reacher.urdf"), &other).unwrap();
    let e = fails(tmp.path(), &["eval", "run", "--episodes", "1"]);
    assert!(
        e.contains("reacher.urdf") && e.contains("has changed"),
        "{e}"
    );
}

/// A Pusher run whose `env/record.json` lacks the physics entry `key` (as one recorded before
/// sacsim recorded it), its entry checked by `check`: its resume is refused and its evaluation
/// too, both naming the entry, with nothing touched; `--current-env` evaluates it on today's
/// physics.
fn a_pusher_run_without(key: &str, check: impl Fn(&serde_json::Value)) {
    let tmp = TempDir::new(&format!("bound-pusher-{key}"));
    train_tiny(tmp.path(), "run", &["--env", "pusher"]);
    let record_path = tmp.path().join("run/env/record.json");
    let mut record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&record_path).unwrap()).unwrap();
    let physics = record["record"]["physics"]
        .as_object_mut()
        .expect("the record has a physics table");
    let entry = physics
        .remove(key)
        .unwrap_or_else(|| panic!("{key} not recorded"));
    check(&entry);
    std::fs::write(&record_path, serde_json::to_string_pretty(&record).unwrap()).unwrap();
    let before = snapshot(&tmp.path().join("run"));
    let e = fails(tmp.path(), &["train", "--resume", "run", "--steps", "700"]);
    assert!(e.contains(key) && e.contains("was not set"), "{e}");
    let e = fails(tmp.path(), &["eval", "run", "--episodes", "1"]);
    assert!(e.contains(key), "{e}");
    assert_eq!(snapshot(&tmp.path().join("run")), before, "nothing touched");
    ok(
        tmp.path(),
        &["eval", "run", "--episodes", "1", "--current-env"],
    );
}

/// A Pusher run records that the rapier backend sets the principal inertia frame of three of
/// its links itself (rapier-urdf's own was wrong for them); a run recorded before the backend
/// did, on other physics, has no such entry and reads as recorded on other physics.
#[test]
fn a_pusher_run_recorded_before_the_inertia_fix_reads_as_other_physics() {
    a_pusher_run_without(sacsim_envs::RAPIER_INERTIA_KEY, |entry| {
        assert!(
            entry.as_str().unwrap().contains("r_wrist_flex_link")
                && entry.as_str().unwrap().contains("object"),
            "{entry}"
        );
    });
}

/// A Pusher run records its contact model (`contacts = "mujoco"`, MuJoCo's soft contacts); one
/// recorded before the Pusher had them pushed with rapier's rigid contacts, has no such entry,
/// and reads as recorded on other physics.
#[test]
fn a_pusher_run_recorded_before_soft_contacts_reads_as_other_physics() {
    a_pusher_run_without("contacts", |entry| {
        // Recorded as TOML text.
        assert_eq!(entry.as_str(), Some("\"mujoco\""), "{entry}");
    });
}

/// A Pusher run on MuJoCo's soft contacts records that the rapier backend takes a wrist capsule
/// and the object's cylinder as MuJoCo 4.1.0 does; a run recorded before (parry3d's contact for
/// that pair, one point) has no such entry and reads as recorded on other physics.
#[test]
fn a_pusher_run_recorded_before_mujocos_capsule_cylinder_contacts_reads_as_other_physics() {
    a_pusher_run_without(sacsim_envs::SOFT_CAPSULE_CYLINDER_KEY, |entry| {
        assert_eq!(
            entry.as_str(),
            Some(format!("\"{}\"", sacsim_envs::SOFT_CAPSULE_CYLINDER).as_str()),
            "{entry}"
        );
    });
}

//! The `sacsim` binary end to end: train, eval, replay, the run folder, bad input, interruption
//! and resume.

mod util;

use std::path::Path;

use std::process::Stdio;
use std::time::{Duration, Instant};

use util::*;

#[test]
fn tiny_run_end_to_end() {
    let tmp = TempDir::new("e2e");
    let out = train_tiny(tmp.path(), "run", &[]);
    assert!(out.contains("done: 600 steps"), "{out}");
    let run = tmp.path().join("run");
    // The run folder holds the resolved config, metrics, evaluations, checkpoints and plots.
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    for key in [
        "[env]",
        "id = \"pendulum\"",
        "[sac]",
        "total_steps = 600",
        "hidden = [32, 32]",
        "batch_size = 64",
        "gamma = 0.99",
    ] {
        assert!(config.contains(key), "config.toml lacks {key}:\n{config}");
    }
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let lines: Vec<&str> = metrics.lines().collect();
    assert!(
        lines[0].starts_with("step,wall_time,episodes,updates,episode_return"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 1 + 6, "one row per 100 steps:\n{metrics}");
    assert!(lines[6].starts_with("600,"));
    let evals = std::fs::read_to_string(run.join("evals.csv")).unwrap();
    assert_eq!(evals.lines().count(), 3, "{evals}");
    for step in ["step-000000300", "step-000000600"] {
        let ck = run.join("checkpoints").join(step);
        for f in ["model.safetensors", "optimizer.safetensors", "state.json"] {
            assert!(ck.join(f).is_file(), "{step}/{f}");
        }
    }
    // Only the newest checkpoint keeps the replay buffer.
    assert!(
        run.join("checkpoints/step-000000600/replay.safetensors")
            .is_file()
    );
    assert!(
        !run.join("checkpoints/step-000000300/replay.safetensors")
            .exists()
    );
    for name in ["learning_curve", "entropy_alpha", "losses", "actions"] {
        assert_eq!(
            png_size(&run.join(format!("plots/{name}.png"))),
            (1200, 700),
            "{name}"
        );
        let svg = std::fs::read_to_string(run.join(format!("plots/{name}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("</svg>"),
            "{name}.svg"
        );
    }

    // eval: a table, and JSON for machines.
    let table = ok(tmp.path(), &["eval", "run", "--episodes", "4"]);
    assert!(
        table.contains("mean return") && table.contains("episodes     4"),
        "{table}"
    );
    let json: serde_json::Value =
        serde_json::from_str(ok(tmp.path(), &["eval", "run", "--episodes", "4", "--json"]).trim())
            .unwrap();
    for key in [
        "episodes",
        "mean_return",
        "std_return",
        "min_return",
        "max_return",
    ] {
        assert!(json.get(key).is_some(), "{key} missing from {json}");
    }
    assert_eq!(json["episodes"], 4);
    let min = json["min_return"].as_f64().unwrap();
    let max = json["max_return"].as_f64().unwrap();
    let mean = json["mean_return"].as_f64().unwrap();
    assert!(min <= mean && mean <= max && max < 0.0);
    // The same evaluation twice gives the same numbers; an older checkpoint evaluates too.
    let again: serde_json::Value =
        serde_json::from_str(ok(tmp.path(), &["eval", "run", "--episodes", "4", "--json"]).trim())
            .unwrap();
    assert_eq!(json, again);
    let old = ok(
        tmp.path(),
        &["eval", "run", "--checkpoint", "300", "--json"],
    );
    assert!(old.contains("\"checkpoint_step\":300"), "{old}");
    let e = fails(tmp.path(), &["eval", "run", "--checkpoint", "450"]);
    assert!(e.contains("450") && e.contains("300, 600"), "{e}");

    // replay: a Pendulum recording the official CLI accepts.
    let out = ok(
        tmp.path(),
        &["replay", "run", "--episodes", "2", "--out", "p.rrd"],
    );
    assert!(out.contains("p.rrd"), "{out}");
    {
        let rerun = rerun_cli();
        let p = tmp.path().join("p.rrd");
        rrd_verify(&rerun, &p);
        let text = rrd_print(&rerun, &p);
        for entity in [
            "/world/task/rod",
            "/world/task/bob",
            "/world/task/bob_trail",
            "/plots/actions/0",
            "/plots/reward/total",
            "/plots/task/theta",
        ] {
            assert!(text.contains(entity), "{entity} missing from rrd print");
        }
    }
}

#[test]
fn reacher_replay_shows_the_arm() {
    let tmp = TempDir::new("reacher");
    train_tiny(
        tmp.path(),
        "arm",
        &[
            "--env",
            "reacher",
            "--steps",
            "300",
            "--set",
            "eval_interval=0",
        ],
    );
    ok(tmp.path(), &["replay", "arm", "--episodes", "2"]);
    let rrd = tmp.path().join("arm/replay.rrd");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    let table = ok(tmp.path(), &["eval", "arm", "--episodes", "3"]);
    assert!(table.contains("reward_dist"), "{table}");
    {
        let rerun = rerun_cli();
        rrd_verify(&rerun, &rrd);
        let text = rrd_print(&rerun, &rrd);
        for entity in [
            "/world/robot/base/visual_0",
            "/world/robot/body0",
            "/world/robot/body0/visual_0",
            "/world/robot/body1",
            "/world/robot/fingertip",
            "/world/robot/joints",
            "/world/task/end_effector",
            "/world/task/goal",
            "/world/task/end_effector_trail",
            "/world/task/arena_n",
            "/plots/actions/joint1",
            "/plots/reward/reward_dist",
            "/plots/reward/reward_ctrl",
            "/plots/task/distance",
        ] {
            assert!(
                text.contains(entity),
                "{entity} missing from rrd print:\n{text}"
            );
        }
        assert!(
            text.contains("Capsules3D"),
            "the links are drawn as capsules"
        );
    }
}

#[test]
fn pusher_replay_shows_the_arm_the_object_the_goal_the_table_and_the_contacts() {
    let tmp = TempDir::new("pusher");
    train_tiny(
        tmp.path(),
        "push",
        &[
            "--env",
            "pusher",
            "--steps",
            "300",
            "--set",
            "eval_interval=0",
        ],
    );
    ok(tmp.path(), &["replay", "push", "--episodes", "1"]);
    let rrd = tmp.path().join("push/replay.rrd");
    let rerun = rerun_cli();
    rrd_verify(&rerun, &rrd);
    let text = rrd_print(&rerun, &rrd);
    for entity in [
        "/world/robot/r_shoulder_pan_link/visual_4",
        "/world/robot/r_wrist_roll_link/visual_2",
        "/world/robot/object/visual_0",
        "/world/robot/goal/visual_0",
        "/world/task/table_n",
        "/world/task/object",
        "/world/task/goal",
        "/world/task/contacts",
        "/plots/reward/reward_near",
        "/plots/reward/reward_dist",
        "/plots/reward/reward_ctrl",
        "/plots/task/contact",
    ] {
        assert!(
            text.contains(entity),
            "{entity} missing from rrd print:\n{text}"
        );
    }
}

#[test]
fn existing_run_folder_is_refused_and_untouched() {
    let tmp = TempDir::new("refuse");
    train_tiny(tmp.path(), "run", &["--steps", "300"]);
    let before = snapshot(&tmp.path().join("run"));
    let e = fails(
        tmp.path(),
        &["train", "--out", "run", "--steps", "300", "--quiet"],
    );
    assert!(
        e.contains("run") && e.contains("--resume") && e.contains("nothing was touched"),
        "{e}"
    );
    assert_eq!(before, snapshot(&tmp.path().join("run")));
    // A folder that is not a run is not replaced even with --force.
    std::fs::create_dir_all(tmp.path().join("mine")).unwrap();
    std::fs::write(tmp.path().join("mine/notes.txt"), "keep me").unwrap();
    let e = fails(
        tmp.path(),
        &["train", "--out", "mine", "--force", "--quiet"],
    );
    assert!(e.contains("not a sacsim run folder"), "{e}");
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("mine/notes.txt")).unwrap(),
        "keep me"
    );
    // --force on a run folder starts afresh.
    train_tiny(
        tmp.path(),
        "run",
        &["--steps", "300", "--force", "--seed", "3"],
    );
    let config = std::fs::read_to_string(tmp.path().join("run/config.toml")).unwrap();
    assert!(config.contains("seed = 3"));
}

/// `--force` replaces sacsim run folders only (they carry the `run.json` marker), and never
/// the current folder, one of its ancestors, the home folder or `/`, even with the marker.
/// Every refusal names the reason and leaves every file byte-identical.
#[test]
fn force_replaces_only_run_folders_and_never_protected_ones() {
    let tmp = TempDir::new("force");
    let root = tmp.path();
    let force_in = |cwd: &Path, out: &str, home: &Path| {
        let out = sacsim()
            .args([
                "train", "--force", "--out", out, "--steps", "300", "--quiet",
            ])
            .current_dir(cwd)
            .env("HOME", home)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!out.status.success(), "--force should have been refused");
        assert!(!stderr.contains("panicked"), "{stderr}");
        stderr
    };
    let elsewhere = root.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();

    // A project with a config.toml of its own: `--out .` there is refused.
    let project = root.join("project");
    std::fs::create_dir_all(&project).unwrap();
    std::fs::write(project.join("config.toml"), "[package]\nname = \"mine\"\n").unwrap();
    std::fs::write(project.join("notes.txt"), "keep me").unwrap();
    let before = snapshot(&project);
    let e = force_in(&project, ".", &elsewhere);
    assert!(
        e.contains("current folder") && e.contains("nothing was touched"),
        "{e}"
    );
    assert_eq!(before, snapshot(&project));
    // The same folder named from outside: no marker, so not a run folder.
    let e = force_in(root, "project", &elsewhere);
    assert!(
        e.contains("not a sacsim run folder") && e.contains("run.json"),
        "{e}"
    );
    assert_eq!(before, snapshot(&project));

    // A real run folder, with its marker.
    train_tiny(root, "run", &["--steps", "300"]);
    let run = root.join("run");
    let marker = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(marker.contains("sacsim-run") && marker.contains(env!("CARGO_PKG_VERSION")));
    let before = snapshot(&run);
    // ...is refused as the current folder,
    let e = force_in(&run, ".", &elsewhere);
    assert!(e.contains("current folder"), "{e}");
    // ...as an ancestor of the current folder (by relative and absolute path),
    std::fs::create_dir_all(run.join("plots/deeper")).unwrap();
    let before = {
        let _ = before;
        snapshot(&run)
    };
    let e = force_in(&run.join("plots/deeper"), "../..", &elsewhere);
    assert!(e.contains("ancestor of the current folder"), "{e}");
    let e = force_in(&run.join("plots"), run.to_str().unwrap(), &elsewhere);
    assert!(e.contains("ancestor of the current folder"), "{e}");
    // ...and as the home folder, even though it carries the marker.
    let e = force_in(root, "run", &run);
    assert!(e.contains("home folder"), "{e}");
    assert_eq!(before, snapshot(&run));
    // The root folder.
    let e = force_in(root, "/", &elsewhere);
    assert!(e.contains("root folder"), "{e}");
    // A run folder of the first release (config.toml, no marker) is not replaced either.
    let old = root.join("old-run");
    std::fs::create_dir_all(&old).unwrap();
    std::fs::copy(run.join("config.toml"), old.join("config.toml")).unwrap();
    let before_old = snapshot(&old);
    let e = force_in(root, "old-run", &elsewhere);
    assert!(e.contains("not a sacsim run folder"), "{e}");
    assert_eq!(before_old, snapshot(&old));
    // From elsewhere, the real run folder is replaced.
    train_tiny(root, "run", &["--steps", "300", "--force", "--seed", "5"]);
    assert!(
        std::fs::read_to_string(run.join("config.toml"))
            .unwrap()
            .contains("seed = 5")
    );
    assert!(!run.join("plots/deeper").exists());
}

#[test]
fn bad_input_gets_a_one_line_error_and_writes_nothing() {
    let tmp = TempDir::new("bad");
    let cases: &[(&[&str], &str)] = &[
        (&["train", "--env", "cartpole"], "cartpole"),
        (&["train", "--set", "no_such_key=1"], "no_such_key"),
        (&["train", "--set", "actor_lr=-0.001"], "actor_lr"),
        (&["train", "--set", "batch_size=2000000"], "batch_size"),
        (&["train", "--num-envs", "0"], "num_envs"),
        (&["train", "--steps", "0"], "total_steps"),
        (&["train", "--set", "gamma"], "KEY=VALUE"),
        (&["train", "--set", "hidden=big"], "hidden"),
        (&["train", "--threads", "0"], "--threads"),
        (&["train", "--config", "missing.toml"], "missing.toml"),
        (&["eval", "nowhere"], "nowhere"),
        (&["replay", "nowhere"], "nowhere"),
        (&["train", "--resume", "nowhere"], "nowhere"),
    ];
    for (args, needle) in cases {
        let e = fails(tmp.path(), args);
        assert!(
            e.contains(needle),
            "sacsim {args:?}: error does not name {needle}: {e}"
        );
        if !e.starts_with("error: invalid value") && !e.contains("Usage") {
            assert_eq!(
                e.trim().lines().count(),
                1,
                "sacsim {args:?}: not one line: {e}"
            );
        }
    }
    // Nothing was written: no runs/ folder appeared.
    assert!(!tmp.path().join("runs").exists());

    // A config file with a bad key names the file and the key.
    std::fs::write(tmp.path().join("bad.toml"), "gama = 0.9\n").unwrap();
    let e = fails(tmp.path(), &["train", "--config", "bad.toml"]);
    assert!(e.contains("bad.toml") && e.contains("gama"), "{e}");
    std::fs::write(tmp.path().join("arm.toml"), "env = \"reacher\"\n").unwrap();
    let e = fails(
        tmp.path(),
        &["train", "--config", "arm.toml", "--env", "pendulum"],
    );
    assert!(
        e.contains("arm.toml") && e.contains("reacher") && e.contains("pendulum"),
        "{e}"
    );
    std::fs::write(tmp.path().join("neg.toml"), "critic_lr = -1.0\n").unwrap();
    let e = fails(tmp.path(), &["train", "--config", "neg.toml"]);
    assert!(e.contains("critic_lr"), "{e}");

    // A folder that is not a run.
    std::fs::create_dir_all(tmp.path().join("foreign")).unwrap();
    let e = fails(tmp.path(), &["eval", "foreign"]);
    assert!(
        e.contains("foreign") && e.contains("not a sacsim run folder"),
        "{e}"
    );

    // Unwritable output: a path below a regular file.
    std::fs::write(tmp.path().join("file"), "x").unwrap();
    let e = fails(tmp.path(), &["train", "--out", "file/run", "--quiet"]);
    assert!(e.contains("file/run"), "{e}");
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("file")).unwrap(),
        "x"
    );

    // Replay into a folder that does not exist.
    train_tiny(tmp.path(), "run", &["--steps", "300"]);
    let e = fails(tmp.path(), &["replay", "run", "--out", "no/such/dir/x.rrd"]);
    assert!(e.contains("no/such/dir"), "{e}");
}

#[test]
fn corrupted_checkpoint_is_reported_and_left_alone() {
    let tmp = TempDir::new("corrupt");
    train_tiny(tmp.path(), "run", &["--steps", "300"]);
    let model = tmp
        .path()
        .join("run/checkpoints/step-000000300/model.safetensors");
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() - 100]).unwrap();
    let before = snapshot(&tmp.path().join("run"));
    let e = fails(tmp.path(), &["eval", "run"]);
    assert!(
        e.contains("model.safetensors") && e.contains("truncated"),
        "{e}"
    );
    let e = fails(tmp.path(), &["train", "--resume", "run", "--quiet"]);
    assert!(e.contains("model.safetensors"), "{e}");
    assert_eq!(before, snapshot(&tmp.path().join("run")));
}

fn wait_for(mut cond: impl FnMut() -> bool, secs: u64) -> bool {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(secs) {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

fn long_run(tmp: &TempDir, out: &str) -> std::process::Child {
    let args = tiny_args(
        out,
        &[
            "--steps",
            "200000",
            "--set",
            "checkpoint_interval=400",
            "--set",
            "eval_interval=0",
        ],
    );
    sacsim()
        .args(&args)
        .current_dir(tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn ctrl_c_saves_a_final_checkpoint_and_resume_continues() {
    let tmp = TempDir::new("sigint");
    let child = long_run(&tmp, "run");
    let ck = tmp.path().join("run/checkpoints");
    assert!(
        wait_for(|| sacsim_sac_checkpoints(&ck) >= 1, 120),
        "no checkpoint appeared"
    );
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted at step") && stderr.contains("--resume"),
        "{stderr}"
    );
    let step: u64 = stderr
        .split("interrupted at step ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(
        ck.join(format!("step-{step:09}/state.json")).is_file(),
        "final checkpoint at {step}"
    );
    // Resume to a budget just past the interruption.
    let target = (step + 200).to_string();
    let out = ok(
        tmp.path(),
        &["train", "--resume", "run", "--steps", &target, "--quiet"],
    );
    assert!(out.contains(&format!("done: {target} steps")), "{out}");
}

fn sacsim_sac_checkpoints(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with("step-"))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn kill_9_leaves_a_loadable_checkpoint_and_resume_works() {
    let tmp = TempDir::new("sigkill");
    let mut child = long_run(&tmp, "run");
    let ck = tmp.path().join("run/checkpoints");
    assert!(
        wait_for(|| sacsim_sac_checkpoints(&ck) >= 2, 120),
        "no checkpoints appeared"
    );
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    // Whatever the moment of the kill, the newest complete checkpoint loads.
    let json = ok(tmp.path(), &["eval", "run", "--episodes", "2", "--json"]);
    let v: serde_json::Value = serde_json::from_str(json.trim()).unwrap();
    let step = v["checkpoint_step"].as_u64().unwrap();
    assert!(step >= 400);
    let target = (step + 400).to_string();
    let out = ok(
        tmp.path(),
        &["train", "--resume", "run", "--steps", &target, "--quiet"],
    );
    assert!(out.contains(&format!("done: {target} steps")), "{out}");
    // The metrics file holds each logging step once, in increasing order, with no gap.
    let text = std::fs::read_to_string(tmp.path().join("run/metrics.csv")).unwrap();
    let steps: Vec<u64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let want: Vec<u64> = (1..)
        .map(|k| k * 100)
        .take_while(|s| *s <= step + 400)
        .collect();
    assert_eq!(steps, want, "metrics.csv: rows by step");
}

/// A resumed run ends with the same weights as one never interrupted.
#[test]
fn resume_matches_an_uninterrupted_run() {
    let tmp = TempDir::new("resume-eq");
    train_tiny(tmp.path(), "straight", &[]);
    train_tiny(tmp.path(), "split", &["--steps", "300"]);
    ok(
        tmp.path(),
        &[
            "train",
            "--resume",
            "split",
            "--steps",
            "600",
            "--quiet",
            "--threads",
            "1",
        ],
    );
    let a = std::fs::read(
        tmp.path()
            .join("straight/checkpoints/step-000000600/model.safetensors"),
    )
    .unwrap();
    let b = std::fs::read(
        tmp.path()
            .join("split/checkpoints/step-000000600/model.safetensors"),
    )
    .unwrap();
    assert!(a == b, "weights differ after resume");
    let done = ok(tmp.path(), &["train", "--resume", "split", "--quiet"]);
    assert!(done.contains("already trained"), "{done}");
}

#[test]
fn help_explains_every_option() {
    let tmp = TempDir::new("help");
    let top = ok(tmp.path(), &["--help"]);
    for cmd in ["train", "eval", "replay", "rollout", "bench", "urdf"] {
        assert!(top.contains(cmd), "{cmd} missing from --help");
    }
    let train = ok(tmp.path(), &["train", "--help"]);
    for opt in [
        "--env",
        "--config",
        "--seed",
        "--steps",
        "--num-envs",
        "--threads",
        "--out",
        "--variant",
        "--set",
        "--resume",
        "--force",
        "--quiet",
    ] {
        assert!(train.contains(opt), "{opt} missing from train --help");
    }
    assert!(train.contains("default"), "defaults are shown");
}

#[test]
fn value_network_variant_trains_from_the_cli() {
    let tmp = TempDir::new("sacv");
    train_tiny(
        tmp.path(),
        "v",
        &[
            "--variant",
            "sac-v",
            "--steps",
            "300",
            "--rerun",
            "metrics.rrd",
        ],
    );
    // Training metrics streamed to a Rerun recording as well.
    {
        let rerun = rerun_cli();
        let file = tmp.path().join("metrics.rrd");
        rrd_verify(&rerun, &file);
        let text = rrd_print(&rerun, &file);
        for entity in [
            "/charts/episode_return",
            "/losses/critic",
            "/eval/episode_return",
        ] {
            assert!(
                text.contains(entity),
                "{entity} missing from the metrics recording:\n{text}"
            );
        }
    }
    let bytes = std::fs::read(
        tmp.path()
            .join("v/checkpoints/step-000000300/model.safetensors"),
    )
    .unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(
        text.contains("vf.fc1.weight") && text.contains("vf_target.fc1.weight"),
        "value network saved"
    );
    // --variant sac-v selects its preset: fixed temperature, reward scale, its own tau.
    let config = std::fs::read_to_string(tmp.path().join("v/config.toml")).unwrap();
    for line in [
        "variant = \"sac-v\"",
        "autotune = false",
        "alpha = 1.0",
        "tau = 0.01",
        "reward_scale = 5.0",
        "target_entropy = -1.0",
    ] {
        assert!(config.lines().any(|l| l == line), "{line} in:\n{config}");
    }
    // ...and so does --set variant=sac-v; automatic temperature stays one --set away.
    train_tiny(
        tmp.path(),
        "w",
        &[
            "--set",
            "variant=sac-v",
            "--set",
            "autotune=true",
            "--steps",
            "300",
        ],
    );
    let config = std::fs::read_to_string(tmp.path().join("w/config.toml")).unwrap();
    assert!(config.contains("autotune = true") && config.contains("reward_scale = 5.0"));
}

#[test]
fn vectorised_training_from_the_cli() {
    let tmp = TempDir::new("vec");
    let out = train_tiny(
        tmp.path(),
        "v",
        &["--num-envs", "3", "--steps", "300", "--threads", "2"],
    );
    assert!(out.contains("done: 300 steps"), "{out}");
    let config = std::fs::read_to_string(tmp.path().join("v/config.toml")).unwrap();
    assert!(config.contains("num_envs = 3"), "{config}");
    assert!(
        tmp.path()
            .join("v/checkpoints/step-000000300/state.json")
            .is_file()
    );
    // The same run on one thread gives the same weights.
    train_tiny(
        tmp.path(),
        "w",
        &["--num-envs", "3", "--steps", "300", "--threads", "1"],
    );
    let a = std::fs::read(
        tmp.path()
            .join("v/checkpoints/step-000000300/model.safetensors"),
    )
    .unwrap();
    let b = std::fs::read(
        tmp.path()
            .join("w/checkpoints/step-000000300/model.safetensors"),
    )
    .unwrap();
    assert!(a == b, "weights depend on --threads");
}

/// A user's own arm from a spec file: listed by `sacsim envs`, trained with `--env-file`,
/// evaluated with its success rate and replayed with its URDF and task markers.
#[test]
fn an_env_spec_file_trains_evaluates_and_replays() {
    let tmp = TempDir::new("envfile");
    let arm = tmp.path().join("myarm");
    std::fs::create_dir_all(arm.join("urdf")).unwrap();
    std::fs::create_dir_all(arm.join("envs")).unwrap();
    std::fs::copy(
        repo().join("assets/urdf/planar3.urdf"),
        arm.join("urdf/planar3.urdf"),
    )
    .unwrap();
    let spec = std::fs::read_to_string(repo().join("assets/envs/reach-planar3.toml"))
        .unwrap()
        .replace("id = \"reach-planar3\"", "id = \"my-arm\"");
    std::fs::write(arm.join("envs/my-arm.toml"), &spec).unwrap();

    // Listed from the folder, beside every registered env.
    let list = ok(tmp.path(), &["envs", "--dir", "myarm/envs", "--json"]);
    let rows: Vec<serde_json::Value> = list
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let ids: Vec<&str> = rows.iter().map(|r| r["id"].as_str().unwrap()).collect();
    for id in [
        "pendulum",
        "reacher",
        "reach-planar3",
        "reach-arm7",
        "my-arm",
    ] {
        assert!(ids.contains(&id), "{id} not in {ids:?}");
    }
    let mine = rows.iter().find(|r| r["id"] == "my-arm").unwrap();
    assert_eq!(mine["obs_dim"], 18);
    assert_eq!(mine["act_dim"], 3);
    assert_eq!(mine["max_episode_steps"], 50);
    assert!(mine["source"].as_str().unwrap().ends_with("my-arm.toml"));

    // Trained from the spec file; the run folder names the file and works from elsewhere.
    let out = train_tiny(
        tmp.path(),
        "run",
        &["--env-file", "myarm/envs/my-arm.toml", "--steps", "300"],
    );
    assert!(out.contains("done: 300 steps"), "{out}");
    let config = std::fs::read_to_string(tmp.path().join("run/config.toml")).unwrap();
    assert!(
        config.contains("id = \"my-arm\"") && config.contains("my-arm.toml"),
        "{config}"
    );
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let json: serde_json::Value = serde_json::from_str(
        ok(&elsewhere, &["eval", "../run", "--episodes", "5", "--json"]).trim(),
    )
    .unwrap();
    let rate = json["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rate), "{json}");
    assert!(
        json["mean_final_distance"].as_f64().unwrap() > 0.0,
        "{json}"
    );

    // Replay: the URDF's links and visuals, the task's markers, grouped plots.
    ok(
        tmp.path(),
        &["replay", "run", "--episodes", "1", "--out", "arm.rrd"],
    );
    let rerun = rerun_cli();
    let rrd = tmp.path().join("arm.rrd");
    rrd_verify(&rerun, &rrd);
    let text = rrd_print(&rerun, &rrd);
    for entity in [
        "/world/robot/upper",
        "/world/robot/upper/visual_0",
        "/world/robot/hand",
        "/world/robot/tip",
        "/world/robot/joints",
        "/world/task/goal",
        "/world/task/end_effector",
        "/world/task/end_effector_trail",
        "/plots/actions/joint0",
        "/plots/actions/joint2",
        "/plots/reward/reward_dist",
        "/plots/reward/reward_ctrl",
        "/plots/task/distance",
        "/plots/task/success",
    ] {
        assert!(
            text.contains(entity),
            "{entity} missing from rrd print:\n{text}"
        );
    }
    assert!(
        text.contains("Cylinders3D"),
        "the links are drawn as cylinders"
    );
}

/// Every bad spec file gets one error line naming the file and the key.
#[test]
fn bad_env_spec_files_name_the_file_and_the_key() {
    let tmp = TempDir::new("badspec");
    std::fs::copy(
        repo().join("assets/urdf/planar3.urdf"),
        tmp.path().join("planar3.urdf"),
    )
    .unwrap();
    std::fs::write(
        tmp.path().join("slider.urdf"),
        r#"<robot name="s"><link name="a"/><link name="b"><inertial><mass value="1"/>
<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="spin" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
<limit effort="5" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    std::fs::write(
        tmp.path().join("rigid.urdf"),
        r#"<robot name="r"><link name="a"/><link name="b"/><joint name="f" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#,
    )
    .unwrap();
    let base = "id = \"t\"\nurdf = \"planar3.urdf\"\nend_effector = \"tip\"\n";
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "missing-urdf",
            "id = \"t\"\nurdf = \"nope.urdf\"\nend_effector = \"tip\"\n",
            &["urdf", "nope.urdf"],
        ),
        (
            "no-link",
            "id = \"t\"\nurdf = \"planar3.urdf\"\nend_effector = \"claw\"\n",
            &["end_effector", "claw"],
        ),
        (
            "no-joint",
            &format!("{base}joints = [\"joint0\", \"wrist\"]\n"),
            &["joints", "wrist"],
        ),
        (
            "unlimited-position",
            "id = \"t\"\nurdf = \"slider.urdf\"\nend_effector = \"b\"\ncontrol = \"position\"\nstiffness = 10\ndamping = 1\n",
            &["control", "spin", "limits"],
        ),
        (
            "zero-dof",
            "id = \"t\"\nurdf = \"rigid.urdf\"\nend_effector = \"b\"\n",
            &["urdf", "no movable joint"],
        ),
        (
            "unknown-key",
            &format!("{base}gravty = false\n"),
            &["gravty", "unknown key"],
        ),
        (
            "bad-control",
            &format!("{base}control = \"velocity\"\n"),
            &["control", "velocity"],
        ),
        (
            "no-gains",
            &format!("{base}control = \"position\"\n"),
            &["stiffness", "missing"],
        ),
        ("bad-toml", "id = \"t\"\nurdf = \n", &["line 2"]),
        (
            "fixed-joint",
            &format!("{base}joints = [\"tip_joint\"]\n"),
            &["joints", "tip_joint", "fixed"],
        ),
    ];
    for (name, text, needles) in cases {
        let file = format!("{name}.toml");
        std::fs::write(tmp.path().join(&file), text).unwrap();
        let e = fails(tmp.path(), &["train", "--env-file", &file, "--steps", "10"]);
        assert_eq!(e.trim().lines().count(), 1, "{name}: not one line: {e}");
        assert!(e.contains(&file), "{name}: does not name the file: {e}");
        for n in *needles {
            assert!(e.contains(n), "{name}: does not say {n}: {e}");
        }
    }
    assert!(!tmp.path().join("runs").exists());
}

/// A run folder of the first release (flat config.toml with `env = "pendulum"`, checkpoint
/// format 1 without the env table) still evaluates and resumes.
#[test]
fn first_release_run_folders_still_load() {
    let tmp = TempDir::new("oldrun");
    train_tiny(tmp.path(), "run", &["--steps", "300"]);
    let run = tmp.path().join("run");
    // Write the folder back in the first release's layout.
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let flat: String = config
        .lines()
        .filter(|l| !l.starts_with('[') && !l.starts_with("id ="))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(
        run.join("config.toml"),
        format!("env = \"pendulum\"\nreacher_substeps = 6\n{flat}"),
    )
    .unwrap();
    let state_path = run.join("checkpoints/step-000000300/state.json");
    // Edited as text: the generators' 128-bit states do not survive a `serde_json::Value`.
    let text = std::fs::read_to_string(&state_path).unwrap();
    let mut old = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.starts_with("  \"") {
            skipping = ["  \"env\":", "  \"action_low\":", "  \"action_high\":"]
                .iter()
                .any(|k| line.starts_with(k));
        }
        if skipping {
            continue;
        }
        if line.starts_with("  \"format\":") {
            old.push_str("  \"format\": 1,\n");
        } else if line.starts_with("  \"config\": {") {
            old.push_str(
                "  \"config\": {\n    \"env\": \"pendulum\",\n    \"reacher_substeps\": 6,\n",
            );
        } else {
            old.push_str(line);
            old.push('\n');
        }
    }
    assert!(
        !old.contains("action_low") && old.contains("\"format\": 1,"),
        "{old}"
    );
    std::fs::write(&state_path, old).unwrap();
    std::fs::remove_file(run.join("run.json")).unwrap();

    let json: serde_json::Value =
        serde_json::from_str(ok(tmp.path(), &["eval", "run", "--episodes", "3", "--json"]).trim())
            .unwrap();
    assert_eq!(json["checkpoint_step"], 300);
    let out = ok(
        tmp.path(),
        &["train", "--resume", "run", "--steps", "400", "--quiet"],
    );
    assert!(out.contains("done: 400 steps"), "{out}");
    // A format from the future is refused, naming it.
    let text = std::fs::read_to_string(&state_path).unwrap();
    std::fs::write(
        &state_path,
        text.replace("\"format\": 1,", "\"format\": 99,"),
    )
    .unwrap();
    let e = fails(tmp.path(), &["eval", "run", "--checkpoint", "300"]);
    assert!(e.contains("format 99"), "{e}");
}

/// Writes a Reacher run folder back as a sacsim of format `format` wrote it: `config.toml`'s
/// `[env]`, the checkpoint's env table and both format numbers, with the engine and substeps left
/// to the default of the time (edited as text, as the files are).
fn as_unresolved_reacher_run(run: &std::path::Path, step: &str, format: u32) {
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let start = config.find("[env]").unwrap();
    let end = start + config[start..].find("\n\n").unwrap();
    std::fs::write(
        run.join("config.toml"),
        format!(
            "{}[env]\nid = \"reacher\"{}",
            &config[..start],
            &config[end..]
        ),
    )
    .unwrap();
    let state_path = run.join(format!("checkpoints/{step}/state.json"));
    let text = std::fs::read_to_string(&state_path).unwrap();
    let start = text.find("  \"env\": {").unwrap();
    let end = start + text[start..].find("},\n").unwrap() + 3;
    let text = format!(
        "{}  \"env\": {{\n    \"id\": \"reacher\"\n  }},\n{}",
        &text[..start],
        &text[end..]
    );
    assert!(text.contains("\"format\": 4,"), "{text}");
    std::fs::write(
        &state_path,
        text.replace("\"format\": 4,", &format!("\"format\": {format},")),
    )
    .unwrap();
    let marker = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(marker.contains("\"format\": 4"), "{marker}");
    std::fs::write(
        run.join("run.json"),
        marker.replace("\"format\": 4", &format!("\"format\": {format}")),
    )
    .unwrap();
}

/// A Reacher run folder records its engine and substeps (format 4). One of format 3, which
/// named no engine, was trained on the chain engine (the default of its time) and evaluates on
/// it, with the returns of the build that wrote it; one of format 2 was trained on rapier. Read
/// as the other format, the same folder is refused: its record says which physics it trained on.
#[test]
fn reacher_run_folders_of_every_format_keep_their_engine() {
    let tmp = TempDir::new("reacher-formats");
    for (engine, format, other) in [("chain", 3, 2), ("rapier", 2, 3)] {
        let out = format!("run-{engine}");
        train_tiny(
            tmp.path(),
            &out,
            &[
                "--env",
                "reacher",
                "--set",
                &format!("env.engine={engine}"),
                "--steps",
                "300",
                "--set",
                "checkpoint_interval=300",
            ],
        );
        let run = tmp.path().join(&out);
        let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
        assert!(
            config.contains(&format!("engine = \"{engine}\"")) && config.contains("substeps = "),
            "the engine and its substeps are recorded: {config}"
        );
        let eval = |what: &str| -> serde_json::Value {
            serde_json::from_str(
                ok(tmp.path(), &["eval", &out, "--episodes", "3", "--json"]).trim(),
            )
            .unwrap_or_else(|e| panic!("{what}: {e}"))
        };
        let written = eval("as written");
        as_unresolved_reacher_run(&run, "step-000000300", format);
        let old = eval("as an old format");
        assert_eq!(
            old["mean_return"], written["mean_return"],
            "format {format} on {engine}"
        );
        assert_eq!(old["min_return"], written["min_return"]);
        // The same files under the other old format mean the other engine: refused, naming it.
        for file in ["run.json", "checkpoints/step-000000300/state.json"] {
            let path = run.join(file);
            let text = std::fs::read_to_string(&path).unwrap();
            std::fs::write(
                &path,
                text.replace(
                    &format!("\"format\": {format}"),
                    &format!("\"format\": {other}"),
                ),
            )
            .unwrap();
        }
        let e = fails(tmp.path(), &["eval", &out, "--episodes", "3"]);
        assert!(e.contains("engine") && e.contains(engine), "{e}");
    }
}

#[test]
fn bench_learn_prints_and_keeps_each_seeds_final_success_rate() {
    // reach-planar3 has a success criterion and no `reward_dist` term: the per-seed line must
    // still say its success rate, and the kept run must hold it.
    let tmp = TempDir::new("bench-learn");
    let runs = tmp.path().join("runs");
    let runs_arg = runs.to_str().unwrap();
    let args = [
        "bench",
        "learn",
        "--env",
        "reach-planar3",
        "--seeds",
        "0-1",
        "--success-rate",
        "0.5",
        "--final-episodes",
        "4",
        "--threads",
        "1",
        "--set",
        "total_steps=400",
        "--set",
        "learning_starts=200",
        "--set",
        "hidden=16,16",
        "--set",
        "batch_size=32",
        "--set",
        "eval_interval=200",
        "--set",
        "eval_episodes=2",
        "--save-runs",
        runs_arg,
    ];
    let out = ok(tmp.path(), &args);
    for seed in [0u64, 1] {
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("seed {seed}: ")))
            .unwrap_or_else(|| panic!("no line for seed {seed}:\n{out}"));
        let shown: f64 = line
            .split("success ")
            .nth(1)
            .and_then(|s| s.split('%').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("seed {seed}'s line names no success rate: {line}"));
        let record: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(runs.join(format!("seed-{seed}/bench_learn.json"))).unwrap(),
        )
        .unwrap();
        let rate = record["final_success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate), "{record}");
        // 4 episodes: the rate is a multiple of 25%, printed to one decimal.
        assert_eq!(
            format!("{:.1}", 100.0 * rate),
            format!("{shown:.1}"),
            "{line}"
        );
        assert_eq!(record["seed"], seed);
        assert_eq!(record["final_episodes"], 4);
        assert_eq!(record["env_steps"], 400);
        assert_eq!(record["solved"], rate >= 0.5);
        assert!(runs.join(format!("seed-{seed}/config.toml")).is_file());
    }
    // A second run into the same folder is refused, and the kept runs are untouched.
    let before = snapshot(&runs);
    let err = fails(tmp.path(), &args);
    assert!(
        err.contains("--save-runs") && err.contains("exists"),
        "{err}"
    );
    assert_eq!(snapshot(&runs), before);
}

//! `sacsim robot` (alias `urdf`), `sacsim rollout` and `sacsim bench` through the real binary.

mod util;

use util::*;

#[test]
fn urdf_prints_links_joints_and_simulates() {
    let tmp = TempDir::new("urdf");
    let reacher = repo().join("assets/urdf/reacher.urdf");
    let text = ok(tmp.path(), &["urdf", reacher.to_str().unwrap()]);
    for s in [
        "joint0",
        "joint1",
        "continuous",
        "revolute",
        "[-3, 3]",
        "damping 1",
        "dof 2",
        "total mass 0.075398",
    ] {
        assert!(text.contains(s), "{s} missing:\n{text}");
    }
    let json: serde_json::Value = serde_json::from_str(&ok(
        tmp.path(),
        &["urdf", reacher.to_str().unwrap(), "--json"],
    ))
    .unwrap();
    assert_eq!(json["dof"], 2);
    assert_eq!(json["joints"][1]["name"], "joint1");
    assert_eq!(json["joints"][1]["lower"], -3.0);
    assert_eq!(json["joints"][0]["upper"], serde_json::Value::Null);
    assert_eq!(json["joints"][1]["damping"], 1.0);
    assert_eq!(
        json["joints"][0]["axis"],
        serde_json::json!([0.0, 0.0, 1.0])
    );
    assert!(
        json["links"]
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l == "fingertip" || l["name"] == "fingertip")
    );

    // Falling arm: released horizontal, a point mass on a 0.5 m arm reaches the bottom
    // (q = pi/2) after K(sin 45 deg) sqrt(l / g) = 1.8541 * 0.2258 = 0.4186 s and swings up to
    // the other horizontal (q = pi) at twice that, 0.837 s.
    let arm = repo().join("tests/data/falling_arm.urdf");
    let json: serde_json::Value = serde_json::from_str(&ok(
        tmp.path(),
        &[
            "urdf",
            arm.to_str().unwrap(),
            "--simulate",
            "1",
            "--dt",
            "0.001",
            "--json",
        ],
    ))
    .unwrap();
    let traj = json["trajectory"].as_array().unwrap();
    assert_eq!(traj.len(), 11, "every 0.1 s from 0 to 1 s");
    assert_eq!(traj[0]["q"][0], 0.0);
    let q = |i: usize| traj[i]["q"][0].as_f64().unwrap();
    // q(t) = 0.5 (g / l) t^2 at first: 0.0981 at 0.1 s.
    assert!((q(1) - 0.0981).abs() < 0.002, "{}", q(1));
    let half_pi = std::f64::consts::FRAC_PI_2;
    assert!(
        q(4) < half_pi && q(5) > half_pi,
        "bottom between 0.4 and 0.5 s: {traj:?}"
    );
    let peak = (0..11).map(q).fold(0.0, f64::max);
    assert!(
        (peak - std::f64::consts::PI).abs() < 0.05,
        "swings up to pi: {peak}"
    );
    let e = fails(tmp.path(), &["urdf", "nope.urdf"]);
    assert!(e.contains("nope.urdf"), "{e}");
    std::fs::write(
        tmp.path().join("bad.urdf"),
        "<robot name='r'><link name='a'>",
    )
    .unwrap();
    let e = fails(tmp.path(), &["urdf", "bad.urdf"]);
    assert!(e.contains("bad.urdf") && e.contains("malformed"), "{e}");
}

/// `sacsim robot` reads MJCF too (chosen by content), counts `dof` as MuJoCo's nv, prints what
/// the model loses as warnings, and `--q0` starts `--simulate` from a given configuration.
#[test]
fn robot_inspects_an_mjcf_model_and_simulates_from_q0() {
    let tmp = TempDir::new("robot");
    let pendulum = repo().join("crates/sim/tests/data/mjcf_pendulum.xml");
    let p = pendulum.to_str().unwrap();
    let text = ok(tmp.path(), &["robot", p]);
    for s in ["MJCF", "hinge", "dof 1", "arm", "bob"] {
        assert!(text.contains(s), "{s} missing:\n{text}");
    }
    let out = run(
        tmp.path(),
        &[
            "robot",
            p,
            "--json",
            "--simulate",
            "0.5",
            "--dt",
            "0.002",
            "--q0",
            "0.785398",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["format"], "mjcf");
    assert_eq!(json["dof"], 1);
    assert_eq!(
        json["joints"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|j| j["type"] != "fixed")
            .count(),
        1
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("<option timestep>"),
        "warnings go to stderr"
    );
    let traj = json["trajectory"].as_array().unwrap();
    // rapier holds the state in f32.
    assert!((traj[0]["q"][0].as_f64().unwrap() - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
    // Released where the bob hangs straight down (the arm points 45 degrees below horizontal at
    // q = 0), it stays there.
    for p in traj {
        assert!(
            (p["q"][0].as_f64().unwrap() - std::f64::consts::FRAC_PI_4).abs() < 1e-3,
            "{traj:?}"
        );
    }
    // Released at q = 0 it swings.
    let json: serde_json::Value = serde_json::from_str(&ok(
        tmp.path(),
        &["robot", p, "--json", "--simulate", "0.5", "--dt", "0.002"],
    ))
    .unwrap();
    let last = json["trajectory"].as_array().unwrap().last().unwrap()["q"][0]
        .as_f64()
        .unwrap();
    assert!(last.abs() > 0.1, "it swings: {last}");
    let e = fails(tmp.path(), &["robot", p, "--simulate", "1", "--q0", "1,2"]);
    assert!(e.contains("--q0") && e.contains("expected 1"), "{e}");
    let e = fails(tmp.path(), &["urdf", p, "--q0", "1"]);
    assert!(e.contains("--simulate"), "{e}");
}

/// `sacsim rollout --env ENV --cases FILE` on a recorded file of `crates/envs/tests/data`: its
/// cases and the reference's, the same number of each.
fn rollout_cases(
    tmp: &TempDir,
    env: &str,
    file: &str,
) -> (Vec<serde_json::Value>, Vec<serde_json::Value>) {
    let golden = repo().join("crates/envs/tests/data").join(file);
    let out = ok(
        tmp.path(),
        &["rollout", "--env", env, "--cases", golden.to_str().unwrap()],
    );
    let ours: serde_json::Value = serde_json::from_str(&out).unwrap();
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&golden).unwrap()).unwrap();
    let (oc, rc) = (
        ours["cases"].as_array().unwrap().clone(),
        reference["cases"].as_array().unwrap().clone(),
    );
    assert_eq!(oc.len(), rc.len(), "{env}: cases");
    (oc, rc)
}

#[test]
fn rollout_reproduces_the_golden_pendulum_and_tracks_the_reacher() {
    let tmp = TempDir::new("rollout");
    let (oc, rc) = rollout_cases(&tmp, "pendulum", "pendulum_v1.json");
    for (o, r) in oc.iter().zip(rc) {
        for (a, b) in o["rewards"]
            .as_array()
            .unwrap()
            .iter()
            .zip(r["rewards"].as_array().unwrap())
        {
            assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6);
        }
    }
    let (oc, rc) = rollout_cases(&tmp, "reacher", "reacher_v5_mujoco.json");
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let vec3 =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(num).collect() };
    // Every case and every step: the keys are there, the reward is its terms' sum, and the
    // fingertip follows MuJoCo's (the golden test bounds each case tightly; this checks the
    // command prints the same physics).
    for (i, (o, r)) in oc.iter().zip(rc).enumerate() {
        let (os, rs) = (
            o["steps"].as_array().unwrap(),
            r["steps"].as_array().unwrap(),
        );
        assert_eq!(os.len(), 50);
        let (mut tip_error, mut ret, mut ref_ret) = (0.0, 0.0, 0.0);
        for (a, b) in os.iter().zip(rs) {
            for k in [
                "obs",
                "reward",
                "reward_dist",
                "reward_ctrl",
                "qpos",
                "qvel",
                "fingertip",
            ] {
                assert!(a.get(k).is_some(), "case {i}: {k}");
            }
            assert!(
                (num(&a["reward"]) - num(&a["reward_dist"]) - num(&a["reward_ctrl"])).abs() < 1e-12
            );
            assert_eq!(a["obs"].as_array().unwrap().len(), 10);
            let (ta, tb) = (vec3(&a["fingertip"]), vec3(&b["fingertip"]));
            tip_error += ta
                .iter()
                .zip(&tb)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt();
            ret += num(&a["reward"]);
            ref_ret += num(&b["reward"]);
        }
        let mean = tip_error / 50.0;
        assert!(mean < 0.08, "case {i}: mean fingertip error {mean} m");
        assert!(
            (ret - ref_ret).abs() <= 0.05 * ref_ret.abs(),
            "case {i}: return {ret} vs {ref_ret}"
        );
    }
    let e = fails(
        tmp.path(),
        &["rollout", "--env", "reacher", "--cases", "missing.json"],
    );
    assert!(e.contains("missing.json"), "{e}");
    std::fs::write(tmp.path().join("x.json"), "{\"cases\": 3}").unwrap();
    let e = fails(
        tmp.path(),
        &["rollout", "--env", "pendulum", "--cases", "x.json"],
    );
    assert!(e.contains("x.json"), "{e}");
}

#[test]
fn bench_commands_print_json_lines() {
    let tmp = TempDir::new("bench");
    let out = ok(tmp.path(), &["bench", "sac", "--repeats", "1", "--json"]);
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 8);
    for r in &rows {
        for k in [
            "env",
            "threads",
            "batch",
            "hidden",
            "ms_per_update",
            "gflop_per_update",
            "floor_ms",
            "fraction_of_floor",
            "gemm_gflops",
        ] {
            assert!(r.get(k).is_some(), "{k} missing from {r}");
        }
        assert!(r["ms_per_update"].as_f64().unwrap() > 0.0);
        let f = r["fraction_of_floor"].as_f64().unwrap();
        assert!(f > 0.0 && f < 1.5, "{r}");
    }
    // The FLOP count from the shapes: Reacher dimensions, 256x256, batch 256 is 0.56 GFLOP.
    let reacher_256 = rows
        .iter()
        .find(|r| r["env"] == "reacher" && r["hidden"][0] == 256)
        .unwrap();
    let g = reacher_256["gflop_per_update"].as_f64().unwrap();
    assert!((g - 0.5605).abs() < 0.001, "{g}");
    let out = ok(tmp.path(), &["bench", "envs", "--repeats", "1", "--json"]);
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // Every registered env: one single-env row and 4 batch sizes x 2 thread counts.
    let ids: Vec<String> = sacsim_envs::registrations()
        .iter()
        .map(|r| r.id.clone())
        .collect();
    assert_eq!(
        ids,
        [
            "pendulum",
            "reacher",
            "pusher",
            "push-arm7",
            "reach-arm7",
            "reach-planar3"
        ]
    );
    assert_eq!(rows.len(), ids.len() * (1 + 4 * 2));
    for r in &rows {
        for k in ["env", "num_envs", "threads", "steps_per_sec"] {
            assert!(r.get(k).is_some(), "{k} missing from {r}");
        }
    }
    for id in &ids {
        assert_eq!(rows.iter().filter(|r| r["env"] == *id).count(), 9, "{id}");
    }
    // One env by id, with a parameter.
    let out = ok(
        tmp.path(),
        &[
            "bench",
            "envs",
            "--env",
            "reach-arm7",
            "--set",
            "env.substeps=1",
            "--repeats",
            "1",
            "--json",
        ],
    );
    assert_eq!(out.lines().count(), 9, "{out}");
    // The fidelity table's rows: one per case, then the summary of the setting.
    let out = ok(
        tmp.path(),
        &[
            "bench",
            "fidelity",
            "--env",
            "reacher",
            "--substeps",
            "6",
            "--repeats",
            "1",
            "--json",
        ],
    );
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 25);
    let limit_cases = rows[..24]
        .iter()
        .filter(|r| r["limit"].as_bool().unwrap())
        .count();
    let summary = &rows[24];
    assert_eq!(
        summary["clear_cases"].as_u64().unwrap(),
        24 - limit_cases as u64
    );
    assert_eq!(summary["limit_cases"].as_u64().unwrap(), limit_cases as u64);
    let clear = summary["clear_worst_mean_mm"].as_f64().unwrap();
    assert!(clear > 0.0 && clear < 5.0, "{summary}");
    assert!(summary["us_per_env_step"].as_f64().unwrap() > 0.0);
    // The Pusher's: its clear and pushing groups.
    let out = ok(
        tmp.path(),
        &[
            "bench",
            "fidelity",
            "--env",
            "pusher",
            "--substeps",
            "1",
            "--repeats",
            "1",
            "--json",
        ],
    );
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 25);
    assert!(rows.iter().all(|r| r["env"] == "pusher"));
    let pushing = rows[..24]
        .iter()
        .filter(|r| r["pushing"].as_bool().unwrap())
        .count();
    assert_eq!(pushing, 12);
    assert_eq!(rows[24]["pushing_cases"].as_u64(), Some(12));
    let e = fails(tmp.path(), &["bench", "fidelity", "--cases", "nope.json"]);
    assert!(e.contains("nope.json"), "{e}");
}

//! The reach task of env spec files: observation layout, reachable goals, the two control
//! modes, `is_success`, and the shipped arms.

use std::path::Path;
use std::sync::Arc;

use sacsim_envs::*;

fn spec_of(id: &str, params: &EnvParams) -> ReachSpec {
    let path = format!("assets/envs/{id}.toml");
    let text = embedded_asset(&path).unwrap();
    parse_spec(text, Path::new(&path), params, true).unwrap()
}

fn param(pairs: &[(&str, toml::Value)]) -> EnvParams {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

/// Every row of the observation is what the documented order says, on every step of two
/// episodes, and `is_success` is exactly `distance < threshold`.
#[test]
fn observation_layout_and_success_on_every_step() {
    for id in ["reach-arm7", "reach-planar3"] {
        let spec = Arc::new(spec_of(id, &EnvParams::new()));
        let mut env = Reach::new(Arc::clone(&spec)).unwrap();
        let dof = env.arm().dof();
        let od = env.observation_space().dim();
        assert_eq!(od, 2 * dof + dof + 9, "{id}: all joints are revolute");
        let mut obs = env.reset(Some(5)).unwrap();
        let mut successes = 0;
        for t in 0..100 {
            let q = env.arm().simulation().q();
            let qd = env.arm().simulation().qd();
            for j in 0..dof {
                assert_eq!(obs[2 * j], q[j].cos(), "{id} step {t}: cos q{j}");
                assert_eq!(obs[2 * j + 1], q[j].sin(), "{id} step {t}: sin q{j}");
                assert_eq!(obs[2 * dof + j], qd[j], "{id} step {t}: qd{j}");
            }
            let ee = env.arm().end_effector();
            let goal = env.goal();
            let k = 3 * dof;
            assert_eq!(&obs[k..k + 3], &ee, "{id} step {t}: end effector");
            assert_eq!(&obs[k + 3..k + 6], &goal, "{id} step {t}: goal");
            for i in 0..3 {
                assert_eq!(obs[k + 6 + i], goal[i] - ee[i], "{id} step {t}: goal - ee");
            }
            let a: Vec<f64> = (0..env.action_space().dim())
                .map(|j| ((t * 7 + j * 3) as f64 * 0.37).sin())
                .collect();
            let step = env.step(&a).unwrap();
            let d = env.distance();
            assert_eq!(
                step.info.success,
                Some(d < spec.success_threshold),
                "{id} step {t}"
            );
            assert_eq!(step.terms[0], -d);
            successes += step.info.success.unwrap() as usize;
            obs = step.obs;
            if t == 49 {
                obs = env.reset(None).unwrap();
            }
        }
        assert!(successes < 100, "{id}: random actions rarely succeed");
    }
    // And a step that ends on the goal succeeds: the planar arm at rest with its goal moved onto
    // its end effector stays there under a zero action.
    let spec = Arc::new(spec_of("reach-planar3", &EnvParams::new()));
    let mut env = Reach::new(spec).unwrap();
    env.reset(Some(2)).unwrap();
    let mut snap = env.snapshot();
    let dof = env.arm().dof();
    let ee = env.arm().end_effector();
    snap.state[dof..2 * dof].fill(0.0);
    snap.state[2 * dof..].copy_from_slice(&ee);
    env.restore(&snap).unwrap();
    let step = env.step(&[0.0, 0.0, 0.0]).unwrap();
    assert!(env.distance() < 1e-9, "{}", env.distance());
    assert_eq!(step.info.success, Some(true));
}

/// Goals are end-effector positions of random joint configurations: inside the box when the
/// spec has one, never farther from the first joint than the arm reaches.
#[test]
fn goals_are_reachable_and_inside_the_box() {
    let spec = Arc::new(spec_of("reach-arm7", &EnvParams::new()));
    let (lo, hi) = spec.goal_box.unwrap();
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    let shoulder = [0.0, 0.0, 0.36];
    for seed in 0..200 {
        env.reset(Some(seed)).unwrap();
        let g = env.goal();
        for k in 0..3 {
            assert!(
                g[k] >= lo[k] && g[k] <= hi[k],
                "seed {seed}: goal {g:?} outside the box"
            );
        }
        let r = ((g[0] - shoulder[0]).powi(2)
            + (g[1] - shoulder[1]).powi(2)
            + (g[2] - shoulder[2]).powi(2))
        .sqrt();
        assert!(
            r <= 0.42 + 0.40 + 0.126 + 1e-9,
            "seed {seed}: goal {g:?} out of reach"
        );
    }
    // Without a box, planar goals lie in the arm's plane within its reach.
    let spec = Arc::new(spec_of("reach-planar3", &EnvParams::new()));
    let mut env = Reach::new(spec).unwrap();
    for seed in 0..200 {
        env.reset(Some(seed)).unwrap();
        let g = env.goal();
        assert!((g[2] - 0.05).abs() < 1e-9, "in the plane: {g:?}");
        assert!(g[0].hypot(g[1]) <= 0.6 + 1e-9, "within reach: {g:?}");
    }
}

/// Position control: a held action's target is reached (gravity off), at the point of the
/// joint's range the action maps to.
#[test]
fn position_control_tracks_the_target_in_the_joint_range() {
    let spec = Arc::new(spec_of(
        "reach-arm7",
        &param(&[("gravity", toml::Value::Boolean(false))]),
    ));
    let mut env = Reach::new(spec).unwrap();
    env.reset(Some(1)).unwrap();
    let a = [0.3, -0.2, 0.5, -0.6, 0.1, 0.4, -0.9];
    for _ in 0..100 {
        env.step(&a).unwrap();
    }
    let q = env.arm().simulation().q();
    let limits = env.arm().joint_limits();
    for j in 0..7 {
        let target = limits[j][0] + (a[j] + 1.0) / 2.0 * (limits[j][1] - limits[j][0]);
        assert!(
            (q[j] - target).abs() < 2e-3,
            "joint {j}: q {} target {target}",
            q[j]
        );
    }
    // Under gravity it sags by about the gravity torque over the stiffness, not more.
    let spec = Arc::new(spec_of("reach-arm7", &EnvParams::new()));
    let mut env = Reach::new(spec).unwrap();
    env.reset(Some(1)).unwrap();
    for _ in 0..100 {
        env.step(&a).unwrap();
    }
    let q = env.arm().simulation().q();
    for j in 0..7 {
        let target = limits[j][0] + (a[j] + 1.0) / 2.0 * (limits[j][1] - limits[j][0]);
        assert!(
            (q[j] - target).abs() < 0.1,
            "joint {j} under gravity: q {} target {target}",
            q[j]
        );
    }
}

/// `target_min` and `target_max`: position control maps the action onto that box of targets
/// instead of the joint ranges, goals are drawn where those targets put the end effector, and a
/// range outside the limits, upside down, half given, or given for torque control is refused
/// naming the key.
#[test]
fn position_control_maps_the_action_onto_the_target_range() {
    let list = |v: &[f64]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    let lo = [-0.5, 0.2, -0.3, -1.8, -0.4, -0.2, -0.1];
    let hi = [0.5, 1.2, 0.3, -0.6, 0.4, 1.0, 0.1];
    let spec = Arc::new(spec_of(
        "reach-arm7",
        &param(&[
            ("gravity", toml::Value::Boolean(false)),
            ("target_min", list(&lo)),
            ("target_max", list(&hi)),
        ]),
    ));
    assert_eq!(spec.targets.as_ref().unwrap()[3], [lo[3], hi[3]]);
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    env.reset(Some(1)).unwrap();
    let a = [0.3, -0.2, 0.5, -0.6, 1.0, -1.0, -0.9];
    for _ in 0..100 {
        env.step(&a).unwrap();
    }
    let q = env.arm().simulation().q();
    for j in 0..7 {
        let target = lo[j] + (a[j] + 1.0) / 2.0 * (hi[j] - lo[j]);
        assert!(
            (q[j] - target).abs() < 2e-3,
            "joint {j}: q {} target {target}",
            q[j]
        );
    }
    // The physics a run records names the range.
    let physics = &spec.physics();
    assert_eq!(physics.get("target_min"), Some(&list(&lo)));
    assert_eq!(physics.get("target_max"), Some(&list(&hi)));
    // Goals are drawn where the targets can put the end effector: on the planar arm, with every
    // link within [-0.2, 0.8] rad of the x axis, every goal's bearing is in that cone (over the
    // joint ranges most would not be).
    let spec = Arc::new(spec_of(
        "reach-planar3",
        &param(&[
            ("control", toml::Value::String("position".into())),
            ("stiffness", toml::Value::Float(50.0)),
            ("damping", toml::Value::Float(5.0)),
            ("target_min", list(&[-0.2, 0.0, 0.0])),
            ("target_max", list(&[0.2, 0.3, 0.3])),
        ]),
    ));
    let mut planar = Reach::new(spec).unwrap();
    for seed in 0..200 {
        planar.reset(Some(seed)).unwrap();
        let g = planar.goal();
        let bearing = g[1].atan2(g[0]);
        assert!(
            (-0.2 - 1e-9..=0.8 + 1e-9).contains(&bearing),
            "seed {seed}: goal {g:?} at bearing {bearing} outside the targets' cone"
        );
    }
    // Refusals.
    let mut wide = lo;
    wide[1] = -2.5;
    let upside = {
        let mut h = hi;
        h[0] = lo[0];
        h
    };
    type Case<'a> = (Vec<(&'a str, toml::Value)>, &'a str, &'a str);
    let cases: [Case; 5] = [
        (
            vec![("target_min", list(&wide)), ("target_max", list(&hi))],
            "target_min",
            "a2",
        ),
        (
            vec![("target_min", list(&lo)), ("target_max", list(&upside))],
            "target_min",
            "below target_max",
        ),
        (
            vec![
                ("target_min", list(&lo)),
                ("target_max", list(&[0.0, 2.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
            ],
            "target_max",
            "limits",
        ),
        (vec![("target_min", list(&lo))], "target_max", "go together"),
        (
            vec![
                ("control", toml::Value::String("torque".into())),
                ("stiffness", toml::Value::Float(1.0)),
                ("target_min", list(&lo)),
                ("target_max", list(&hi)),
            ],
            "",
            "position",
        ),
    ];
    for (pairs, key, what) in cases {
        let path = "assets/envs/reach-arm7.toml";
        let e = match parse_spec(
            embedded_asset(path).unwrap(),
            Path::new(path),
            &param(&pairs),
            true,
        ) {
            Ok(_) => panic!("{pairs:?}: expected an error about {key} ({what})"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains(key) && e.contains(what),
            "{pairs:?}: expected an error about {key} ({what}): {e}"
        );
    }
}

/// Torque control: the action is the fraction of the joint's effort limit.
#[test]
fn torque_control_scales_the_action_by_the_effort_limit() {
    let dir = std::env::temp_dir().join(format!("sacsim-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // One hinge about z; the link's inertia about the hinge is izz + m r^2 = 0.1 + 1 * 0.25.
    std::fs::write(
        dir.join("one.urdf"),
        r#"<robot name="one" xmlns:sacsim="urn:sacsim"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
<joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="7" velocity="10"/><sacsim:armature value="0.15"/></joint>
<transmission name="t"><joint name="hinge"/><actuator name="m"><mechanicalReduction>50</mechanicalReduction></actuator></transmission>
</robot>"#,
    )
    .unwrap();
    let text = "id = \"one\"\nurdf = \"one.urdf\"\nend_effector = \"arm\"\nee_offset = [1, 0, 0]\ngravity = false\ndt = 0.001\nsubsteps = 1\nstart_noise = 0\n";
    std::fs::write(dir.join("one.toml"), text).unwrap();
    let spec = load_spec_file(&dir.join("one.toml"), &EnvParams::new()).unwrap();
    assert_eq!((spec.obs_dim, spec.act_dim), (2 + 1 + 9, 1));
    let mut env = spec.make().unwrap();
    let obs = env.reset(Some(0)).unwrap();
    assert_eq!(obs[2], 0.0, "at rest");
    let t = env.step(&[0.5]).unwrap();
    // qd after one step = torque / inertia * dt = 0.5 * 7 / (0.35 + 0.15) * 0.001.
    let want = 0.5 * 7.0 / 0.5 * 0.001;
    assert!(
        (t.obs[2] - want).abs() < 1e-3 * want,
        "qd {} want {want}",
        t.obs[2]
    );
    // Clipped at the limit.
    let mut env = spec.make().unwrap();
    env.reset(Some(0)).unwrap();
    let t = env.step(&[3.0]).unwrap();
    assert!(
        (t.obs[2] - 2.0 * want).abs() < 1e-3 * want,
        "clipped: {}",
        t.obs[2]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `engine = "chain"` runs a torque-controlled arm on the chain engine: the same task, close to
/// rapier's trajectory over a few steps from the same state (the engines differ by rapier's
/// first-order error), and an arm under position control is refused, naming the key.
#[test]
fn a_torque_arm_runs_on_the_chain_engine_and_a_servoed_one_is_refused() {
    let chain = Arc::new(spec_of(
        "reach-planar3",
        &param(&[("engine", toml::Value::String("chain".into()))]),
    ));
    assert_eq!(chain.engine, sacsim_sim::Engine::Chain);
    let rapier = Arc::new(spec_of("reach-planar3", &EnvParams::new()));
    assert_eq!(rapier.engine, sacsim_sim::Engine::Rapier);
    let (mut a, mut b) = (Reach::new(chain).unwrap(), Reach::new(rapier).unwrap());
    let dim = a.observation_space().dim();
    let (mut oa, mut ob) = (vec![0.0; dim], vec![0.0; dim]);
    a.reset_into(Some(3), &mut oa).unwrap();
    b.reset_into(Some(3), &mut ob).unwrap();
    // The same reset on both engines (rapier keeps its state in f32).
    for (x, y) in oa.iter().zip(&ob) {
        assert!((x - y).abs() < 1e-6, "{oa:?}\n{ob:?}");
    }
    let start = ob.clone();
    let action = vec![0.3; a.action_space().dim()];
    let mut terms = vec![0.0; a.reward_terms().len()];
    for _ in 0..5 {
        a.step_into(&action, &mut oa, &mut terms).unwrap();
        b.step_into(&action, &mut ob, &mut terms).unwrap();
    }
    let largest = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let (worst, moved) = (largest(&oa, &ob), largest(&ob, &start));
    assert!(
        worst > 0.0 && worst < 0.05 * moved,
        "observations differ by {worst}, against {moved} of motion"
    );
    let text = embedded_asset("assets/envs/reach-arm7.toml").unwrap();
    for (engine, says) in [("chain", "position servos"), ("mujoco", "\"mujoco\"")] {
        let e = parse_spec(
            text,
            Path::new("assets/envs/reach-arm7.toml"),
            &param(&[("engine", toml::Value::String(engine.into()))]),
            true,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("engine") && e.contains(says), "{e}");
    }
}

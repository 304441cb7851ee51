//! The push task of env spec files (`kind = "push"`): the shipped push-arm7 loads with the
//! documented observation and reward terms, its cube rests on the table, resets place the cube
//! and the goal in their regions, the arm's tool stops a cube thrown at it, snapshots restore
//! the object, and bad specs are refused naming the key.

use std::path::Path;
use std::sync::Arc;

use sacsim_envs::*;

fn spec_text() -> &'static str {
    embedded_asset("assets/envs/push-arm7.toml").unwrap()
}

fn spec_with(text: &str) -> Result<ReachSpec, EnvError> {
    parse_spec(
        text,
        Path::new("assets/envs/push-arm7.toml"),
        &EnvParams::new(),
        true,
    )
}

fn push_arm7() -> Arc<ReachSpec> {
    Arc::new(spec_with(spec_text()).unwrap())
}

/// The action that holds the arm at `home` under position control (the target's fraction of
/// each joint's target range).
fn hold(env: &Reach, home: &[f64]) -> Vec<f64> {
    env.arm()
        .commanded_limits()
        .iter()
        .zip(home)
        .map(|(l, h)| 2.0 * (h - l[0]) / (l[1] - l[0]) - 1.0)
        .collect()
}

#[test]
fn push_arm7_has_the_documented_observation_and_reward_terms() {
    let spec = push_arm7();
    let p = spec.push.clone().unwrap();
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    let dof = env.arm().dof();
    assert_eq!(dof, 7);
    assert_eq!(env.observation_space().dim(), 3 * dof + 9 + 10);
    assert_eq!(env.observation_names().len(), env.observation_space().dim());
    assert_eq!(
        env.reward_terms(),
        [
            "reward_reach",
            "reward_push",
            "reward_success",
            "reward_ctrl"
        ]
    );
    let mut obs = env.reset(Some(3)).unwrap();
    for t in 0..40 {
        let o = env.object_state().unwrap();
        let k = 3 * dof;
        assert_eq!(&obs[k..k + 3], &env.arm().end_effector(), "step {t}");
        assert_eq!(&obs[k + 3..k + 6], &env.goal(), "step {t}");
        assert_eq!(&obs[k + 9..k + 12], &o.pose.translation, "step {t}");
        assert_eq!(&obs[k + 12..k + 16], &o.pose.rotation, "step {t}");
        assert_eq!(&obs[k + 16..k + 19], &o.linvel, "step {t}");
        let a: Vec<f64> = (0..7).map(|j| ((t * 5 + j) as f64 * 0.3).sin()).collect();
        let step = env.step(&a).unwrap();
        obs = step.obs.clone();
        let o = env.object_state().unwrap().pose.translation;
        let (reach, push, bonus, success) = p.reward(
            env.arm().end_effector(),
            o,
            env.goal(),
            spec.success_threshold,
        );
        assert_eq!(&step.terms[..3], &[reach, push, bonus], "step {t}");
        assert_eq!(step.info.success, Some(success));
        assert_eq!(step.info.reward, step.terms.iter().sum::<f64>());
    }
}

/// The staged reward: reaching counts from anywhere, pushing only once the end effector is at
/// the pose behind the object, the bonus only on success with the object on the table.
#[test]
fn the_reward_is_staged() {
    let p = push_arm7().push.clone().unwrap();
    let object = [0.6, 0.0, 0.02];
    let goal = [0.75, 0.0, 0.02];
    let behind = p.push_pose(object, goal);
    // Room for the 3 cm tool sphere behind the face, its centre no lower than its radius above
    // the table: a pose the tool can take.
    assert_eq!(p.ee_radius, 0.03);
    assert!((behind[0] - (0.6 - 0.02 - PUSH_POSE_MARGIN - 0.03)).abs() < 1e-12);
    assert_eq!((behind[1], behind[2]), (0.0, 0.03));
    let (reach, push, bonus, success) = p.reward(behind, object, goal, 0.05);
    assert_eq!(reach, 1.0);
    assert!((push - (1.0 - (5.0f64 * 0.15).tanh())).abs() < 1e-12);
    assert_eq!((bonus, success), (0.0, false));
    let far = [0.3, 0.3, 0.3];
    let (reach, push, _, _) = p.reward(far, object, goal, 0.05);
    assert!(reach < 0.9 && push == 0.0, "{reach} {push}");
    let at_goal = [0.74, 0.01, 0.02];
    let (_, _, bonus, success) = p.reward(far, at_goal, goal, 0.05);
    assert_eq!((bonus, success), (p.success_bonus, true));
    // Off the table (fallen below its top) it is no success.
    let fallen = [0.74, 0.01, -0.3];
    assert!(!p.reward(far, fallen, goal, 0.05).3);
}

/// The cube left alone on the table for 10 s (the arm held at home, not touching it) moves under
/// 1 mm and stays upright (and still so after 20 s).
#[test]
fn the_cube_left_alone_on_the_table_stays_put() {
    stays_put_for_10_s(push_arm7());
}

/// push-arm7 with a cylinder (2 cm radius, 2 cm half height) in place of the cube.
fn push_arm7_cylinder() -> Arc<ReachSpec> {
    let from = "object_shape = \"box\"\nobject_half_extents = [0.02, 0.02, 0.02]\n";
    assert!(spec_text().contains(from));
    let text = spec_text().replacen(
        from,
        "object_shape = \"cylinder\"\nobject_radius = 0.02\nobject_half_height = 0.02\n",
        1,
    );
    Arc::new(spec_with(&text).unwrap())
}

/// The object may be a cylinder: it is the one the spec names (its shape in the scene and in
/// the run's physics record), it stands on the table at its half height after every reset,
/// left alone for 10 s it moves under 1 mm and stays upright, and the tool stops it.
#[test]
fn a_cylinder_stands_still_and_is_stopped_by_the_tool() {
    let spec = push_arm7_cylinder();
    let p = spec.push.clone().unwrap();
    assert_eq!(
        p.object_shape,
        sacsim_sim::Shape::Cylinder {
            radius: 0.02,
            half_height: 0.02
        }
    );
    let physics = spec.physics();
    assert_eq!(
        physics.get("object_shape").and_then(|v| v.as_str()),
        Some("cylinder"),
        "{physics:?}"
    );
    assert_eq!(
        physics.get("object_radius").and_then(|v| v.as_float()),
        Some(0.02)
    );
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    for seed in 0..50 {
        env.reset(Some(seed)).unwrap();
        let z = env.object_state().unwrap().pose.translation[2];
        assert!((z - 0.02).abs() < 1e-7, "seed {seed}: on the table at {z}");
    }
    stays_put_for_10_s(Arc::clone(&spec));
    tool_stops_the_object_sent_at_it(spec);
}

fn stays_put_for_10_s(spec: Arc<ReachSpec>) {
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    env.reset(Some(11)).unwrap();
    let start = env.object_state().unwrap();
    let a = hold(&env, &spec.home);
    let steps = (10.0 / (spec.dt * spec.action_repeat as f64)).round() as usize;
    assert_eq!(steps, 250);
    // The bar's 10 s, and 10 s more.
    for seconds in [10, 20] {
        for _ in 0..steps {
            env.step(&a).unwrap();
        }
        let end = env.object_state().unwrap();
        let moved = (0..3)
            .map(|k| (end.pose.translation[k] - start.pose.translation[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            moved < 1e-3,
            "moved {moved} m in {seconds} s: {start:?} -> {end:?}"
        );
        // Upright: its z axis still points up.
        let [x, y, _, _] = end.pose.rotation;
        let up_z = 1.0 - 2.0 * (x * x + y * y);
        assert!(
            up_z > 0.9999,
            "tilted after {seconds} s: {:?}",
            end.pose.rotation
        );
    }
}

#[test]
fn resets_place_the_cube_and_the_goal_in_their_regions() {
    let spec = push_arm7();
    let p = spec.push.clone().unwrap();
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    for seed in 0..200 {
        env.reset(Some(seed)).unwrap();
        let o = env.object_state().unwrap();
        let g = env.goal();
        let [x, y, z] = o.pose.translation;
        assert!(
            (p.start.0[0]..=p.start.1[0]).contains(&x),
            "seed {seed}: {x}"
        );
        assert!(
            (p.start.0[1]..=p.start.1[1]).contains(&y),
            "seed {seed}: {y}"
        );
        // rapier holds the pose in f32.
        assert!((z - 0.02).abs() < 1e-7, "seed {seed}: on the table at {z}");
        assert_eq!(o.linvel, [0.0; 3]);
        assert!((p.goal.0[0]..=p.goal.1[0]).contains(&g[0]));
        assert!((p.goal.0[1]..=p.goal.1[1]).contains(&g[1]));
        let d = ((x - g[0]).powi(2) + (y - g[1]).powi(2)).sqrt();
        assert!(d >= p.goal_min_distance, "seed {seed}: {d}");
    }
    // The same seed, the same episode, whatever the env did before (rapier's contact history
    // is forgotten at every reset).
    let act =
        |t: usize| -> Vec<f64> { (0..7).map(|j| ((t * 3 + j) as f64 * 0.29).sin()).collect() };
    let episode = |env: &mut Reach| {
        let first = env.reset(Some(4)).unwrap();
        let steps: Vec<Transition> = (0..30).map(|t| env.step(&act(t)).unwrap()).collect();
        (first, steps)
    };
    let a = episode(&mut env);
    let b = episode(&mut env);
    let mut other = Reach::new(Arc::clone(&spec)).unwrap();
    other.reset(Some(9)).unwrap();
    for t in 0..20 {
        other.step(&act(t + 5)).unwrap();
    }
    let c = episode(&mut other);
    assert_eq!(a, b);
    assert_eq!(a, c);
}

/// The arm collides: a cube thrown at the held wrist at 1 m/s is stopped by it (rapier reports
/// the arm-cube contact), where it would fly 10 cm on.
#[test]
fn the_tool_stops_a_cube_sent_at_it() {
    tool_stops_the_object_sent_at_it(push_arm7());
}

fn tool_stops_the_object_sent_at_it(spec: Arc<ReachSpec>) {
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    env.reset(Some(0)).unwrap();
    let a = hold(&env, &spec.home);
    for _ in 0..25 {
        env.step(&a).unwrap();
    }
    // The cube at the tool's height, 8 cm out along x, thrown at the arm at 1 m/s (gravity
    // pulls it 2 mm down before it arrives).
    let tool = env.arm().end_effector();
    let mut snap = env.snapshot();
    let n = snap.state.len();
    let o = &mut snap.state[n - 13..];
    o[..3].copy_from_slice(&[tool[0] + 0.08, tool[1], tool[2]]);
    o[3..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
    o[7..10].copy_from_slice(&[-1.0, 0.0, 0.0]);
    o[10..13].copy_from_slice(&[0.0; 3]);
    env.restore(&snap).unwrap();
    let mut touched = false;
    for _ in 0..5 {
        env.step(&a).unwrap();
        touched |= env.arm().simulation().contacts().iter().any(|c| {
            c.bodies.contains(&sacsim_sim::BodyRef::Object(0))
                && c.bodies
                    .iter()
                    .any(|b| matches!(b, sacsim_sim::BodyRef::Link(_)))
        });
    }
    let o = env.object_state().unwrap();
    assert!(touched, "the tool and the cube touched");
    assert!(
        o.pose.translation[0] > tool[0] + 0.03 && o.linvel[0] > -0.5,
        "the object stopped at the tool: {o:?} (tool at {tool:?})"
    );
}

/// A snapshot puts the object (and the arm and goal) back exactly: the observation right after
/// `restore` is the one at the snapshot, bit for bit, and the steps after it are the steps the
/// env took the first time from that state, in the env it came from and in a fresh one. (The
/// snapshot keeps rapier's contact pairs and warm-start impulses: without them the cube resting
/// on the table would answer the next steps differently in the last bits.)
#[test]
fn a_snapshot_restores_the_object() {
    let spec = push_arm7();
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    env.reset(Some(2)).unwrap();
    let act = |t: usize| -> Vec<f64> { (0..7).map(|j| ((t + j) as f64 * 0.41).sin()).collect() };
    let mut obs = Vec::new();
    for t in 0..10 {
        obs = env.step(&act(t)).unwrap().obs;
    }
    let snap = env.snapshot();
    assert!(
        snap.engine.is_some(),
        "a push task's snapshot keeps rapier's history"
    );
    let object = env.object_state().unwrap();
    let first: Vec<_> = (10..40).map(|t| env.step(&act(t)).unwrap()).collect();
    let mut fresh = Reach::new(Arc::clone(&spec)).unwrap();
    fresh.reset(Some(77)).unwrap();
    for e in [&mut env, &mut fresh] {
        e.restore(&snap).unwrap();
        assert_eq!(e.object_state().unwrap(), object);
        let mut again = vec![0.0; obs.len()];
        e.observe_now(&mut again);
        assert_eq!(again, obs);
        let after: Vec<_> = (10..40).map(|t| e.step(&act(t)).unwrap()).collect();
        assert_eq!(
            after, first,
            "the steps after a restore are those taken the first time"
        );
    }
    // Without the history (a snapshot saved before it existed), the state alone: the same
    // observation, the contacts started afresh.
    let mut old = snap.clone();
    old.engine = None;
    fresh.restore(&old).unwrap();
    let mut again = vec![0.0; obs.len()];
    fresh.observe_now(&mut again);
    assert_eq!(again, obs);
    let mut short = snap.clone();
    short.state.truncate(short.state.len() - 1);
    let e = env.restore(&short).unwrap_err().to_string();
    assert!(e.contains("object"), "{e}");
}

#[test]
fn bad_push_specs_are_refused_naming_the_key() {
    let base = spec_text();
    let with = |from: &str, to: &str| {
        assert!(base.contains(from), "{from}");
        base.replacen(from, to, 1)
    };
    let cases = [
        (
            with(
                "object_start_min = [0.52, -0.1]",
                "object_start_min = [0.1, -0.1]",
            ),
            "object_start_min",
            "off the table",
        ),
        (
            with("goal_max = [0.8, 0.15]", "goal_max = [0.8, 0.7]"),
            "goal_max",
            "off the table",
        ),
        (
            with("table_max = [1.0, 0.5]\n", "table_max = [3.0, 0.5]\n").replacen(
                "goal_max = [0.8, 0.15]",
                "goal_max = [2.9, 0.15]",
                1,
            ),
            "goal_max",
            "cannot reach",
        ),
        (
            with("object_mass = 0.1", "object_mass = -1"),
            "object_mass",
            "> 0",
        ),
        (
            with("object_friction = 0.5", "object_friction = -0.5"),
            "object_friction",
            "[0, 100]",
        ),
        (
            with("table_friction = 0.5", "table_friction = -1"),
            "table_friction",
            "[0, 100]",
        ),
        (
            with("object_shape = \"box\"", "object_shape = \"sphere\""),
            "object_shape",
            "box",
        ),
        (
            with("kind = \"push\"", "kind = \"reach\""),
            "object_shape",
            "kind = \"push\" only",
        ),
        (
            // The table raised to the tool: the cube starts where the tool is.
            with("table_height = 0.0", "table_height = 0.1")
                .replacen(
                    "object_start_min = [0.52, -0.1]",
                    "object_start_min = [0.4, -0.05]",
                    1,
                )
                .replacen(
                    "object_start_max = [0.6, 0.1]",
                    "object_start_max = [0.5, 0.05]",
                    1,
                ),
            "object_start",
            "inside the arm",
        ),
    ];
    for (text, key, what) in cases {
        let e = match spec_with(&text) {
            Ok(_) => panic!("expected an error about {key} ({what}), the spec loaded"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains(key) && e.contains(what),
            "expected an error about {key} ({what}): {e}"
        );
    }
}

/// A push task on an MJCF arm, from one spec: `tests/data/planar3_push.xml` (the planar arm in
/// MJCF, its tip a colliding sphere at 5 cm above the floor) sweeps a 6 cm cube standing on a
/// table. Held still, the cube stays put; swung through it, the tip touches it (rapier reports
/// the link-object contact) and carries it the way the tip moves.
#[test]
fn an_mjcf_arm_pushes_the_object() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let text = r#"
id = "push-planar3-mjcf"
kind = "push"
robot = "planar3_push.xml"
end_effector = "tip"
control = "position"
stiffness = [200, 100, 50]
damping = [20, 10, 5]
gravity = true
dt = 0.02
substeps = 2
max_episode_steps = 100
home = [-0.6, 0, 0]
start_noise = 0.0
table_height = 0.0
table_min = [0.2, -0.5]
table_max = [0.9, 0.5]
table_friction = 0.5
object_shape = "box"
object_half_extents = [0.03, 0.03, 0.03]
object_mass = 0.1
object_friction = 0.5
object_start_min = [0.59, -0.01]
object_start_max = [0.61, 0.01]
object_goal_min_distance = 0.1
goal_min = [0.3, 0.3]
goal_max = [0.4, 0.4]
ee_radius = 0.02
"#;
    let spec = Arc::new(
        parse_spec(
            text,
            &dir.join("push-planar3-mjcf.toml"),
            &EnvParams::new(),
            false,
        )
        .unwrap(),
    );
    let mut env = Reach::new(Arc::clone(&spec)).unwrap();
    assert_eq!(env.arm().dof(), 3);
    assert_eq!(env.observation_space().dim(), 3 * 3 + 9 + 10);
    env.reset(Some(5)).unwrap();
    let start = env.object_state().unwrap().pose.translation;
    assert!((start[2] - 0.03).abs() < 1e-7, "on the table: {start:?}");
    // Held at home (the tip at bearing -0.6 rad, 0.6 m out), the cube at bearing 0 stays put.
    let home = hold(&env, &spec.home);
    for _ in 0..50 {
        env.step(&home).unwrap();
    }
    let held = env.object_state().unwrap().pose.translation;
    let moved = (0..3)
        .map(|k| (held[k] - start[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved < 1e-3, "moved {moved} m untouched");
    // Swung slowly (0.25 rad/s, the tip at 15 cm/s) to bearing +0.6 rad: the tip sweeps
    // through the cube and carries it towards +y.
    let mut touched = false;
    for t in 1..=300 {
        let bearing = (-0.6 + 0.005 * t as f64).min(0.6);
        env.step(&hold(&env, &[bearing, 0.0, 0.0])).unwrap();
        touched |= env.arm().simulation().contacts().iter().any(|c| {
            c.bodies.contains(&sacsim_sim::BodyRef::Object(0))
                && c.bodies
                    .iter()
                    .any(|b| matches!(b, sacsim_sim::BodyRef::Link(_)))
        });
    }
    let end = env.object_state().unwrap().pose.translation;
    assert!(touched, "the tip touched the cube");
    assert!(
        end[1] - start[1] > 0.03,
        "the cube was carried towards +y: {start:?} -> {end:?}"
    );
    assert!(
        (end[2] - 0.03).abs() < 5e-3,
        "pushed along the table, not thrown: {end:?}"
    );
}

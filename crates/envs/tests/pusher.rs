//! Pusher-v5's interface exactly (spaces, observation layout, reward terms after the step, the
//! control cost on the raw action with the torque clipped, resets, truncation), and its replay
//! of the 24 recorded MuJoCo cases: everything the task computes from the state matches the
//! reference to rounding, and the dynamics stay within the figures `bench fidelity` reports.

use sacsim_envs::{
    Env, EnvParams, PUSHER_RESET_MIN_DISTANCE, PUSHER_SLIDE_ORIGIN, Pusher, PusherCase,
    PusherContacts, PusherFile, PusherOptions, make, pusher_fidelity, rollout_pusher,
};

fn cases() -> PusherFile {
    serde_json::from_str(sacsim_envs::golden::PUSHER_V5_MUJOCO_CASES).unwrap()
}

#[test]
fn the_registered_env_has_pusher_v5s_spaces_and_episode() {
    for id in ["pusher", "Pusher-v5"] {
        let mut env = make(id, &EnvParams::new()).unwrap();
        assert_eq!(env.observation_space().dim(), 23);
        assert_eq!(env.action_space().dim(), 7);
        assert!(env.action_space().low.iter().all(|&l| l == -2.0));
        assert!(env.action_space().high.iter().all(|&h| h == 2.0));
        assert_eq!(
            env.reward_terms(),
            &["reward_near", "reward_dist", "reward_ctrl"]
        );
        env.reset(Some(3)).unwrap();
        for i in 0..100 {
            let t = env.step(&[0.1; 7]).unwrap();
            assert!(!t.info.terminated);
            assert_eq!(t.info.truncated, i == 99, "step {i}");
        }
    }
    let e = make(
        "pusher",
        &[("engine".to_string(), toml::Value::from("chain"))].into(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("engine"), "{e}");
    // `contacts`: MuJoCo's soft ones by default, rapier's rigid ones on request, and nothing else.
    let spec = sacsim_envs::spec("pusher", &EnvParams::new()).unwrap();
    assert_eq!(spec.physics["contacts"].as_str(), Some("mujoco"));
    let rigid: EnvParams = [("contacts".to_string(), toml::Value::from("rigid"))].into();
    assert_eq!(
        sacsim_envs::spec("pusher", &rigid).unwrap().physics["contacts"].as_str(),
        Some("rigid")
    );
    make("pusher", &rigid).unwrap().reset(Some(0)).unwrap();
    let bad: EnvParams = [("contacts".to_string(), toml::Value::from("soft"))].into();
    let e = make("pusher", &bad).err().unwrap().to_string();
    assert!(
        e.contains("contacts") && e.contains("\"mujoco\", \"rigid\""),
        "{e}"
    );
}

/// Every reset: the arm at zero with speeds in U(-0.005, 0.005), the object's slides in their
/// boxes and farther than 0.17 from the goal, the goal and the slides at rest.
#[test]
fn resets_draw_as_pusher_v5_draws() {
    let mut env = Pusher::new(PusherOptions::default()).unwrap();
    let mut obs = vec![0.0; 23];
    let mut nearest: f64 = 1.0;
    for seed in 0..300 {
        env.reset_into(Some(seed), &mut obs).unwrap();
        let (q, qd) = (env.qpos(), env.qvel());
        assert!(q[..7].iter().all(|&v| v == 0.0), "{q:?}");
        assert!(qd[..7].iter().all(|v| v.abs() <= 0.005), "{qd:?}");
        assert!(qd[..7].iter().any(|&v| v != 0.0));
        assert!(
            (-0.3..=0.0).contains(&q[7]) && (-0.2..=0.2).contains(&q[8]),
            "{q:?}"
        );
        assert_eq!((q[9], q[10]), (0.0, 0.0));
        assert!(qd[7..].iter().all(|&v| v == 0.0));
        let d = q[7].hypot(q[8]);
        assert!(d > PUSHER_RESET_MIN_DISTANCE, "{d}");
        nearest = nearest.min(d);
        // The object's frame sits at the slides' origin plus the slides.
        let o = env.object();
        assert!((o[0] - PUSHER_SLIDE_ORIGIN[0] - q[8]).abs() < 1e-6);
        assert!((o[1] - PUSHER_SLIDE_ORIGIN[1] - q[7]).abs() < 1e-6);
        assert_eq!(&obs[..7], &q[..7]);
        assert_eq!(&obs[7..14], &qd[..7]);
    }
    assert!(
        nearest < 0.2,
        "the redraw threshold is never approached: {nearest}"
    );
}

/// The observation's layout, the reward terms computed after the step, the control cost on the
/// action as given, and the torque clipped to [-2, 2] as `ctrlrange` clips it.
#[test]
fn observations_and_rewards_are_laid_out_as_pusher_v5s() {
    let mut env = Pusher::new(PusherOptions::default()).unwrap();
    let mut obs = vec![0.0; 23];
    let mut terms = vec![0.0; 3];
    env.reset_into(Some(1), &mut obs).unwrap();
    let action = [2.0, -1.5, 0.5, 1.0, -0.25, 0.75, -2.0];
    let info = env.step_into(&action, &mut obs, &mut terms).unwrap();
    let (q, qd) = (env.qpos(), env.qvel());
    assert_eq!(&obs[..7], &q[..7]);
    assert_eq!(&obs[7..14], &qd[..7]);
    assert_eq!(&obs[14..17], &env.tips_arm());
    assert_eq!(&obs[17..20], &env.object());
    assert_eq!(&obs[20..23], &env.goal());
    let norm = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    };
    assert_eq!(terms[0], -0.5 * norm(&obs[17..20], &obs[14..17]));
    assert_eq!(terms[1], -norm(&obs[17..20], &obs[20..23]));
    let ctrl = -0.1 * action.iter().map(|a| a * a).sum::<f64>();
    assert!((terms[2] - ctrl).abs() < 1e-15);
    assert_eq!(info.reward, terms[0] + terms[1] + terms[2]);
    assert_eq!(info.success, None);

    // Doubled beyond the range, the torques are the same; the control cost is not.
    let mut a = Pusher::new(PusherOptions::default()).unwrap();
    let mut b = Pusher::new(PusherOptions::default()).unwrap();
    a.reset_into(Some(2), &mut obs).unwrap();
    b.reset_into(Some(2), &mut obs).unwrap();
    let ta = a.step_unchecked(&[2.0; 7]).unwrap();
    let tb = b.step_unchecked(&[4.0; 7]).unwrap();
    assert_eq!(a.qpos(), b.qpos());
    assert_eq!(ta[..2], tb[..2]);
    assert!((tb[2] - 4.0 * ta[2]).abs() < 1e-12);
}

/// The built-in cases replay with every quantity the task computes from the state matching the
/// reference: the goal never moves, an untouched object stays where it started, the control
/// cost is the reference's on every step; every return stays within 0.1% of MuJoCo's and every
/// mean tip error under 1 mm, the pushing cases' too, and every push moves the object as
/// MuJoCo moved it.
#[test]
fn the_recorded_cases_replay_against_mujoco() {
    let file = cases();
    let mut ratios = Vec::new();
    assert_eq!(file.cases.len(), 24);
    for (i, case) in file.cases.iter().enumerate() {
        let ours = rollout_pusher(case, PusherOptions::default()).unwrap();
        assert_eq!(ours.steps.len(), 100, "case {i}");
        let pushes = case.steps.iter().any(|s| s.contact);
        for (k, (a, b)) in ours.steps.iter().zip(&case.steps).enumerate() {
            // The reference squares and sums its float32 action in float32.
            assert!(
                (a.reward_ctrl - b.reward_ctrl).abs() <= 1e-6 * b.reward_ctrl.abs().max(1e-3),
                "case {i} step {k}: {} {}",
                a.reward_ctrl,
                b.reward_ctrl
            );
            for (x, y) in a.goal.iter().zip(&b.goal) {
                assert!(
                    (x - y).abs() < 1e-6,
                    "case {i} step {k}: goal {:?} {:?}",
                    a.goal,
                    b.goal
                );
            }
            if !pushes && !a.contact {
                for (x, y) in a.object.iter().zip(&b.object) {
                    assert!((x - y).abs() < 1e-6, "case {i} step {k}: object moved");
                }
            }
            assert!(a.obs.iter().all(|v| v.is_finite()));
        }
        let f = pusher_fidelity(case, PusherOptions::default()).unwrap();
        assert_eq!(f.pushes, pushes);
        let e = (f.episode_return - f.reference_return).abs() / f.reference_return.abs();
        eprintln!(
            "case {i}: mean tip error {:.3e} m, return error {e:.2e}, object {:.3e} of {:.3e} m",
            f.mean_tip_error, f.object_error, f.object_moved
        );
        assert!(e < 0.001, "case {i}: return error {e}");
        // On MuJoCo's Euler rapier gives the contact-free cases back (0.07 mm at worst), and
        // with MuJoCo's capsule-cylinder contacts the pushing cases too (0.47 mm at worst).
        assert!(
            f.mean_tip_error < 1e-3,
            "case {i}: mean tip error {} m",
            f.mean_tip_error
        );
        if pushes {
            assert!(
                f.object_moved > 0.02,
                "case {i}: the reference pushed {}",
                f.object_moved
            );
            let ratio =
                f.object_error / f.object_moved.max(sacsim_envs::golden::PUSHER_OBJECT_FLOOR);
            // MuJoCo's soft contacts on MuJoCo's Euler, with MuJoCo's capsule-cylinder
            // contacts, push the object as MuJoCo does: every push ends within 10% of the
            // distance MuJoCo moved it (3.4% at worst, case 21). parry3d's one contact per
            // capsule left case 21 at 34% and case 15 at 30%; on rapier's rigid contacts
            // every push overshoots (8.6 times the distance at worst).
            assert!(
                ratio < 0.1,
                "case {i}: object error {ratio} of the distance moved"
            );
            ratios.push(ratio);
        }
    }
    assert_eq!(ratios.len(), 12);
}

/// The chain engine on MuJoCo's Euler, one step per 0.01 s as the recording's, gives back the
/// contact-free cases: the tip to a nanometre on every step before MuJoCo's wrist touches its
/// table (case 22, at step 97: the chain engine has no table), every case's mean within the
/// 3 mm bar, the return within 0.1% (Pusher-v5's reward reads the positions of 0.01 s before
/// the state; sacsim's the state's). The env's rapier on MuJoCo's Euler does as well
/// ([`the_recorded_cases_replay_against_mujoco`]). At four Euler steps per 0.01 s the same
/// engine leaves the recording, so the figure tells the integrators apart.
#[test]
fn the_chain_engines_euler_gives_back_the_contact_free_cases() {
    let chain = |substeps| PusherOptions {
        substeps,
        engine: sacsim_envs::EngineKind::Chain,
        ..PusherOptions::default()
    };
    let mut clear = 0;
    let mut finer_worst: f64 = 0.0;
    for (i, case) in cases().cases.iter().enumerate() {
        if case.steps.iter().any(|s| s.contact) {
            continue;
        }
        clear += 1;
        let f = pusher_fidelity(case, chain(1)).unwrap();
        let e = (f.episode_return - f.reference_return).abs() / f.reference_return.abs();
        let before_97 = f.tip_errors[..97].iter().copied().fold(0.0, f64::max);
        eprintln!(
            "case {i}: mean {:.3e} m, max {before_97:.3e} m before step 97, return error {e:.2e}",
            f.mean_tip_error
        );
        assert!(
            f.mean_tip_error < 3e-3 && before_97 < 1e-9 && e < 1e-3,
            "case {i}: tip error mean {} m, max before step 97 {before_97} m, return error {e}",
            f.mean_tip_error
        );
        finer_worst = finer_worst.max(pusher_fidelity(case, chain(4)).unwrap().mean_tip_error);
    }
    assert_eq!(clear, 12);
    assert!(
        finer_worst > 0.02,
        "four Euler steps should leave the recording: worst mean tip error {finer_worst} m"
    );
}

/// A snapshot restores the state and the random stream: the next episodes are the same.
#[test]
fn a_snapshot_restores_state_and_resets() {
    let mut env = Pusher::new(PusherOptions::default()).unwrap();
    let mut obs = vec![0.0; 23];
    let mut terms = vec![0.0; 3];
    env.reset_into(Some(7), &mut obs).unwrap();
    for _ in 0..10 {
        env.step_into(&[0.5; 7], &mut obs, &mut terms).unwrap();
    }
    let snap = env.snapshot();
    let run = |env: &mut Pusher| {
        let mut obs = vec![0.0; 23];
        let mut terms = vec![0.0; 3];
        let mut out = Vec::new();
        for _ in 0..5 {
            env.step_into(&[-0.5; 7], &mut obs, &mut terms).unwrap();
            out.extend(obs.iter().map(|v| v.to_bits()));
        }
        env.reset_into(None, &mut obs).unwrap();
        out.extend(obs.iter().map(|v| v.to_bits()));
        out
    };
    let first = run(&mut env);
    let mut other = Pusher::new(PusherOptions::default()).unwrap();
    other.restore(&snap).unwrap();
    assert_eq!(run(&mut other), first);
}

/// The first recorded case that pushes the object, and a Pusher with `contacts` at its initial
/// state.
fn first_pushing_case_with(contacts: PusherContacts) -> (PusherCase, Pusher) {
    let case = cases()
        .cases
        .into_iter()
        .find(|c| c.kind == "scripted")
        .expect("a pushing case");
    let mut env = Pusher::new(PusherOptions {
        contacts,
        ..PusherOptions::default()
    })
    .unwrap();
    env.set_state(&case.initial_qpos, &case.initial_qvel)
        .unwrap();
    (case, env)
}

fn first_pushing_case() -> (PusherCase, Pusher) {
    first_pushing_case_with(PusherContacts::default())
}

/// The first pushing case stepped until the arm first touches the object: the case, the env
/// and how many of its actions it took.
fn first_touch_with(contacts: PusherContacts) -> (PusherCase, Pusher, usize) {
    let (case, mut env) = first_pushing_case_with(contacts);
    let mut k = 0;
    while !env.touching() {
        env.step_unchecked(&case.actions[k]).unwrap();
        k += 1;
        assert!(
            k < case.actions.len(),
            "the scripted case never touched the object"
        );
    }
    (case, env, k)
}

fn first_touch() -> (PusherCase, Pusher, usize) {
    first_touch_with(PusherContacts::default())
}

/// The state's bits after each of `case`'s actions from the `k`-th on.
fn steps_after(case: &PusherCase, k: usize, env: &mut Pusher) -> Vec<u64> {
    let mut out = Vec::new();
    for a in &case.actions[k..] {
        env.step_unchecked(a).unwrap();
        out.extend(env.qpos().iter().chain(&env.qvel()).map(|v| v.to_bits()));
    }
    out
}

/// Mid-push on rapier's rigid contacts, the arm touching the object, a snapshot keeps rapier's
/// contact history: an env restored from it takes the steps the first one took, bit for bit;
/// from the state alone it does not (else this shows nothing).
#[test]
fn a_snapshot_taken_mid_push_continues_bit_for_bit() {
    let (case, mut env, k) = first_touch_with(PusherContacts::Rigid);
    let snap = env.snapshot();
    assert!(snap.engine.is_some());
    let run = |env: &mut Pusher| steps_after(&case, k, env);
    let first = run(&mut env);
    let rigid = PusherOptions {
        contacts: PusherContacts::Rigid,
        ..PusherOptions::default()
    };
    let mut other = Pusher::new(rigid).unwrap();
    other.restore(&snap).unwrap();
    assert_eq!(run(&mut other), first, "restored with the history");
    let mut alone = snap.clone();
    alone.engine = None;
    other.restore(&alone).unwrap();
    assert_ne!(run(&mut other), first, "the state alone");
}

/// MuJoCo's soft contacts are a function of the state at the start of each step: mid-push, a
/// snapshot restores the same steps with or without rapier's history, in a fresh env and in the
/// one it was taken from.
#[test]
fn soft_contacts_continue_from_the_state_alone() {
    let (case, mut env, k) = first_touch();
    let snap = env.snapshot();
    let run = |env: &mut Pusher| steps_after(&case, k, env);
    let first = run(&mut env);
    let mut other = Pusher::new(PusherOptions::default()).unwrap();
    other.restore(&snap).unwrap();
    // The contacts of the restored state: the arm is on the object.
    assert!(other.touching(), "restored mid-push, not touching");
    assert_eq!(run(&mut other), first, "restored with the history");
    let mut alone = snap.clone();
    alone.engine = None;
    let mut fresh = Pusher::new(PusherOptions::default()).unwrap();
    fresh.restore(&alone).unwrap();
    assert_eq!(run(&mut fresh), first, "the state alone, in a fresh env");
    env.restore(&alone).unwrap();
    assert_eq!(
        run(&mut env),
        first,
        "the state alone, in the env it came from"
    );
}

/// A snapshot without the engine's history (one saved before histories, or edited) restores to
/// the same steps whichever env it lands in: one that has just been built and one that sits in
/// the very contact it was taken in (whose own contact history would otherwise carry on).
#[test]
fn a_snapshot_without_history_continues_the_same_in_any_env() {
    let (case, mut env, k) = first_touch();
    let mut alone = env.snapshot();
    alone.engine = None;
    let run = |env: &mut Pusher| steps_after(&case, k, env);
    let mut fresh = Pusher::new(PusherOptions::default()).unwrap();
    fresh.restore(&alone).unwrap();
    let from_fresh = run(&mut fresh);
    env.restore(&alone).unwrap();
    assert!(!env.touching(), "the contacts start afresh");
    assert_eq!(run(&mut env), from_fresh);
}

/// While the arm touches the object its scene shows the contact points, near the object or, where
/// the arm meets the table, on the table; at the start, when the arm touches nothing, none (the
/// object's rest on the table is not drawn).
#[test]
fn the_scene_draws_the_contacts_while_the_arm_touches_the_object() {
    let (case, mut env) = first_pushing_case();
    let contacts = |env: &Pusher| -> Vec<[f64; 3]> {
        let scene = env.scene().unwrap();
        let m = scene
            .markers
            .iter()
            .find(|m| m.name == "contacts")
            .expect("a contacts marker");
        match &m.shape {
            sacsim_envs::MarkerShape::Points(p) => p.clone(),
            other => panic!("{other:?}"),
        }
    };
    assert!(contacts(&env).is_empty());
    let mut touched = 0;
    for a in &case.actions {
        env.step_unchecked(a).unwrap();
        let points = contacts(&env);
        if env.touching() {
            touched += 1;
            let o = env.object();
            for p in &points {
                let d = ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2)).sqrt();
                let on_table = (p[2] - sacsim_envs::PUSHER_TABLE_Z).abs() < 0.005;
                assert!(
                    d < 0.2 || on_table,
                    "contact {p:?} far from the object at {o:?} and off the table"
                );
            }
            assert!(!points.is_empty());
        }
    }
    assert!(touched > 0, "the scripted case never touched the object");
}

/// The Pusher's `touching` is the recording's `contact` flag: an arm shape and the object within
/// MuJoCo's pair margin (4 mm, the sum of both geoms' 2 mm) at the start of the step's last
/// physics step. No clear case ever touches, and on the pushing cases the flags agree on all
/// of the 771 touching steps (2 differed with parry3d's capsule-cylinder contacts, 30 on
/// rapier's own integrator, whose arm was 21 mm from MuJoCo's there; 70 counted within one
/// geom's 2 mm from rapier's narrow phase).
#[test]
fn the_touching_flag_is_the_recordings_contact() {
    let file = cases();
    let (mut recorded, mut agreeing, mut disagreeing) = (0, 0, 0);
    for (i, case) in file.cases.iter().enumerate() {
        let f = pusher_fidelity(case, PusherOptions::default()).unwrap();
        if !f.pushes {
            assert_eq!(f.touches_disagreeing, 0, "clear case {i} touches");
        }
        recorded += case.steps.iter().filter(|s| s.contact).count();
        agreeing += f.touches_agreeing;
        disagreeing += f.touches_disagreeing;
    }
    assert_eq!(recorded, 771);
    eprintln!("{agreeing} agreeing, {disagreeing} disagreeing of {recorded} touching steps");
    assert!(
        agreeing + 1 >= recorded && disagreeing <= 1,
        "{agreeing} agreeing, {disagreeing} disagreeing of {recorded} touching steps"
    );
}

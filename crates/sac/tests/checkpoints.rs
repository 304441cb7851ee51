//! Checkpoints: bad ones are refused with a clear error; divergence stops training and leaves
//! the last good checkpoint intact; truncation bootstraps.

mod common;

use common::*;
use sacsim_envs::{Env, EnvError, TimeLimit};
use sacsim_sac::*;

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sacsim-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn small() -> SacConfig {
    let mut c = point_config();
    c.total_steps = 500;
    c
}

fn saved(name: &str, c: &SacConfig) -> (std::path::PathBuf, std::path::PathBuf) {
    let (dir, ck, _) = saved_trainer(name, c);
    (dir, ck)
}

fn saved_trainer(name: &str, c: &SacConfig) -> (std::path::PathBuf, std::path::PathBuf, Trainer) {
    let dir = tempdir(name);
    let factory = point_factory(1.0);
    let mut t = Trainer::with_factory(c.clone(), 1, &factory).unwrap();
    t.run(u64::MAX, &mut ()).unwrap();
    let ck = t.save_checkpoint(&dir).unwrap();
    (dir, ck, t)
}

fn param_bits(t: &Trainer) -> Vec<Vec<u32>> {
    t.agent()
        .networks()
        .iter()
        .map(|n| n.params.iter().map(|p| p.to_bits()).collect())
        .collect()
}

fn load_err(ck: &std::path::Path) -> String {
    let factory = point_factory(1.0);
    Trainer::load_checkpoint(ck, 1, Some(&factory))
        .unwrap_err()
        .to_string()
}

#[test]
fn checkpoint_files_are_listed_and_loadable() {
    let (dir, ck, trained) = saved_trainer("list", &small());
    let all = list_checkpoints(&dir);
    assert_eq!(all.len(), 1);
    assert_eq!(latest_checkpoint(&dir).unwrap().step, 500);
    for f in [
        "model.safetensors",
        "optimizer.safetensors",
        "replay.safetensors",
        "state.json",
    ] {
        assert!(ck.join(f).is_file(), "{f}");
    }
    // Parameter names follow PyTorch's module naming.
    let bytes = std::fs::read(ck.join("model.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let names = st.names();
    for n in [
        "actor.fc1.weight",
        "actor.fc3.bias",
        "qf1.fc2.weight",
        "qf2_target.fc1.bias",
        "log_alpha",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    assert_eq!(st.tensor("actor.fc1.weight").unwrap().shape(), &[32, 4]);
    // It loads, for resuming and for evaluation, with every weight, the temperature, the
    // counters and the replay buffer as saved.
    let factory = point_factory(1.0);
    let loaded = Trainer::load_checkpoint(&ck, 1, Some(&factory)).unwrap();
    assert_eq!(param_bits(&loaded), param_bits(&trained));
    assert_eq!(
        loaded.agent().alpha().to_bits(),
        trained.agent().alpha().to_bits()
    );
    assert_eq!(loaded.agent().updates(), trained.agent().updates());
    assert_eq!(loaded.env_steps(), 500);
    assert_eq!(loaded.buffer(), trained.buffer());
    assert_eq!(loaded.config(), trained.config());
    let (mut loaded, mut trained) = (loaded, trained);
    assert_eq!(
        loaded.evaluate(3).unwrap().returns,
        trained.evaluate(3).unwrap().returns
    );
}

#[test]
fn truncated_checkpoint_is_refused() {
    let (_, ck) = saved("trunc", &small());
    let p = ck.join("model.safetensors");
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let e = load_err(&ck);
    assert!(
        e.contains("model.safetensors") && e.contains("truncated"),
        "{e}"
    );
}

#[test]
fn corrupted_checkpoint_is_refused() {
    let (_, ck) = saved("corrupt", &small());
    let p = ck.join("optimizer.safetensors");
    let mut bytes = std::fs::read(&p).unwrap();
    let n = bytes.len();
    bytes[n - 10] ^= 0xff;
    std::fs::write(&p, &bytes).unwrap();
    let e = load_err(&ck);
    assert!(
        e.contains("optimizer.safetensors") && e.contains("corrupted"),
        "{e}"
    );
    std::fs::write(ck.join("state.json"), b"{ not json").unwrap();
    let e = load_err(&ck);
    assert!(e.contains("state.json"), "{e}");
    let e = load_err(&ck.join("nope"));
    assert!(e.contains("nope"), "{e}");
}

#[test]
fn mismatched_network_sizes_are_refused() {
    let (_, a) = saved("mismatch-a", &small());
    let mut c = small();
    c.hidden = vec![16, 16];
    let (_, b) = saved("mismatch-b", &c);
    // Put the small network's weight files (and their digests) into the big network's checkpoint.
    let block = |text: &str, file: &str| -> String {
        let start = text.find(&format!("\"{file}\": {{")).unwrap();
        let end = start + text[start..].find('}').unwrap() + 1;
        text[start..end].to_string()
    };
    let mut state_a = std::fs::read_to_string(a.join("state.json")).unwrap();
    let state_b = std::fs::read_to_string(b.join("state.json")).unwrap();
    for f in ["model.safetensors", "optimizer.safetensors"] {
        state_a = state_a.replace(&block(&state_a, f), &block(&state_b, f));
        std::fs::copy(b.join(f), a.join(f)).unwrap();
    }
    std::fs::write(a.join("state.json"), state_a).unwrap();
    let b = a;
    let e = load_err(&b);
    assert!(
        e.contains("expected F32 [32,") || e.contains("expected F32"),
        "{e}"
    );
    assert!(e.contains("another environment or network size"), "{e}");
}

#[test]
fn checkpoint_of_another_environment_is_refused() {
    let (_, ck) = saved("wrong-env", &small());
    // The same checkpoint loaded against an environment with other dimensions.
    let other = || -> Result<Box<dyn Env>, EnvError> {
        Ok(Box::new(TimeLimit::new(sacsim_envs::Pendulum::new(), 200)))
    };
    let e = Trainer::load_checkpoint(&ck, 1, Some(&other))
        .unwrap_err()
        .to_string();
    assert!(e.contains("4-d observations") && e.contains("has 3"), "{e}");
}

/// A reward so large that the critics overflow: training stops with an error naming the step
/// and the quantity, and the checkpoint saved before stays loadable.
#[test]
fn divergence_stops_training_and_keeps_the_last_checkpoint() {
    let dir = tempdir("diverge");
    let mut c = small();
    c.total_steps = 2_000;
    c.learning_starts = 200;
    let factory = point_factory(3e37);
    let mut t = Trainer::with_factory(c, 1, &factory).unwrap();
    t.run(100, &mut ()).unwrap();
    let ck = t.save_checkpoint(&dir).unwrap();
    let e = t.run(u64::MAX, &mut ()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SacError::Diverged { .. }), "{msg}");
    assert!(
        msg.contains("diverged at update") && msg.contains("env step"),
        "{msg}"
    );
    // The divergence guard refuses to save the broken state...
    assert!(t.save_checkpoint(&dir).is_err());
    assert_eq!(latest_checkpoint(&dir).unwrap().path, ck);
    // ...and the last good checkpoint loads.
    let again = Trainer::load_checkpoint(&ck, 1, Some(&factory)).unwrap();
    assert_eq!(again.env_steps(), 100);
}

/// A time-limit truncation is stored with `terminated = 0` and the true final observation as
/// `next_obs`, so its target keeps the discounted next value. Every stored row of two episodes
/// is read: within an episode `next_obs` is the next row's `obs`; at the truncation it is the
/// episode's final observation, one action step from the last one, not the reset observation
/// that starts the next row.
#[test]
fn truncated_transition_is_stored_for_bootstrapping() {
    let mut c = small();
    c.num_envs = 1;
    c.total_steps = 2 * POINT_EPISODE as u64;
    c.learning_starts = 1_000;
    let factory = point_factory(1.0);
    let mut t = Trainer::with_factory(c, 1, &factory).unwrap();
    t.run(u64::MAX, &mut ()).unwrap();
    let b = t.buffer();
    assert_eq!(b.len(), 2 * POINT_EPISODE);
    let mut truncations = 0;
    for i in 0..b.len() {
        let tr = b.transition(i);
        assert!(!tr.terminated, "row {i}: the point env never terminates");
        // The position moves by at most 0.1 per axis per step, and the goal stays.
        for k in 0..2 {
            assert!((tr.obs[k] - tr.next_obs[k]).abs() <= 0.1001, "row {i}");
            assert!(
                ((tr.obs[k] + tr.obs[k + 2]) - (tr.next_obs[k] + tr.next_obs[k + 2])).abs() < 1e-5,
                "row {i}: same goal"
            );
        }
        let last_of_episode = (i + 1) % POINT_EPISODE == 0;
        if i + 1 < b.len() {
            let next_row = b.transition(i + 1);
            if last_of_episode {
                truncations += 1;
                assert_ne!(
                    tr.next_obs, next_row.obs,
                    "row {i}: next_obs is the final observation, not the reset one"
                );
            } else {
                assert_eq!(tr.next_obs, next_row.obs, "row {i}");
            }
        }
    }
    assert_eq!(truncations, 1);
    // The target of a truncated row includes gamma * (soft value of next_obs).
    let last = b.transition(POINT_EPISODE - 1);
    let (mut v, mut y) = ([0.0f32], [0.0f32]);
    losses::soft_value(&[2.0], &[3.0], &[0.5], 0.1, &mut v);
    let terminated = [if last.terminated { 1.0 } else { 0.0 }];
    losses::bellman_target(&[-1.0], &terminated, &v, 1.0, 0.99, &mut y);
    assert!((y[0] - (-1.0 + 0.99 * (2.0 - 0.05))).abs() < 1e-6);
}

#[test]
fn non_finite_transitions_are_rejected() {
    let mut b = ReplayBuffer::new(4, 2, 1);
    assert!(
        b.add(&[0.0, f64::NAN], &[0.0], 0.0, &[0.0, 0.0], false)
            .is_err()
    );
    assert!(
        b.add(&[0.0, 0.0], &[f32::INFINITY], 0.0, &[0.0, 0.0], false)
            .is_err()
    );
    let e = b
        .add(&[0.0, 0.0], &[0.0], f64::NAN, &[0.0, 0.0], false)
        .unwrap_err();
    assert!(e.to_string().contains("reward"));
    assert!(b.is_empty());
    b.add(&[0.0, 0.0], &[0.5], 1.0, &[1.0, 1.0], true).unwrap();
    assert_eq!(b.len(), 1);
}

#[test]
fn bad_config_values_name_the_key() {
    let mut c = small();
    c.critic_lr = -1.0;
    assert!(c.validate().unwrap_err().to_string().contains("critic_lr"));
    let mut c = small();
    c.batch_size = c.buffer_size + 1;
    assert!(c.validate().unwrap_err().to_string().contains("batch_size"));
    let mut c = small();
    c.num_envs = 0;
    assert!(c.validate().unwrap_err().to_string().contains("num_envs"));
    let mut c = small();
    assert!(
        c.set("no_such_key", "1")
            .unwrap_err()
            .to_string()
            .contains("no_such_key")
    );
    assert!(
        c.set("gamma", "abc")
            .unwrap_err()
            .to_string()
            .contains("gamma")
    );
    c.set("hidden", "64,64").unwrap();
    assert_eq!(c.hidden, vec![64, 64]);
    c.set("variant", "sac-v").unwrap();
    assert_eq!(c.variant, Variant::SacV);
    // Every value round-trips through the TOML the run folder keeps.
    let mut back = SacConfig::preset_of("reacher", Variant::Sac).unwrap();
    back.merge_toml(&c.to_toml(), "config.toml").unwrap();
    assert_eq!(back, c);
}

/// A checkpoint and a run folder record the Reacher's engine and substeps resolved (format 4),
/// so a changed default never changes their physics. Older formats left them to the default of
/// their time, which loading fills in: the chain engine at 2 RK4 steps for format 3, rapier at 6
/// solver substeps for format 2 and for a first-release folder (no marker).
#[test]
fn reacher_runs_keep_the_engine_they_were_trained_on() {
    let dir = tempdir("old-reacher");
    let mut sac = SacConfig::preset_of("reacher", Variant::Sac).unwrap();
    sac.hidden = vec![8, 8];
    sac.batch_size = 8;
    sac.learning_starts = 20;
    sac.total_steps = 40;
    sac.eval_interval = 0;
    let run = RunConfig {
        env: sacsim_envs::EnvConfig::id("reacher"),
        sac,
    };
    let mut t = Trainer::new(run.clone(), 1).unwrap();
    t.run(u64::MAX, &mut ()).unwrap();
    let ck = t.save_checkpoint(&dir).unwrap();
    let physics = |env: &sacsim_envs::EnvConfig| {
        (
            env.params
                .get("engine")
                .map(|v| v.as_str().unwrap().to_string()),
            env.params.get("substeps").and_then(|v| v.as_integer()),
        )
    };
    let of = |t: &Trainer| physics(t.env_config().unwrap());
    let rapier = (Some("rapier".to_string()), Some(6));
    let chain = (Some("chain".to_string()), Some(2));
    let now = Trainer::load_checkpoint(&ck, 1, None).unwrap();
    assert_eq!(
        of(&now),
        rapier,
        "a current checkpoint records the default resolved"
    );
    let state = ck.join("state.json");
    let text = std::fs::read_to_string(&state).unwrap();
    assert!(text.contains("\"format\": 4,"), "{}", &text[..200]);
    // The same checkpoint as older formats wrote it: the env table without the resolved keys.
    let resolved = "\"env\": {\n    \"engine\": \"rapier\",\n    \"id\": \"reacher\",\n    \"substeps\": 6\n  }";
    assert!(text.contains(resolved), "{text}");
    let unresolved = text.replace(resolved, "\"env\": {\n    \"id\": \"reacher\"\n  }");
    for (format, expected) in [(3, &chain), (2, &rapier)] {
        std::fs::write(
            &state,
            unresolved.replace("\"format\": 4,", &format!("\"format\": {format},")),
        )
        .unwrap();
        let old = Trainer::load_checkpoint(&ck, 1, None).unwrap();
        assert_eq!(&of(&old), expected, "checkpoint format {format}");
        assert!(old.env_config().unwrap().spec().is_ok());
    }

    // The run folder's config, written as an older sacsim wrote it (no engine, no substeps).
    run_folder::write_atomic(&dir.join(run_folder::CONFIG), run.to_toml().as_bytes()).unwrap();
    let read = |dir: &std::path::Path| physics(&run_folder::read_config(dir).unwrap().env);
    assert_eq!(read(&dir), rapier, "no marker: the first release");
    run_folder::write_marker(&dir).unwrap();
    let marker = dir.join(run_folder::MARKER);
    let text = std::fs::read_to_string(&marker).unwrap();
    assert!(text.contains("\"format\": 4"), "{text}");
    for (format, expected) in [(3, &chain), (2, &rapier)] {
        std::fs::write(
            &marker,
            text.replace("\"format\": 4", &format!("\"format\": {format}")),
        )
        .unwrap();
        assert_eq!(&read(&dir), expected, "run folder format {format}");
    }
    // A format-3 folder that names its engine keeps it, at that engine's substeps of then.
    let mut named = run.clone();
    named
        .env
        .params
        .insert("engine".into(), toml::Value::String("rapier".into()));
    run_folder::write_atomic(&dir.join(run_folder::CONFIG), named.to_toml().as_bytes()).unwrap();
    std::fs::write(&marker, text.replace("\"format\": 4", "\"format\": 3")).unwrap();
    assert_eq!(read(&dir), rapier);
    // A pendulum run is never touched.
    let mut env = sacsim_envs::EnvConfig::id("pendulum");
    env.complete_old_run(2);
    assert!(env.params.is_empty());
}

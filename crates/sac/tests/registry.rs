//! A native environment defined here, in the test, becomes a registered env with one
//! `register` call: it is made by id with parameters, trains from a run config, and its
//! checkpoints and policy load again by id alone.

use std::sync::Arc;

use sacsim_envs::{
    BoxSpace, Env, EnvConfig, EnvError, EnvSnapshot, EnvSpec, ParamReader, Registration, SimRng,
    StepInfo, TimeLimit, register, rng_from_seed, uniform, validate_action,
};
use sacsim_sac::{Policy, RunConfig, SacConfig, Trainer, Variant};

/// Drive `x` to 0: `x <- x + gain * a`, reward `-|x|`, success when `|x| < 0.1`.
struct Drift {
    x: f64,
    gain: f64,
    rng: SimRng,
    obs: BoxSpace,
    act: BoxSpace,
}

impl Env for Drift {
    fn observation_space(&self) -> &BoxSpace {
        &self.obs
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act
    }
    fn reward_terms(&self) -> &'static [&'static str] {
        &["reward_dist"]
    }
    fn reset_into(
        &mut self,
        seed: Option<u64>,
        obs: &mut [f64],
    ) -> Result<(), sacsim_envs::EnvError> {
        if let Some(s) = seed {
            self.rng = rng_from_seed(s);
        }
        self.x = uniform(&mut self.rng, -1.0, 1.0);
        obs[0] = self.x;
        Ok(())
    }
    fn step_into(
        &mut self,
        action: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.act, action)?;
        self.x = (self.x + self.gain * action[0].clamp(-1.0, 1.0)).clamp(-2.0, 2.0);
        obs[0] = self.x;
        terms[0] = -self.x.abs();
        Ok(StepInfo {
            reward: terms[0],
            terminated: false,
            truncated: false,
            success: Some(self.x.abs() < 0.1),
        })
    }
    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![self.x],
            rng: self.rng.clone(),
            elapsed: 0,
            engine: None,
        }
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
        self.x = s.state[0];
        self.rng = s.rng.clone();
        Ok(())
    }
}

/// The one registry line a native env needs.
fn registration() -> Registration {
    Registration::new("drift", |params| {
        let mut p = ParamReader::new("drift", params);
        let gain = p.f64("gain", 0.2)?;
        let bound = p.finish()?;
        let mut preset = toml::Table::new();
        preset.insert(
            "hidden".into(),
            toml::Value::try_from(vec![16, 16]).unwrap(),
        );
        preset.insert("learning_starts".into(), toml::Value::Integer(100));
        Ok(EnvSpec {
            id: "drift".into(),
            aliases: vec![],
            summary: "drive x to 0".into(),
            source: "crates/sac/tests/registry.rs".into(),
            obs_dim: 1,
            act_dim: 1,
            max_episode_steps: 20,
            reward_threshold: None,
            success_threshold: Some(0.1),
            physics: bound.clone(),
            params: bound,
            sources: Vec::new(),
            preset,
            sac_v_reward_scale: 5.0,
            constructor: Arc::new(move || {
                Ok(Box::new(TimeLimit::new(
                    Drift {
                        x: 0.0,
                        gain,
                        rng: rng_from_seed(0),
                        obs: BoxSpace::uniform(1, -2.0, 2.0),
                        act: BoxSpace::uniform(1, -1.0, 1.0),
                    },
                    20,
                )))
            }),
        })
    })
}

#[test]
fn a_native_env_defined_here_registers_trains_and_loads_by_id() {
    register(registration()).unwrap();
    // Taken ids are refused.
    let e = register(registration()).unwrap_err().to_string();
    assert!(
        e.contains("drift") && e.contains("already registered"),
        "{e}"
    );
    let e = register(Registration::new("Pendulum-v1", |_| unreachable!()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("already registered"), "{e}");

    // Made by id, with parameters; an unknown parameter names itself and the accepted ones.
    let mut params = sacsim_envs::EnvParams::new();
    params.insert("gain".into(), toml::Value::Float(0.5));
    let mut env = sacsim_envs::make("drift", &params).unwrap();
    env.reset(Some(3)).unwrap();
    let t = env.step(&[1.0]).unwrap();
    assert!(t.info.success.is_some());
    params.insert("speed".into(), toml::Value::Float(1.0));
    let e = match sacsim_envs::make("drift", &params) {
        Ok(_) => panic!("an unknown parameter is refused"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("speed") && e.contains("gain"), "{e}");

    // Its preset comes from its spec; it trains from a run config naming it.
    let mut sac = SacConfig::preset_of("drift", Variant::Sac).unwrap();
    assert_eq!(sac.hidden, vec![16, 16]);
    assert_eq!(sac.learning_starts, 100);
    sac.total_steps = 2_000;
    sac.batch_size = 64;
    sac.eval_interval = 1_000;
    sac.eval_episodes = 10;
    sac.actor_lr = 1e-3;
    sac.critic_lr = 1e-3;
    sac.alpha_lr = 1e-3;
    let run = RunConfig {
        env: EnvConfig::id("drift"),
        sac,
    };
    let text = run.to_toml();
    assert!(
        text.contains("[env]") && text.contains("id = \"drift\""),
        "{text}"
    );
    assert_eq!(RunConfig::from_toml(&text, "config.toml").unwrap(), run);
    let mut trainer = Trainer::new(run, 1).unwrap();
    struct Quiet;
    impl sacsim_sac::Callback for Quiet {}
    trainer.run(u64::MAX, &mut Quiet).unwrap();
    let eval = trainer.evaluate(20).unwrap();
    let rate = eval.success_rate().unwrap();
    assert!(rate >= 0.9, "drift is easy: success {rate}");

    // Its checkpoint loads by id alone (no factory), and so does its policy.
    let dir = std::env::temp_dir().join(format!("sacsim-registry-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ck = trainer.save_checkpoint(&dir).unwrap();
    let back = Trainer::load_checkpoint(&ck, 2, None).unwrap();
    assert_eq!(back.env_config().unwrap().id, "drift");
    let mut policy = Policy::load(&dir, None).unwrap();
    assert_eq!((policy.obs_dim(), policy.act_dim()), (1, 1));
    let obs = [0.7, -0.7, 0.0];
    let mut from_policy = [0.0; 3];
    policy.act(&obs, 3, &mut from_policy);
    let mut norm = [0.0f32; 3];
    trainer.agent_mut().act(&obs, 3, true, &mut norm);
    let mut from_agent = [0.0; 3];
    sacsim_sac::scale_actions(&norm, &[-1.0], &[1.0], &mut from_agent);
    assert_eq!(
        from_policy, from_agent,
        "the loaded policy acts as the trainer's"
    );
    assert!(
        from_policy[0] < 0.0 && from_policy[1] > 0.0,
        "it pushes x toward 0"
    );
    let names: Vec<String> = policy.tensors().into_iter().map(|t| t.0).collect();
    assert!(names.contains(&"actor.fc1.weight".to_string()), "{names:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

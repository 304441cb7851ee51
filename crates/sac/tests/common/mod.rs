//! A toy environment for the trainer's tests: move a point to a target in the plane.

use sacsim_envs::{
    BoxSpace, Env, EnvError, EnvSnapshot, SimRng, StepInfo, TimeLimit, rng_from_seed, uniform,
    validate_action,
};

/// Point at `pos` in `[-1, 1]^2`, target at `goal`; the action moves it by `0.1 * action`.
/// Reward `-|pos - goal|` (times `reward_scale`). Observation `[pos, goal - pos]`.
pub struct PointEnv {
    pos: [f64; 2],
    goal: [f64; 2],
    rng: SimRng,
    reward_scale: f64,
    obs_space: BoxSpace,
    act_space: BoxSpace,
}

impl PointEnv {
    pub fn new(reward_scale: f64) -> Self {
        PointEnv {
            pos: [0.0; 2],
            goal: [0.0; 2],
            rng: rng_from_seed(0),
            reward_scale,
            obs_space: BoxSpace::uniform(4, -2.0, 2.0),
            act_space: BoxSpace::uniform(2, -1.0, 1.0),
        }
    }

    fn observe(&self, obs: &mut [f64]) {
        obs.copy_from_slice(&[
            self.pos[0],
            self.pos[1],
            self.goal[0] - self.pos[0],
            self.goal[1] - self.pos[1],
        ]);
    }
}

impl Env for PointEnv {
    fn observation_space(&self) -> &BoxSpace {
        &self.obs_space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.act_space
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
        for k in 0..2 {
            self.pos[k] = uniform(&mut self.rng, -1.0, 1.0);
            self.goal[k] = uniform(&mut self.rng, -1.0, 1.0);
        }
        self.observe(obs);
        Ok(())
    }
    fn step_into(
        &mut self,
        a: &[f64],
        obs: &mut [f64],
        terms: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.act_space, a)?;
        for (p, a) in self.pos.iter_mut().zip(a) {
            *p = (*p + 0.1 * a.clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        }
        let d =
            ((self.pos[0] - self.goal[0]).powi(2) + (self.pos[1] - self.goal[1]).powi(2)).sqrt();
        terms[0] = -d * self.reward_scale;
        self.observe(obs);
        Ok(StepInfo {
            reward: terms[0],
            terminated: false,
            truncated: false,
            success: None,
        })
    }
    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![self.pos[0], self.pos[1], self.goal[0], self.goal[1]],
            rng: self.rng.clone(),
            elapsed: 0,
            engine: None,
        }
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
        self.pos = [s.state[0], s.state[1]];
        self.goal = [s.state[2], s.state[3]];
        self.rng = s.rng.clone();
        Ok(())
    }
}

pub const POINT_EPISODE: usize = 20;

pub fn point_factory(reward_scale: f64) -> impl Fn() -> Result<Box<dyn Env>, EnvError> {
    move || Ok(Box::new(TimeLimit::new(PointEnv::new(reward_scale), POINT_EPISODE)) as Box<dyn Env>)
}

/// A small, fast config for the point env.
pub fn point_config() -> sacsim_sac::SacConfig {
    let mut c = sacsim_sac::SacConfig::preset_of("pendulum", sacsim_sac::Variant::Sac).unwrap();
    c.hidden = vec![32, 32];
    c.batch_size = 64;
    c.total_steps = 3_000;
    c.learning_starts = 300;
    c.buffer_size = 10_000;
    c.actor_lr = 1e-3;
    c.critic_lr = 1e-3;
    c.alpha_lr = 1e-3;
    c.eval_interval = 1_000;
    c.eval_episodes = 10;
    c.log_interval = 500;
    c.num_envs = 2;
    c
}

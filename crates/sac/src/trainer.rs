//! The training loop: vectorised stepping, replay, updates, evaluation and metrics rows.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

use sacsim_envs::{Env, EnvConfig, VecEnv, WorkerPool, derive_seed};

use crate::{
    Agent, Batch, ReplayBuffer, RunConfig, SacConfig, SacError, TargetEntropy, UpdateStats,
};

/// Builds one environment copy (time limit included).
pub type EnvFactory = dyn Fn() -> Result<Box<dyn Env>, sacsim_envs::EnvError>;

/// One row of training metrics, reported every `log_interval` environment steps.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct LogRow {
    /// Environment steps so far.
    pub step: u64,
    /// Gradient updates so far.
    pub updates: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Seconds since this process started training.
    pub wall_time: f64,
    /// Mean return of the episodes finished since the last row (NaN if none).
    pub episode_return: f64,
    /// Mean length of those episodes (NaN if none).
    pub episode_length: f64,
    /// Mean return of the latest evaluation (NaN before the first).
    pub eval_return: f64,
    /// Mean critic loss over the updates since the last row.
    pub critic_loss: f64,
    /// Mean actor loss.
    pub actor_loss: f64,
    /// Mean temperature loss.
    pub alpha_loss: f64,
    /// Mean value-network loss (value variant).
    pub value_loss: f64,
    /// Temperature at the end of the interval.
    pub alpha: f64,
    /// Mean policy entropy estimate.
    pub entropy: f64,
    /// Mean Q value on the minibatches.
    pub q_mean: f64,
    /// Environment steps per second over the interval.
    pub env_steps_per_sec: f64,
    /// Gradient updates per second over the interval.
    pub updates_per_sec: f64,
}

/// The outcome of a deterministic evaluation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvalResult {
    /// Environment steps when it ran.
    pub step: u64,
    /// Return of each episode.
    pub returns: Vec<f64>,
    /// Length of each episode.
    pub lengths: Vec<usize>,
    /// Names of the reward terms.
    pub term_names: Vec<String>,
    /// Per episode, the sum of each reward term.
    pub term_sums: Vec<Vec<f64>>,
    /// Per episode, each reward term of its last step (e.g. `-reward_dist` is the final distance).
    pub final_terms: Vec<Vec<f64>>,
    /// Per episode, `is_success` of its final state (`None` for tasks without one).
    pub successes: Option<Vec<bool>>,
}

impl EvalResult {
    /// Fraction of episodes whose final state met the task's goal, if the task has a success
    /// criterion.
    pub fn success_rate(&self) -> Option<f64> {
        self.successes
            .as_ref()
            .map(|s| s.iter().filter(|x| **x).count() as f64 / s.len().max(1) as f64)
    }

    /// Mean over episodes of a reward term at the last step.
    pub fn final_term_mean(&self, name: &str) -> Option<f64> {
        let k = self.term_names.iter().position(|n| n == name)?;
        Some(
            self.final_terms.iter().map(|t| t[k]).sum::<f64>()
                / self.final_terms.len().max(1) as f64,
        )
    }

    /// Mean return.
    pub fn mean(&self) -> f64 {
        self.returns.iter().sum::<f64>() / self.returns.len().max(1) as f64
    }

    /// Population standard deviation of the returns.
    pub fn std(&self) -> f64 {
        let m = self.mean();
        (self.returns.iter().map(|r| (r - m).powi(2)).sum::<f64>()
            / self.returns.len().max(1) as f64)
            .sqrt()
    }

    /// Mean over episodes of the sum of the named reward term.
    pub fn term_mean(&self, name: &str) -> Option<f64> {
        let k = self.term_names.iter().position(|n| n == name)?;
        Some(self.term_sums.iter().map(|t| t[k]).sum::<f64>() / self.term_sums.len().max(1) as f64)
    }
}

/// What the trainer reports. Every method has a default that ignores the report.
pub trait Callback {
    /// The environment-space actions of one vectorised step (`num_envs x act_dim`), taken at
    /// environment step `step`.
    fn on_actions(&mut self, _step: u64, _actions: &[f64]) {}
    /// An episode finished.
    fn on_episode(&mut self, _step: u64, _episode_return: f64, _length: usize) {}
    /// A metrics row; `Break` stops training after this step.
    fn on_log(&mut self, _row: &LogRow) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// An evaluation finished; `Break` stops training after this step.
    fn on_eval(&mut self, _result: &EvalResult) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// Asked after every vectorised step: `true` stops training there (e.g. on Ctrl-C).
    fn should_stop(&mut self) -> bool {
        false
    }
}

impl Callback for () {}

/// Sums since the last metrics row. Saved in checkpoints (all but `since`), so a resumed run
/// writes the same rows as an uninterrupted one.
#[derive(Debug, Default, Clone, serde::Serialize, serde::Deserialize)]
pub(crate) struct Accumulator {
    updates: u64,
    /// Sums of critic loss, value loss and Q mean.
    stats: [f64; 3],
    actor_updates: u64,
    actor: [f64; 3],
    episodes: u64,
    returns: f64,
    lengths: f64,
    env_steps: u64,
    #[serde(skip)]
    since: Option<Instant>,
}

impl Accumulator {
    fn add(&mut self, s: &UpdateStats) {
        self.updates += 1;
        for (a, v) in self
            .stats
            .iter_mut()
            .zip([s.critic_loss, s.value_loss, s.q_mean])
        {
            *a += v as f64;
        }
        if s.actor_updated {
            self.actor_updates += 1;
            for (a, v) in self
                .actor
                .iter_mut()
                .zip([s.actor_loss, s.alpha_loss, s.entropy])
            {
                *a += v as f64;
            }
        }
    }
}

/// Where and how training diverged, kept so the trainer keeps refusing to go on or save.
#[derive(Debug, Clone)]
pub(crate) struct Diverged {
    step: u64,
    update: u64,
    quantity: String,
}

impl Diverged {
    fn from_error(e: &SacError) -> Option<Self> {
        match e {
            SacError::Diverged {
                step,
                update,
                quantity,
            } => Some(Diverged {
                step: *step,
                update: *update,
                quantity: quantity.clone(),
            }),
            _ => None,
        }
    }

    pub(crate) fn error(&self) -> SacError {
        SacError::Diverged {
            step: self.step,
            update: self.update,
            quantity: self.quantity.clone(),
        }
    }
}

/// Maps policy actions in `[-1, 1]` (rows of `low.len()` values) to the bounds `[low, high]`.
pub fn scale_actions(normalized: &[f32], low: &[f64], high: &[f64], out: &mut [f64]) {
    let ad = low.len();
    for (k, (e, a)) in out.iter_mut().zip(normalized).enumerate() {
        let j = k % ad;
        *e = low[j] + (*a as f64 + 1.0) * 0.5 * (high[j] - low[j]);
    }
}

/// Whether a counter moving from `before` to `after` crossed a multiple of `interval`.
fn crossed(before: u64, after: u64, interval: u64) -> bool {
    interval > 0 && before / interval != after / interval
}

/// The training loop: a [`VecEnv`] of `num_envs` copies, the replay buffer, the [`Agent`], and
/// separate copies for evaluation.
///
/// [`Trainer::run`] advances to a step count and reports through a [`Callback`]; the caller
/// decides when to save checkpoints ([`Trainer::save_checkpoint`]).
pub struct Trainer {
    pub(crate) config: SacConfig,
    /// The registry's env config, when the trainer was built from one (else a factory's env).
    pub(crate) env: Option<EnvConfig>,
    /// The fingerprint of the env it trains on ([`sacsim_envs::EnvRecord`]; `None` for a
    /// factory's env).
    pub(crate) env_fingerprint: Option<String>,
    pub(crate) agent: Agent,
    pub(crate) buffer: ReplayBuffer,
    pub(crate) venv: VecEnv,
    eval_venv: VecEnv,
    batch: Batch,
    pub(crate) env_steps: u64,
    pub(crate) episodes: u64,
    pub(crate) last_eval: Option<f64>,
    /// Set when training diverged: the state is no longer worth saving.
    pub(crate) diverged: Option<Diverged>,
    pub(crate) acc: Accumulator,
    started: Instant,
    obs_prev: Vec<f64>,
    action_norm: Vec<f32>,
    action_env: Vec<f64>,
    pub(crate) low: Vec<f64>,
    pub(crate) high: Vec<f64>,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("env", &self.env)
            .field("env_steps", &self.env_steps)
            .field("agent", &self.agent)
            .finish()
    }
}

impl Trainer {
    /// A trainer on the run config's environment (from the registry or an env spec file),
    /// using `threads` threads.
    pub fn new(config: RunConfig, threads: usize) -> Result<Self, SacError> {
        let spec = config.env.spec()?;
        let fingerprint = sacsim_envs::EnvRecord::of(&spec).fingerprint();
        // Saved resolved: a later change of a default cannot change this run's physics.
        let env = config.env.resolved(&spec);
        let mut t = Self::with_factory(config.sac, threads, &move || spec.make())?;
        t.env = Some(env);
        t.env_fingerprint = Some(fingerprint);
        Ok(t)
    }

    /// A trainer on environments from `factory` (e.g. a custom or toy environment).
    ///
    /// `target_entropy = auto` is resolved here to `-dim(A)` of the environment, so
    /// [`Trainer::config`] (what a run folder keeps) holds the number used.
    pub fn with_factory(
        mut config: SacConfig,
        threads: usize,
        factory: &EnvFactory,
    ) -> Result<Self, SacError> {
        config.validate()?;
        if !(1..=sacsim_envs::MAX_THREADS).contains(&threads) {
            return Err(SacError::Config {
                key: "threads".into(),
                message: format!(
                    "is {threads}: expected from 1 to {}",
                    sacsim_envs::MAX_THREADS
                ),
            });
        }
        let pool = Arc::new(WorkerPool::new(threads));
        let envs = (0..config.num_envs)
            .map(|_| factory())
            .collect::<Result<Vec<_>, _>>()?;
        let eval_envs = (0..config.eval_episodes.max(1))
            .map(|_| factory())
            .collect::<Result<Vec<_>, _>>()?;
        let mut venv = VecEnv::with_pool(envs, Arc::clone(&pool))?;
        let eval_venv = VecEnv::with_pool(eval_envs, Arc::clone(&pool))?;
        let (od, ad) = (venv.obs_dim(), venv.act_dim());
        config.target_entropy = TargetEntropy::Value(config.target_entropy.resolve(ad));
        let space = venv.env(0).action_space().clone();
        venv.reset(derive_seed(config.seed, 0))?;
        let buffer = ReplayBuffer::try_new(config.buffer_size, od, ad)?;
        let agent = Agent::new(&config, od, ad, pool);
        let n = config.num_envs;
        Ok(Trainer {
            env: None,
            env_fingerprint: None,
            buffer,
            batch: Batch::new(config.batch_size, od, ad),
            agent,
            venv,
            eval_venv,
            env_steps: 0,
            episodes: 0,
            last_eval: None,
            diverged: None,
            acc: Accumulator::default(),
            started: Instant::now(),
            obs_prev: vec![0.0; n * od],
            action_norm: vec![0.0; n * ad],
            action_env: vec![0.0; n * ad],
            low: space.low,
            high: space.high,
            config,
        })
    }

    /// The fingerprint of the env it trains on ([`sacsim_envs::EnvRecord::fingerprint`]).
    pub fn env_fingerprint(&self) -> Option<&str> {
        self.env_fingerprint.as_deref()
    }

    /// The config.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The environment's config, if the trainer was built from one ([`Trainer::new`]).
    pub fn env_config(&self) -> Option<&EnvConfig> {
        self.env.as_ref()
    }

    /// The whole run config, if the trainer was built from one.
    pub fn run_config(&self) -> Option<RunConfig> {
        self.env.clone().map(|env| RunConfig {
            env,
            sac: self.config.clone(),
        })
    }

    /// Sets the step budget (e.g. to extend a resumed run).
    pub fn set_total_steps(&mut self, steps: u64) {
        self.config.total_steps = steps;
    }

    /// The learner.
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    /// The learner, mutably (to act with it).
    pub fn agent_mut(&mut self) -> &mut Agent {
        &mut self.agent
    }

    /// The replay buffer.
    pub fn buffer(&self) -> &ReplayBuffer {
        &self.buffer
    }

    /// Environment steps taken.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Whether the step budget is used up.
    pub fn finished(&self) -> bool {
        self.env_steps >= self.config.total_steps
    }

    /// The environment's action bounds `(low, high)`.
    pub fn action_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }

    /// One vectorised step, its transitions stored, and the updates it pays for.
    fn step(&mut self, cb: &mut dyn Callback) -> Result<(), SacError> {
        let n = self.venv.num_envs();
        let (od, ad) = (self.venv.obs_dim(), self.venv.act_dim());
        if self.env_steps < self.config.learning_starts {
            self.agent.random_actions(&mut self.action_norm);
        } else {
            self.agent
                .act(self.venv.obs(), n, false, &mut self.action_norm);
            if self.action_norm.iter().any(|a| !a.is_finite()) {
                return Err(self.diverged_error("policy action"));
            }
        }
        scale_actions(
            &self.action_norm,
            &self.low,
            &self.high,
            &mut self.action_env,
        );
        cb.on_actions(self.env_steps, &self.action_env);
        self.obs_prev.copy_from_slice(self.venv.obs());
        self.venv.step(&self.action_env)?;
        for i in 0..n {
            self.buffer.add(
                &self.obs_prev[i * od..(i + 1) * od],
                &self.action_norm[i * ad..(i + 1) * ad],
                self.venv.rewards()[i],
                self.venv.next_obs(i),
                self.venv.terminated()[i],
            )?;
            if let Some((ret, len)) = self.venv.ended_episode(i) {
                self.episodes += 1;
                self.acc.episodes += 1;
                self.acc.returns += ret;
                self.acc.lengths += len as f64;
                cb.on_episode(self.env_steps + i as u64 + 1, ret, len);
            }
        }
        self.env_steps += n as u64;
        self.acc.env_steps += n as u64;
        // Zero before learning starts.
        let due = self.updates_due();
        while self.agent.updates() < due {
            self.buffer
                .sample_into(&mut self.batch, &mut self.agent.rng);
            let stats = self.agent.update(&self.batch);
            self.check_finite(&stats)?;
            self.acc.add(&stats);
        }
        Ok(())
    }

    /// Gradient updates the schedule owes after `env_steps` steps: `floor(k * updates_per_step)`,
    /// where `k` counts the transitions of the vectorised steps that ended at or past
    /// `learning_starts`. A pure function of the step count (no running float), so a resumed
    /// run updates exactly when an uninterrupted one does, and a ratio of 0.1 updates once
    /// every 10 steps with no drift.
    pub fn updates_due(&self) -> u64 {
        let n = self.config.num_envs as u64;
        let first = self.config.learning_starts.div_ceil(n).max(1);
        let steps = self.env_steps / n;
        if steps < first {
            return 0;
        }
        let counted = (steps - first + 1) * n;
        (counted as f64 * self.config.updates_per_step).floor() as u64
    }

    fn diverged_error(&self, quantity: &str) -> SacError {
        SacError::Diverged {
            step: self.env_steps,
            update: self.agent.updates(),
            quantity: quantity.to_string(),
        }
    }

    /// Every statistic of the update, and every parameter its optimizer steps wrote.
    fn check_finite(&self, s: &UpdateStats) -> Result<(), SacError> {
        if let Some(net) = s.non_finite {
            return Err(self.diverged_error(&format!("a parameter of {net}")));
        }
        let named = [
            ("critic loss", s.critic_loss),
            ("actor loss", s.actor_loss),
            ("temperature loss", s.alpha_loss),
            ("value loss", s.value_loss),
            ("alpha", s.alpha),
            ("Q value", s.q_mean),
        ];
        if let Some((name, _)) = named.iter().find(|(_, v)| !v.is_finite()) {
            return Err(self.diverged_error(name));
        }
        Ok(())
    }

    /// Checks every network parameter; the error names the first non-finite network.
    pub fn check_parameters(&self) -> Result<(), SacError> {
        match self.agent.first_non_finite_network() {
            Some(name) => Err(self.diverged_error(&format!("a parameter of {name}"))),
            None => Ok(()),
        }
    }

    fn log_row(&mut self) -> LogRow {
        let a = std::mem::take(&mut self.acc);
        let now = Instant::now();
        let secs = a
            .since
            .map_or(now - self.started, |t| now - t)
            .as_secs_f64()
            .max(1e-9);
        let per = |x: f64, n: u64| if n > 0 { x / n as f64 } else { f64::NAN };
        self.acc.since = Some(now);
        LogRow {
            step: self.env_steps,
            updates: self.agent.updates(),
            episodes: self.episodes,
            wall_time: (now - self.started).as_secs_f64(),
            episode_return: per(a.returns, a.episodes),
            episode_length: per(a.lengths, a.episodes),
            eval_return: self.last_eval.unwrap_or(f64::NAN),
            critic_loss: per(a.stats[0], a.updates),
            value_loss: per(a.stats[1], a.updates),
            q_mean: per(a.stats[2], a.updates),
            alpha: self.agent.alpha() as f64,
            actor_loss: per(a.actor[0], a.actor_updates),
            alpha_loss: per(a.actor[1], a.actor_updates),
            entropy: per(a.actor[2], a.actor_updates),
            env_steps_per_sec: a.env_steps as f64 / secs,
            updates_per_sec: a.updates as f64 / secs,
        }
    }

    /// Trains until `until` environment steps (capped at the budget) or until the callback
    /// breaks. Returns `true` if it stopped early at the callback's request.
    pub fn run(&mut self, until: u64, cb: &mut dyn Callback) -> Result<bool, SacError> {
        let until = until.min(self.config.total_steps);
        if self.acc.since.is_none() {
            self.acc.since = Some(Instant::now());
        }
        if let Some(d) = &self.diverged {
            return Err(d.error());
        }
        while self.env_steps < until {
            let before = self.env_steps;
            if let Err(e) = self.step(cb) {
                self.diverged = Diverged::from_error(&e);
                return Err(e);
            }
            let mut stop = false;
            if crossed(before, self.env_steps, self.config.eval_interval) {
                let result = match self.evaluate(self.config.eval_episodes) {
                    Ok(r) => r,
                    Err(e) => {
                        self.diverged = Diverged::from_error(&e);
                        return Err(e);
                    }
                };
                self.last_eval = Some(result.mean());
                stop |= cb.on_eval(&result).is_break();
            }
            if crossed(before, self.env_steps, self.config.log_interval) {
                if let Err(e) = self.check_parameters() {
                    self.diverged = Diverged::from_error(&e);
                    return Err(e);
                }
                let row = self.log_row();
                stop |= cb.on_log(&row).is_break();
            }
            if stop || cb.should_stop() {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Runs `episodes` episodes (at most the number of evaluation copies) with the
    /// deterministic policy on the evaluation copies, from the same start states every time.
    /// A policy that yields a non-finite action is a [`SacError::Diverged`] at this step.
    pub fn evaluate(&mut self, episodes: usize) -> Result<EvalResult, SacError> {
        let updates = self.agent.updates();
        evaluate_policy(
            &mut self.agent,
            &mut self.eval_venv,
            episodes,
            derive_seed(self.config.seed, 2 << 32),
            self.env_steps,
            &self.low,
            &self.high,
        )
        .map_err(|e| match e {
            SacError::Diverged { step, quantity, .. } => SacError::Diverged {
                step,
                update: updates,
                quantity,
            },
            other => other,
        })
    }
}

/// Deterministic evaluation of `agent` on the first `episodes` copies of `venv`, reset with
/// `seed`; each copy's first episode counts. A non-finite action is a [`SacError::Diverged`]
/// naming `step` and the agent's update count.
pub fn evaluate_policy(
    agent: &mut Agent,
    venv: &mut VecEnv,
    episodes: usize,
    seed: u64,
    step: u64,
    low: &[f64],
    high: &[f64],
) -> Result<EvalResult, SacError> {
    let updates = agent.updates();
    evaluate_with(
        &mut |obs, rows, out| agent.act(obs, rows, true, out),
        venv,
        episodes,
        seed,
        step,
        updates,
        low,
        high,
    )
}

/// A deterministic actor: `act(obs, rows, actions)` writes `rows` actions in `[-1, 1]`.
pub type Actor<'a> = dyn FnMut(&[f64], usize, &mut [f32]) + 'a;

/// [`evaluate_policy`] with any deterministic actor: `act(obs, rows, actions)` writes actions in
/// `[-1, 1]` (e.g. a loaded [`crate::Policy`]). `updates` names the policy in a divergence error.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_with(
    act: &mut Actor,
    venv: &mut VecEnv,
    episodes: usize,
    seed: u64,
    step: u64,
    updates: u64,
    low: &[f64],
    high: &[f64],
) -> Result<EvalResult, SacError> {
    let n = venv.num_envs();
    let ad = venv.act_dim();
    let term_names: Vec<String> = venv
        .env(0)
        .reward_terms()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let nt = term_names.len();
    venv.reset(seed)?;
    let mut done = vec![false; n];
    let mut returns = vec![0.0; n];
    let mut lengths = vec![0usize; n];
    let mut terms = vec![vec![0.0; nt]; n];
    let mut final_terms = vec![vec![0.0; nt]; n];
    let mut successes: Vec<Option<bool>> = vec![None; n];
    let mut action = vec![0.0f32; n * ad];
    let mut env_action = vec![0.0f64; n * ad];
    while done.iter().take(episodes).any(|d| !d) {
        act(venv.obs(), n, &mut action);
        if action.iter().any(|a| !a.is_finite()) {
            return Err(SacError::Diverged {
                step,
                update: updates,
                quantity: "policy action (evaluation)".into(),
            });
        }
        scale_actions(&action, low, high, &mut env_action);
        venv.step(&env_action)?;
        for i in 0..n {
            if done[i] {
                continue;
            }
            returns[i] += venv.rewards()[i];
            lengths[i] += 1;
            for (t, v) in terms[i]
                .iter_mut()
                .zip(&venv.reward_terms()[i * nt..(i + 1) * nt])
            {
                *t += v;
            }
            if venv.terminated()[i] || venv.truncated()[i] {
                done[i] = true;
                final_terms[i].copy_from_slice(&venv.reward_terms()[i * nt..(i + 1) * nt]);
                successes[i] = venv.success()[i];
            }
        }
    }
    let k = episodes.min(n);
    Ok(EvalResult {
        step,
        returns: returns[..k].to_vec(),
        lengths: lengths[..k].to_vec(),
        term_names,
        term_sums: terms[..k].to_vec(),
        final_terms: final_terms[..k].to_vec(),
        successes: successes[..k]
            .iter()
            .copied()
            .collect::<Option<Vec<bool>>>(),
    })
}

/// Builds `num_envs` copies of an env config's environment (for evaluation outside a trainer).
pub fn make_config_envs(env: &EnvConfig, num_envs: usize) -> Result<Vec<Box<dyn Env>>, SacError> {
    Ok(env.spec()?.make_many(num_envs)?)
}

//! The vectorised env: copies stepped in parallel with auto-reset and true final observations.

use crate::rng::derive_seed;
use crate::{Env, EnvError, EnvSnapshot, WorkerPool, validate_action};

/// The state of a [`VecEnv`]: every copy's snapshot, the current observations, and the
/// running returns and lengths of the episodes in progress.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VecEnvSnapshot {
    /// Per copy.
    pub envs: Vec<EnvSnapshot>,
    /// `num_envs x obs_dim`.
    pub obs: Vec<f64>,
    /// Return so far of each copy's episode.
    pub returns: Vec<f64>,
    /// Length so far of each copy's episode.
    pub lengths: Vec<u64>,
}

/// Raw views of the batched buffers, split by copy index across worker threads.
struct Lanes {
    envs: *mut Box<dyn Env>,
    actions: *const f64,
    obs: *mut f64,
    final_obs: *mut f64,
    terms: *mut f64,
    rewards: *mut f64,
    terminated: *mut bool,
    truncated: *mut bool,
    success: *mut Option<bool>,
    returns: *mut f64,
    lengths: *mut usize,
    ended: *mut Option<(f64, usize)>,
    errors: *mut Option<EnvError>,
    failed: *const std::sync::atomic::AtomicBool,
}

// SAFETY: every task touches only the lanes of its own disjoint range of copies.
unsafe impl Sync for Lanes {}

/// A batch whose step takes less than this on one thread (ns) is never handed to the pool: no
/// hand-off is that cheap.
const PARALLEL_MIN_NS: f64 = 2_000.0;
/// One step in this many runs on the calling thread alone and is timed, and (for a batch worth
/// trying) one in this many, halfway between, runs on the pool and is timed: the two estimates
/// decide how the other steps run, so the choice follows this machine's hand-off cost and the
/// env's step cost as they are, not a fixed threshold.
const PROBE_EVERY: u64 = 32;
/// Each estimate is a slowly rising minimum of its samples: a new sample lower than the estimate
/// replaces it, and otherwise the estimate rises by this factor towards it. A step can only be
/// slowed by the host (preempted, its core stolen), never sped up, so the minimum is the cost;
/// the rise lets a cost that truly grows be followed.
const RISE: f64 = 1.03;
/// `num_envs` copies of an environment stepped together, in parallel on a [`WorkerPool`], with
/// contiguous batched buffers and same-step auto-reset.
///
/// When a copy's episode ends (terminated or truncated), the step resets it at once: its row of
/// [`VecEnv::obs`] holds the new episode's first observation, and [`VecEnv::final_obs`] hands back
/// the true final observation of the episode that ended, which the learner bootstraps from on
/// truncation. Copy `i` is seeded with `derive_seed(seed, i)`; results are bit-identical for every
/// number of threads, because each copy's computation depends on its index only.
pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    pool: std::sync::Arc<WorkerPool>,
    obs_dim: usize,
    act_dim: usize,
    num_terms: usize,
    obs: Vec<f64>,
    final_obs: Vec<f64>,
    terms: Vec<f64>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    success: Vec<Option<bool>>,
    returns: Vec<f64>,
    lengths: Vec<usize>,
    ended: Vec<Option<(f64, usize)>>,
    /// Per copy: the error its last step or auto-reset returned (the physics refusing a state).
    errors: Vec<Option<EnvError>>,
    /// Set by a copy that stored an error, so a step without one never scans `errors`.
    failed: std::sync::atomic::AtomicBool,
    /// Running estimates of a whole step on the calling thread alone and on the pool (ns; 0
    /// until measured), from timed steps: the pool steps the batch only while it is the faster.
    /// Which thread steps a copy never changes its result.
    serial_ns: f64,
    parallel_ns: f64,
    /// Steps since construction, for the probe schedule.
    steps: u64,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.envs.len())
            .field("threads", &self.pool.threads())
            .finish()
    }
}

impl VecEnv {
    /// Batches `envs` (all with the same spaces) and steps them on `threads` threads.
    pub fn new(envs: Vec<Box<dyn Env>>, threads: usize) -> Result<Self, EnvError> {
        if threads > crate::MAX_THREADS {
            return Err(EnvError::BadSpec {
                source_name: "the vectorised env".into(),
                key: "threads".into(),
                message: format!("is {threads}: expected at most {}", crate::MAX_THREADS),
            });
        }
        let pool = WorkerPool::new(threads.clamp(1, envs.len().max(1)));
        Self::with_pool(envs, std::sync::Arc::new(pool))
    }

    /// Batches `envs` and steps them on a shared pool (e.g. the trainer's).
    pub fn with_pool(
        envs: Vec<Box<dyn Env>>,
        pool: std::sync::Arc<WorkerPool>,
    ) -> Result<Self, EnvError> {
        let first = envs
            .first()
            .ok_or_else(|| EnvError::BadOption("num_envs is 0: expected at least 1".into()))?;
        let obs_dim = first.observation_space().dim();
        let act_dim = first.action_space().dim();
        let num_terms = first.reward_terms().len();
        if envs.iter().any(|e| {
            e.observation_space() != first.observation_space()
                || e.action_space() != first.action_space()
        }) {
            return Err(EnvError::BadOption(
                "vectorised copies have different spaces".into(),
            ));
        }
        let n = envs.len();
        Ok(VecEnv {
            pool,
            obs: vec![0.0; n * obs_dim],
            final_obs: vec![0.0; n * obs_dim],
            terms: vec![0.0; n * num_terms],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            success: vec![None; n],
            returns: vec![0.0; n],
            lengths: vec![0; n],
            ended: vec![None; n],
            errors: (0..n).map(|_| None).collect(),
            failed: std::sync::atomic::AtomicBool::new(false),
            serial_ns: 0.0,
            parallel_ns: 0.0,
            steps: 0,
            envs,
            obs_dim,
            act_dim,
            num_terms,
        })
    }

    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Threads stepping the copies.
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    /// Observation dimension.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action dimension.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// The first copy (spaces, reward term names).
    pub fn env(&self, i: usize) -> &dyn Env {
        self.envs[i].as_ref()
    }

    /// Resets every copy, copy `i` with seed `derive_seed(seed, i)`.
    pub fn reset(&mut self, seed: u64) -> Result<&[f64], EnvError> {
        self.reset_with(Some(seed))
    }

    /// Resets every copy: with `Some(seed)` as [`VecEnv::reset`], with `None` each copy
    /// continuing its own generator's stream (Gymnasium's `reset(seed=None)`).
    pub fn reset_with(&mut self, seed: Option<u64>) -> Result<&[f64], EnvError> {
        let d = self.obs_dim;
        for (i, (env, obs)) in self
            .envs
            .iter_mut()
            .zip(self.obs.chunks_exact_mut(d))
            .enumerate()
        {
            env.reset_into(seed.map(|s| derive_seed(s, i as u64)), obs)?;
        }
        self.returns.fill(0.0);
        self.lengths.fill(0);
        self.ended.fill(None);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.success.fill(None);
        Ok(&self.obs)
    }

    /// Steps every copy with its row of `actions` (`num_envs x act_dim`, row-major). Every action
    /// is checked first; on an error nothing has moved.
    pub fn step(&mut self, actions: &[f64]) -> Result<(), EnvError> {
        let n = self.envs.len();
        if actions.len() != n * self.act_dim {
            return Err(EnvError::ActionLength {
                expected: n * self.act_dim,
                got: actions.len(),
            });
        }
        // Every copy has the same action space (checked at construction) and every row the
        // right length, so one pass over the batch finds the first non-finite value.
        // (An exponent of all ones is an infinity or a NaN; the OR of the tests vectorises.)
        const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
        let any_non_finite = actions
            .iter()
            .fold(false, |any, a| any | (a.to_bits() & EXPONENT == EXPONENT));
        if any_non_finite && let Some(pos) = actions.iter().position(|a| !a.is_finite()) {
            let row = pos / self.act_dim;
            return validate_action(
                self.envs[row].action_space(),
                &actions[row * self.act_dim..(row + 1) * self.act_dim],
            );
        }
        let lanes = Lanes {
            envs: self.envs.as_mut_ptr(),
            actions: actions.as_ptr(),
            obs: self.obs.as_mut_ptr(),
            final_obs: self.final_obs.as_mut_ptr(),
            terms: self.terms.as_mut_ptr(),
            rewards: self.rewards.as_mut_ptr(),
            terminated: self.terminated.as_mut_ptr(),
            truncated: self.truncated.as_mut_ptr(),
            success: self.success.as_mut_ptr(),
            returns: self.returns.as_mut_ptr(),
            lengths: self.lengths.as_mut_ptr(),
            ended: self.ended.as_mut_ptr(),
            errors: self.errors.as_mut_ptr(),
            failed: &self.failed,
        };
        let (od, ad, nt) = (self.obs_dim, self.act_dim, self.num_terms);
        let (parallel, timed) = self.plan();
        self.steps += 1;
        let chunks = if parallel {
            self.pool.threads().min(n)
        } else {
            1
        };
        let started = timed.then(std::time::Instant::now);
        let run = |c: usize| {
            let (start, end) = (c * n / chunks, (c + 1) * n / chunks);
            for i in start..end {
                // SAFETY: copy `i` belongs to this task alone; all buffers have `n` rows.
                unsafe { step_one(&lanes, i, od, ad, nt) };
            }
        };
        self.pool.run(chunks, &run);
        // The first refusal, by copy index (whatever thread stepped it); the other copies moved.
        // The pool's hand-back orders every task's writes before this read.
        if self
            .failed
            .swap(false, std::sync::atomic::Ordering::Relaxed)
            && let Some(e) = self.errors.iter_mut().find_map(Option::take)
        {
            self.errors.iter_mut().for_each(|e| *e = None);
            return Err(e);
        }
        if let Some(started) = started {
            let ns = started.elapsed().as_nanos() as f64;
            let estimate = if parallel {
                &mut self.parallel_ns
            } else {
                &mut self.serial_ns
            };
            *estimate = if *estimate == 0.0 {
                ns
            } else {
                ns.min(*estimate * RISE)
            };
        }
        Ok(())
    }

    /// How this step runs: `(on the pool, timed)`. Never on the pool for one copy, one thread
    /// or a batch too cheap for any hand-off (and untimed when the pool is out of the question);
    /// on the probe schedule each way in turn, timed; otherwise the faster way by the estimates.
    /// A first measurement of either way is always taken.
    fn plan(&self) -> (bool, bool) {
        if self.pool.threads() == 1 || self.envs.len() == 1 {
            return (false, false);
        }
        let serial_probe = self.steps.is_multiple_of(PROBE_EVERY);
        if self.serial_ns == 0.0 || self.serial_ns < PARALLEL_MIN_NS {
            return (false, self.serial_ns == 0.0 || serial_probe);
        }
        if self.parallel_ns == 0.0 || self.steps % PROBE_EVERY == PROBE_EVERY / 2 {
            return (true, true);
        }
        if serial_probe {
            return (false, true);
        }
        (self.parallel_ns < self.serial_ns, false)
    }

    /// A snapshot of every copy and of the episode bookkeeping.
    pub fn snapshot(&self) -> VecEnvSnapshot {
        VecEnvSnapshot {
            envs: self.envs.iter().map(|e| e.snapshot()).collect(),
            obs: self.obs.clone(),
            returns: self.returns.clone(),
            lengths: self.lengths.iter().map(|&l| l as u64).collect(),
        }
    }

    /// Restores a snapshot of a vectorised env of the same kind and size.
    pub fn restore(&mut self, snapshot: &VecEnvSnapshot) -> Result<(), EnvError> {
        let n = self.envs.len();
        if snapshot.envs.len() != n
            || snapshot.obs.len() != self.obs.len()
            || snapshot.returns.len() != n
            || snapshot.lengths.len() != n
        {
            return Err(EnvError::BadState(format!(
                "snapshot of {} copies does not fit a vectorised env of {n}",
                snapshot.envs.len()
            )));
        }
        for (e, s) in self.envs.iter_mut().zip(&snapshot.envs) {
            e.restore(s)?;
        }
        self.obs.copy_from_slice(&snapshot.obs);
        self.returns.copy_from_slice(&snapshot.returns);
        for (l, s) in self.lengths.iter_mut().zip(&snapshot.lengths) {
            *l = *s as usize;
        }
        self.ended.fill(None);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.success.fill(None);
        Ok(())
    }

    /// Observations, `num_envs x obs_dim` (after an auto-reset, the new episode's first).
    pub fn obs(&self) -> &[f64] {
        &self.obs
    }

    /// Rewards of the last step.
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }

    /// Reward terms of the last step, `num_envs x terms`.
    pub fn reward_terms(&self) -> &[f64] {
        &self.terms
    }

    /// `terminated` flags of the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// `truncated` flags of the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// `is_success` of each copy's last step (`None` for tasks without a success criterion);
    /// for a copy whose episode ended, that of its final state.
    pub fn success(&self) -> &[Option<bool>] {
        &self.success
    }

    /// The true final observation of copy `i` if its episode ended at the last step.
    pub fn final_obs(&self, i: usize) -> Option<&[f64]> {
        (self.terminated[i] || self.truncated[i])
            .then(|| &self.final_obs[i * self.obs_dim..(i + 1) * self.obs_dim])
    }

    /// The observation a learner should store as `next_obs` for copy `i`'s last transition: the
    /// final observation if the episode ended, else the current one.
    pub fn next_obs(&self, i: usize) -> &[f64] {
        self.final_obs(i)
            .unwrap_or(&self.obs[i * self.obs_dim..(i + 1) * self.obs_dim])
    }

    /// `(return, length)` of copy `i`'s episode if it ended at the last step.
    pub fn ended_episode(&self, i: usize) -> Option<(f64, usize)> {
        self.ended[i]
    }
}

/// Steps copy `i` and auto-resets it if its episode ended.
///
/// # Safety
/// `i` is below the number of copies, and no other thread touches copy `i`'s lanes.
unsafe fn step_one(l: &Lanes, i: usize, od: usize, ad: usize, nt: usize) {
    unsafe {
        let env = &mut *l.envs.add(i);
        let action = std::slice::from_raw_parts(l.actions.add(i * ad), ad);
        let obs = std::slice::from_raw_parts_mut(l.obs.add(i * od), od);
        let terms = std::slice::from_raw_parts_mut(l.terms.add(i * nt), nt);
        let info = match env.step_into(action, obs, terms) {
            Ok(info) => info,
            Err(e) => {
                *l.errors.add(i) = Some(e);
                (*l.failed).store(true, std::sync::atomic::Ordering::Relaxed);
                return;
            }
        };
        *l.rewards.add(i) = info.reward;
        *l.terminated.add(i) = info.terminated;
        *l.truncated.add(i) = info.truncated;
        *l.success.add(i) = info.success;
        let ret = &mut *l.returns.add(i);
        let len = &mut *l.lengths.add(i);
        *ret += info.reward;
        *len += 1;
        let ended = &mut *l.ended.add(i);
        if info.terminated || info.truncated {
            std::slice::from_raw_parts_mut(l.final_obs.add(i * od), od).copy_from_slice(obs);
            *ended = Some((*ret, *len));
            *ret = 0.0;
            *len = 0;
            if let Err(e) = env.reset_into(None, obs) {
                *l.errors.add(i) = Some(e);
                (*l.failed).store(true, std::sync::atomic::Ordering::Relaxed);
            }
        } else {
            *ended = None;
        }
    }
}

//! The replay buffer (flat preallocated columns, ring overwrite) and its minibatches.

use crate::{SacError, SimRng};

/// One stored transition, borrowed from the buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<'a> {
    /// Observation.
    pub obs: &'a [f32],
    /// Policy action in `[-1, 1]`.
    pub action: &'a [f32],
    /// Reward.
    pub reward: f32,
    /// Observation after the step (the true final one on truncation).
    pub next_obs: &'a [f32],
    /// Whether the episode terminated (no bootstrap).
    pub terminated: bool,
}

/// One minibatch, as flat row-major columns. Preallocated and refilled by
/// [`ReplayBuffer::sample_into`].
#[derive(Debug, Clone)]
pub struct Batch {
    /// Rows.
    pub size: usize,
    /// `size x obs_dim`.
    pub obs: Vec<f32>,
    /// `size x act_dim`, in the policy's `[-1, 1]` space.
    pub action: Vec<f32>,
    /// `size`.
    pub reward: Vec<f32>,
    /// `size x obs_dim`: the true final observation where the episode ended.
    pub next_obs: Vec<f32>,
    /// `size`: 1 where the transition ended in a terminal state (no bootstrap), else 0.
    pub terminated: Vec<f32>,
}

impl Batch {
    /// A minibatch of `size` transitions with observations, next observations, actions and
    /// rewards drawn uniformly from `[-1, 1]` (in that order, from a generator seeded with
    /// `seed`) and no termination: a fixed input for benchmarks and tests of the update.
    pub fn uniform_random(size: usize, obs_dim: usize, act_dim: usize, seed: u64) -> Self {
        let mut batch = Batch::new(size, obs_dim, act_dim);
        let mut rng = sacsim_envs::rng_from_seed(seed);
        for v in batch
            .obs
            .iter_mut()
            .chain(batch.next_obs.iter_mut())
            .chain(batch.action.iter_mut())
            .chain(batch.reward.iter_mut())
        {
            *v = sacsim_envs::uniform(&mut rng, -1.0, 1.0) as f32;
        }
        batch
    }

    /// Buffers for `size` rows.
    pub fn new(size: usize, obs_dim: usize, act_dim: usize) -> Self {
        Batch {
            size,
            obs: vec![0.0; size * obs_dim],
            action: vec![0.0; size * act_dim],
            reward: vec![0.0; size],
            next_obs: vec![0.0; size * obs_dim],
            terminated: vec![0.0; size],
        }
    }
}

/// A ring buffer of transitions in flat preallocated columns, sampled uniformly.
///
/// Only `terminated` is stored: a truncated transition keeps its true final observation as
/// `next_obs` and bootstraps from it like any other non-terminal one.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    len: usize,
    next: usize,
    /// `capacity x obs_dim`.
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: Vec<f32>,
    next_obs: Vec<f32>,
    terminated: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer of `capacity` transitions.
    ///
    /// # Panics
    /// If the memory cannot be had; [`ReplayBuffer::try_new`] returns an error instead.
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self::try_new(capacity, obs_dim, act_dim).unwrap_or_else(|e| panic!("{e}"))
    }

    /// An empty buffer of `capacity` transitions, or the error naming `buffer_size` and the
    /// memory it needs when that size overflows or the allocation is refused.
    pub fn try_new(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<Self, SacError> {
        let per_transition = 2 * obs_dim + act_dim + 2;
        let refuse = |why: &str| SacError::Config {
            key: "buffer_size".into(),
            message: format!(
                "is {capacity}: {} floats of {per_transition} per transition {why}",
                capacity.saturating_mul(per_transition)
            ),
        };
        capacity
            .checked_mul(per_transition)
            .and_then(|n| n.checked_mul(std::mem::size_of::<f32>()))
            .filter(|&bytes| bytes <= isize::MAX as usize)
            .ok_or_else(|| refuse("overflow the address space"))?;
        let zeros = |n: usize| -> Result<Vec<f32>, SacError> {
            let mut v = Vec::new();
            v.try_reserve_exact(n).map_err(|_| {
                refuse(&format!(
                    "need {:.1} GiB, which cannot be allocated on this machine",
                    (capacity * per_transition * 4) as f64 / (1u64 << 30) as f64
                ))
            })?;
            v.resize(n, 0.0);
            Ok(v)
        };
        Ok(ReplayBuffer {
            capacity,
            obs_dim,
            act_dim,
            len: 0,
            next: 0,
            obs: zeros(capacity * obs_dim)?,
            action: zeros(capacity * act_dim)?,
            reward: zeros(capacity)?,
            next_obs: zeros(capacity * obs_dim)?,
            terminated: zeros(capacity)?,
        })
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Where the next transition goes.
    pub fn cursor(&self) -> usize {
        self.next
    }

    /// Observation dimension.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action dimension.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Adds one transition, overwriting the oldest when full. Non-finite values are rejected
    /// and nothing is stored.
    pub fn add(
        &mut self,
        obs: &[f64],
        action: &[f32],
        reward: f64,
        next_obs: &[f64],
        terminated: bool,
    ) -> Result<(), SacError> {
        let bad = |what: &str| SacError::NonFiniteTransition(format!("{what} is not finite"));
        if obs.len() != self.obs_dim
            || next_obs.len() != self.obs_dim
            || action.len() != self.act_dim
        {
            return Err(SacError::NonFiniteTransition(format!(
                "transition of shape obs {} / action {} / next_obs {}: expected {} / {} / {}",
                obs.len(),
                action.len(),
                next_obs.len(),
                self.obs_dim,
                self.act_dim,
                self.obs_dim
            )));
        }
        if !obs.iter().all(|v| v.is_finite()) {
            return Err(bad("obs"));
        }
        if !next_obs.iter().all(|v| v.is_finite()) {
            return Err(bad("next_obs"));
        }
        if !action.iter().all(|v| v.is_finite()) {
            return Err(bad("action"));
        }
        if !reward.is_finite() {
            return Err(bad("reward"));
        }
        let i = self.next;
        let (od, ad) = (self.obs_dim, self.act_dim);
        for (d, s) in self.obs[i * od..(i + 1) * od].iter_mut().zip(obs) {
            *d = *s as f32;
        }
        for (d, s) in self.next_obs[i * od..(i + 1) * od].iter_mut().zip(next_obs) {
            *d = *s as f32;
        }
        self.action[i * ad..(i + 1) * ad].copy_from_slice(action);
        self.reward[i] = reward as f32;
        self.terminated[i] = if terminated { 1.0 } else { 0.0 };
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        Ok(())
    }

    /// Fills `batch` with `batch.size` transitions drawn uniformly (with replacement).
    pub fn sample_into(&self, batch: &mut Batch, rng: &mut SimRng) {
        assert!(self.len > 0, "sampling from an empty replay buffer");
        let (od, ad) = (self.obs_dim, self.act_dim);
        for r in 0..batch.size {
            // Multiply-shift: an unbiased-enough uniform index from one 64-bit draw.
            let i = ((rand::Rng::next_u64(rng) as u128 * self.len as u128) >> 64) as usize;
            batch.obs[r * od..(r + 1) * od].copy_from_slice(&self.obs[i * od..(i + 1) * od]);
            batch.next_obs[r * od..(r + 1) * od]
                .copy_from_slice(&self.next_obs[i * od..(i + 1) * od]);
            batch.action[r * ad..(r + 1) * ad].copy_from_slice(&self.action[i * ad..(i + 1) * ad]);
            batch.reward[r] = self.reward[i];
            batch.terminated[r] = self.terminated[i];
        }
    }

    /// Row `i`'s observation.
    pub fn obs_rows(&self, i: usize) -> Vec<f32> {
        self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].to_vec()
    }

    /// Row `i`'s next observation.
    pub fn next_obs_rows(&self, i: usize) -> Vec<f32> {
        self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].to_vec()
    }

    /// Row `i` (in storage order; row `cursor()` is the next one overwritten once full).
    pub fn transition(&self, i: usize) -> Transition<'_> {
        let (od, ad) = (self.obs_dim, self.act_dim);
        Transition {
            obs: &self.obs[i * od..(i + 1) * od],
            action: &self.action[i * ad..(i + 1) * ad],
            reward: self.reward[i],
            next_obs: &self.next_obs[i * od..(i + 1) * od],
            terminated: self.terminated[i] != 0.0,
        }
    }

    /// The stored columns as named tensors `(name, shape, values)`, for a checkpoint.
    pub(crate) fn columns(&self) -> [(&'static str, Vec<usize>, &[f32]); 5] {
        let (rows, od, ad) = (self.len, self.obs_dim, self.act_dim);
        [
            ("obs", vec![rows, od], &self.obs[..rows * od]),
            ("action", vec![rows, ad], &self.action[..rows * ad]),
            ("reward", vec![rows], &self.reward[..rows]),
            ("next_obs", vec![rows, od], &self.next_obs[..rows * od]),
            ("terminated", vec![rows], &self.terminated[..rows]),
        ]
    }

    /// Reads back [`ReplayBuffer::columns`] of `rows` transitions with `cursor`: `read(name,
    /// shape, out)` fills each column. Refuses more rows than the buffer holds.
    pub(crate) fn load_columns<E>(
        &mut self,
        rows: usize,
        cursor: usize,
        mut read: impl FnMut(&str, &[usize], &mut [f32]) -> Result<(), E>,
        too_many: impl FnOnce(usize) -> E,
    ) -> Result<(), E> {
        if rows > self.capacity {
            return Err(too_many(self.capacity));
        }
        let (od, ad) = (self.obs_dim, self.act_dim);
        read("obs", &[rows, od], &mut self.obs[..rows * od])?;
        read("action", &[rows, ad], &mut self.action[..rows * ad])?;
        read("reward", &[rows], &mut self.reward[..rows])?;
        read("next_obs", &[rows, od], &mut self.next_obs[..rows * od])?;
        read("terminated", &[rows], &mut self.terminated[..rows])?;
        self.len = rows;
        self.next = cursor % self.capacity.max(1);
        Ok(())
    }
}

//! The tanh-squashed diagonal Gaussian policy head.
//!
//! The actor network outputs `2 * act_dim` values per row: the means, then the raw log standard
//! deviations. With noise `eps ~ N(0, 1)`, `u = mean + exp(log_std) * eps` and the action is
//! `a = tanh(u)` in `[-1, 1]` (the trainer scales it to the environment's bounds). Its log-density
//! uses the numerically stable change of variables
//! `log(1 - tanh(u)^2) = 2 (ln 2 - u - softplus(-2u))`.

use crate::SimRng;

const HALF_LN_2PI: f32 = 0.918_938_5;

/// `ln(1 + e^x)` without overflow.
#[inline]
pub fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Fills `out` with standard normal samples (Box-Muller on the seeded generator).
pub fn fill_normal(rng: &mut SimRng, out: &mut [f32]) {
    let mut chunks = out.chunks_exact_mut(2);
    for pair in &mut chunks {
        let (z0, z1) = normal_pair(rng);
        pair[0] = z0;
        pair[1] = z1;
    }
    if let [last] = chunks.into_remainder() {
        *last = normal_pair(rng).0;
    }
}

fn normal_pair(rng: &mut SimRng) -> (f32, f32) {
    let u1 = 1.0 - sacsim_envs::uniform01(rng); // (0, 1]
    let u2 = sacsim_envs::uniform01(rng);
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    ((r * c) as f32, (r * s) as f32)
}

/// The clamp on the log standard deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogStdBounds {
    /// Lower bound.
    pub min: f32,
    /// Upper bound.
    pub max: f32,
}

/// What a sample keeps for its backward pass. Preallocated for a batch capacity.
#[derive(Debug, Clone)]
pub struct PolicySample {
    act_dim: usize,
    /// Squashed actions `tanh(u)`, `batch x act_dim`.
    pub action: Vec<f32>,
    /// `log pi(a | s)` per row.
    pub log_prob: Vec<f32>,
    /// `exp(log_std) * eps`, i.e. `u - mean`.
    scaled_noise: Vec<f32>,
    /// Whether the raw log-std was inside its bounds (else its gradient is zero).
    inside: Vec<bool>,
}

impl PolicySample {
    /// Buffers for up to `capacity` rows.
    pub fn new(act_dim: usize, capacity: usize) -> Self {
        PolicySample {
            act_dim,
            action: vec![0.0; capacity * act_dim],
            log_prob: vec![0.0; capacity],
            scaled_noise: vec![0.0; capacity * act_dim],
            inside: vec![false; capacity * act_dim],
        }
    }

    /// Samples actions and their log-probabilities from actor outputs `out`
    /// (`batch x 2 act_dim`) and noise `eps` (`batch x act_dim`).
    pub fn sample(&mut self, out: &[f32], eps: &[f32], batch: usize, bounds: LogStdBounds) {
        let a = self.act_dim;
        for i in 0..batch {
            let row = &out[i * 2 * a..(i + 1) * 2 * a];
            let mut lp = 0.0;
            for j in 0..a {
                let k = i * a + j;
                let raw = row[a + j];
                let log_std = raw.clamp(bounds.min, bounds.max);
                self.inside[k] = raw > bounds.min && raw < bounds.max;
                let noise = log_std.exp() * eps[k];
                let u = row[j] + noise;
                self.scaled_noise[k] = noise;
                self.action[k] = u.tanh();
                let log_det = 2.0 * (std::f32::consts::LN_2 - u - softplus(-2.0 * u));
                lp += -0.5 * eps[k] * eps[k] - log_std - HALF_LN_2PI - log_det;
            }
            self.log_prob[i] = lp;
        }
    }

    /// Gradient with respect to the actor outputs (`batch x 2 act_dim`, overwritten), given the
    /// loss gradient with respect to the actions and to the log-probabilities.
    pub fn backward(&self, d_action: &[f32], d_log_prob: &[f32], batch: usize, d_out: &mut [f32]) {
        let a = self.act_dim;
        for i in 0..batch {
            for j in 0..a {
                let k = i * a + j;
                let t = self.action[k];
                // d logp / du = 2 tanh(u); d a / du = 1 - tanh(u)^2.
                let du = d_action[k] * (1.0 - t * t) + d_log_prob[i] * 2.0 * t;
                d_out[i * 2 * a + j] = du;
                // u depends on log_std through exp(log_std) * eps; logp has a direct -log_std.
                let dls = du * self.scaled_noise[k] - d_log_prob[i];
                d_out[i * 2 * a + a + j] = if self.inside[k] { dls } else { 0.0 };
            }
        }
    }
}

/// The deterministic action `tanh(mean)` of each row of actor outputs.
pub fn deterministic_action(out: &[f32], act_dim: usize, batch: usize, action: &mut [f32]) {
    for i in 0..batch {
        for j in 0..act_dim {
            action[i * act_dim + j] = out[i * 2 * act_dim + j].tanh();
        }
    }
}

//! Adam with PyTorch's semantics over one flat parameter vector.

/// Adam's hyperparameters, with PyTorch's defaults.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamConfig {
    /// Learning rate. Default 3e-4.
    pub lr: f32,
    /// First-moment decay. Default 0.9.
    pub beta1: f32,
    /// Second-moment decay. Default 0.999.
    pub beta2: f32,
    /// Added to the denominator. Default 1e-8.
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 3e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam over one flat parameter vector, with PyTorch's semantics (bias correction, `eps` added
/// after the square root of the corrected second moment).
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Hyperparameters.
    pub config: AdamConfig,
    /// First moments (PyTorch's `exp_avg`).
    pub m: Vec<f32>,
    /// Second moments (PyTorch's `exp_avg_sq`).
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    /// An optimizer for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Adam {
            config,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One step: `params -= lr * m_hat / (sqrt(v_hat) + eps)`. Returns whether every updated
    /// parameter is finite (tested on the exponent bits in the same pass, so it costs no
    /// second sweep).
    #[must_use = "a non-finite parameter means training diverged"]
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) -> bool {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.t += 1;
        let c = self.config;
        let bc1 = 1.0 - (c.beta1 as f64).powi(self.t as i32);
        let bc2 = 1.0 - (c.beta2 as f64).powi(self.t as i32);
        let step_size = (c.lr as f64 / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let non_finite = crate::simd::adam(
            params,
            grads,
            &mut self.m,
            &mut self.v,
            c.beta1,
            c.beta2,
            c.eps,
            step_size,
            bc2_sqrt,
        );
        !non_finite
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first Adam step moves each parameter by lr against the sign of its gradient.
    #[test]
    fn first_step_is_lr_times_sign() {
        let mut adam = Adam::new(AdamConfig::default(), 3);
        let mut p = vec![1.0, 2.0, 3.0];
        assert!(adam.step(&mut p, &[0.5, -2.0, 1e-3]));
        for (x, want) in p.iter().zip([1.0 - 3e-4, 2.0 + 3e-4, 3.0 - 3e-4]) {
            assert!((x - want).abs() < 1e-6, "{x} vs {want}");
        }
    }

    /// Matches a hand computation of PyTorch's update over a few steps.
    #[test]
    fn matches_reference_formula() {
        let cfg = AdamConfig {
            lr: 0.1,
            ..AdamConfig::default()
        };
        let mut adam = Adam::new(cfg, 1);
        let mut p = vec![0.5f32];
        let (mut m, mut v, mut x) = (0.0f64, 0.0f64, 0.5f64);
        for t in 1..=5 {
            let g = 2.0 * x; // gradient of x^2
            assert!(adam.step(&mut p, &[g as f32]));
            m = 0.9 * m + 0.1 * g;
            v = 0.999 * v + 0.001 * g * g;
            let mh = m / (1.0 - 0.9f64.powi(t));
            let vh = v / (1.0 - 0.999f64.powi(t));
            x -= 0.1 * mh / (vh.sqrt() + 1e-8);
            assert!((p[0] as f64 - x).abs() < 1e-5, "step {t}: {} vs {x}", p[0]);
        }
    }

    /// A step that makes a parameter infinite or NaN says so.
    #[test]
    fn step_reports_non_finite_parameters() {
        let mut adam = Adam::new(AdamConfig::default(), 2);
        let mut p = vec![1.0, f32::MAX];
        assert!(adam.step(&mut p, &[1.0, -1.0]), "f32::MAX - 3e-4 is finite");
        let mut p = vec![1.0, f32::INFINITY];
        assert!(!adam.step(&mut p, &[1.0, 1.0]));
        let mut p = vec![f32::NAN, 0.0];
        assert!(!adam.step(&mut p, &[1.0, 1.0]));
        let mut p = vec![1.0, 0.0];
        assert!(!adam.step(&mut p, &[f32::NAN, 1.0]));
    }
}

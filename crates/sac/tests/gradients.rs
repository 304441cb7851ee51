//! Backward passes against central finite differences.
//!
//! Networks are `f32`, so differences use a step of 1e-3 and a tolerance of
//! `5e-4 + 1e-2 * |analytic|` per entry; the losses are weighted sums of outputs with fixed
//! random weights, accumulated in `f64`.

// Finite differences perturb one index at a time: index loops are the clearest form.
#![allow(clippy::needless_range_loop)]

use sacsim_envs::{rng_from_seed, uniform};
use sacsim_sac::policy::{LogStdBounds, PolicySample};
use sacsim_sac::{Mlp, SimRng};

const H: f32 = 1e-3;

fn close(fd: f64, an: f64) -> bool {
    (fd - an).abs() <= 5e-4 + 1e-2 * an.abs()
}

fn random(rng: &mut SimRng, n: usize, scale: f64) -> Vec<f32> {
    (0..n).map(|_| uniform(rng, -scale, scale) as f32).collect()
}

fn weighted(out: &[f32], w: &[f32]) -> f64 {
    out.iter().zip(w).map(|(o, w)| *o as f64 * *w as f64).sum()
}

/// Every weight and bias of every layer of a 3-layer MLP, and its input gradient.
#[test]
fn mlp_parameter_and_input_gradients() {
    let mut rng = rng_from_seed(5);
    let (batch, sizes) = (4, [6, 7, 5, 3]);
    let mlp = Mlp::new("net", &sizes, &mut rng);
    let x = random(&mut rng, batch * sizes[0], 1.5);
    let w = random(&mut rng, batch * sizes[3], 1.0);
    let mut ws = mlp.workspace(batch);
    let loss = |m: &Mlp, x: &[f32]| {
        let mut ws = m.workspace(batch);
        weighted(m.forward(x, batch, &mut ws), &w)
    };
    mlp.forward(&x, batch, &mut ws);
    let mut grads = vec![0.0; mlp.params.len()];
    let mut dx = vec![0.0; x.len()];
    mlp.backward(&x, batch, &mut ws, &w, Some(&mut grads), Some(&mut dx));
    let mut checked = 0;
    for i in 0..mlp.params.len() {
        let (mut plus, mut minus) = (mlp.clone(), mlp.clone());
        plus.params[i] += H;
        minus.params[i] -= H;
        let fd = (loss(&plus, &x) - loss(&minus, &x)) / (2.0 * H as f64);
        assert!(
            close(fd, grads[i] as f64),
            "param {i}: fd {fd} vs {}",
            grads[i]
        );
        checked += 1;
    }
    assert_eq!(checked, 6 * 7 + 7 + 7 * 5 + 5 + 5 * 3 + 3);
    for i in 0..x.len() {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += H;
        xm[i] -= H;
        let fd = (loss(&mlp, &xp) - loss(&mlp, &xm)) / (2.0 * H as f64);
        assert!(close(fd, dx[i] as f64), "input {i}: fd {fd} vs {}", dx[i]);
    }
}

/// The gradient of Q(s, a) with respect to the action columns of a critic's input.
#[test]
fn critic_gradient_with_respect_to_action() {
    let mut rng = rng_from_seed(9);
    let (batch, od, ad) = (5, 4, 2);
    let q = Mlp::new("qf1", &[od + ad, 16, 16, 1], &mut rng);
    let x = random(&mut rng, batch * (od + ad), 1.0);
    let ones = vec![1.0f32; batch];
    let mut ws = q.workspace(batch);
    q.forward(&x, batch, &mut ws);
    let mut dx = vec![0.0; x.len()];
    q.backward(&x, batch, &mut ws, &ones, None, Some(&mut dx));
    for r in 0..batch {
        for j in 0..ad {
            let i = r * (od + ad) + od + j;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += H;
            xm[i] -= H;
            let mut w1 = q.workspace(batch);
            let mut w2 = q.workspace(batch);
            let fd = (weighted(q.forward(&xp, batch, &mut w1), &ones)
                - weighted(q.forward(&xm, batch, &mut w2), &ones))
                / (2.0 * H as f64);
            assert!(
                close(fd, dx[i] as f64),
                "row {r} action {j}: fd {fd} vs {}",
                dx[i]
            );
        }
    }
}

/// The tanh-Gaussian head: gradient of `sum(wa * action) + sum(wl * log_prob)` with respect to
/// the means and raw log standard deviations, including rows whose log-std is clamped.
#[test]
fn tanh_gaussian_log_prob_and_action_gradients() {
    let mut rng = rng_from_seed(3);
    let (batch, ad) = (6, 3);
    let bounds = LogStdBounds {
        min: -5.0,
        max: 2.0,
    };
    let mut out = random(&mut rng, batch * 2 * ad, 1.0);
    out[2 * ad + ad] = 3.0; // clamped above: no gradient through its log-std
    let eps = random(&mut rng, batch * ad, 1.5);
    let wa = random(&mut rng, batch * ad, 1.0);
    let wl = random(&mut rng, batch, 1.0);
    let value = |o: &[f32]| {
        let mut s = PolicySample::new(ad, batch);
        s.sample(o, &eps, batch, bounds);
        weighted(&s.action[..batch * ad], &wa) + weighted(&s.log_prob[..batch], &wl)
    };
    let mut s = PolicySample::new(ad, batch);
    s.sample(&out, &eps, batch, bounds);
    let mut d_out = vec![0.0; out.len()];
    s.backward(&wa, &wl, batch, &mut d_out);
    assert_eq!(d_out[2 * ad + ad], 0.0);
    for i in 0..out.len() {
        let (mut p, mut m) = (out.clone(), out.clone());
        p[i] += H;
        m[i] -= H;
        let fd = (value(&p) - value(&m)) / (2.0 * H as f64);
        assert!(
            close(fd, d_out[i] as f64),
            "output {i}: fd {fd} vs {}",
            d_out[i]
        );
    }
    // The log-density itself matches the textbook formula.
    let (mean, log_std, e) = (out[0] as f64, out[ad] as f64, eps[0] as f64);
    let u = mean + log_std.exp() * e;
    let lp0 = -0.5 * e * e
        - log_std
        - 0.5 * (2.0 * std::f64::consts::PI).ln()
        - (1.0 - u.tanh().powi(2)).ln();
    let mut s1 = PolicySample::new(1, 1);
    s1.sample(&[out[0], out[ad]], &eps[..1], 1, bounds);
    assert!(
        (s1.log_prob[0] as f64 - lp0).abs() < 1e-4,
        "{} vs {lp0}",
        s1.log_prob[0]
    );
}

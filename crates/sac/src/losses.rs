//! The SAC losses, each a small function over batch columns. Gradients are of the mean loss.

/// Bellman target `y = reward_scale * r + gamma * (1 - terminated) * next_value`.
///
/// Twin-Q SAC passes `next_value = min(Q1', Q2')(s', a') - alpha * log_prob(a'|s')` (see
/// [`soft_value`]) and a reward scale of 1; the value-network variant passes `V_target(s')`.
pub fn bellman_target(
    reward: &[f32],
    terminated: &[f32],
    next_value: &[f32],
    reward_scale: f32,
    gamma: f32,
    y: &mut [f32],
) {
    for i in 0..y.len() {
        y[i] = reward_scale * reward[i] + gamma * (1.0 - terminated[i]) * next_value[i];
    }
}

/// Soft state value `min(q1, q2)(s, a) - alpha * log_prob(a|s)` for actions sampled from the
/// policy: the bootstrap value of twin-Q SAC's target (at `s'`) and the regression target of the
/// value network (at `s`).
pub fn soft_value(q1: &[f32], q2: &[f32], log_prob: &[f32], alpha: f32, out: &mut [f32]) {
    for i in 0..out.len() {
        out[i] = q1[i].min(q2[i]) - alpha * log_prob[i];
    }
}

/// Mean squared error `mean((pred - target)^2) * weight`; writes its gradient with respect to
/// `pred` into `grad`.
pub fn mse(pred: &[f32], target: &[f32], weight: f32, grad: &mut [f32]) -> f32 {
    let n = pred.len() as f32;
    let mut sum = 0.0f64;
    for i in 0..pred.len() {
        let d = pred[i] - target[i];
        sum += (d * d) as f64;
        grad[i] = 2.0 * weight * d / n;
    }
    (sum as f32 / n) * weight
}

/// Actor loss `mean(alpha * log_prob - min(q1, q2))`. Writes the gradient with respect to each
/// critic's output (only the smaller one per row receives it) and to the log-probabilities.
pub fn actor_loss(
    q1: &[f32],
    q2: &[f32],
    log_prob: &[f32],
    alpha: f32,
    d_q1: &mut [f32],
    d_q2: &mut [f32],
    d_log_prob: &mut [f32],
) -> f32 {
    let n = q1.len() as f32;
    let mut sum = 0.0f64;
    for i in 0..q1.len() {
        let first = q1[i] <= q2[i];
        let q = if first { q1[i] } else { q2[i] };
        sum += (alpha * log_prob[i] - q) as f64;
        d_q1[i] = if first { -1.0 / n } else { 0.0 };
        d_q2[i] = if first { 0.0 } else { -1.0 / n };
        d_log_prob[i] = alpha / n;
    }
    sum as f32 / n
}

/// Temperature loss `-mean(log_alpha * (log_prob + target_entropy))` and its gradient with
/// respect to `log_alpha` (SB3's form, on `log_alpha`).
pub fn alpha_loss(log_alpha: f32, log_prob: &[f32], target_entropy: f32) -> (f32, f32) {
    let mean = log_prob
        .iter()
        .map(|&l| (l + target_entropy) as f64)
        .sum::<f64>() as f32
        / log_prob.len() as f32;
    (-log_alpha * mean, -mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A truncated transition is stored with `terminated = 0`: its target still includes the
    /// discounted soft value of the true final observation. Only a terminal one drops it.
    #[test]
    fn truncated_transition_bootstraps_terminal_does_not() {
        let reward = [1.0, 1.0];
        let terminated = [0.0, 1.0]; // truncated, terminal
        let (q1, q2, lp) = ([5.0, 5.0], [4.0, 4.0], [-1.0, -1.0]);
        let (mut v, mut y) = ([0.0; 2], [0.0; 2]);
        soft_value(&q1, &q2, &lp, 0.5, &mut v);
        bellman_target(&reward, &terminated, &v, 1.0, 0.9, &mut y);
        assert!((y[0] - (1.0 + 0.9 * (4.0 + 0.5))).abs() < 1e-6);
        assert_eq!(y[1], 1.0);
        bellman_target(&reward, &terminated, &[3.0, 3.0], 2.0, 0.9, &mut y);
        assert!((y[0] - (2.0 + 0.9 * 3.0)).abs() < 1e-6);
        assert_eq!(y[1], 2.0);
    }

    #[test]
    fn actor_gradient_goes_to_the_smaller_critic() {
        let (mut d1, mut d2, mut dl) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let loss = actor_loss(
            &[1.0, 3.0],
            &[2.0, 0.0],
            &[0.5, 0.5],
            0.2,
            &mut d1,
            &mut d2,
            &mut dl,
        );
        assert!((loss - ((0.1 - 1.0) + (0.1 - 0.0)) / 2.0).abs() < 1e-6);
        assert_eq!(d1, [-0.5, 0.0]);
        assert_eq!(d2, [0.0, -0.5]);
        assert_eq!(dl, [0.1, 0.1]);
    }

    #[test]
    fn alpha_gradient_raises_alpha_when_entropy_is_low() {
        // log_prob high (entropy low, below the target of -(-1) = 1): gradient < 0, so a
        // descent step raises log_alpha.
        let (_, g) = alpha_loss(0.0, &[2.0, 2.0], -1.0);
        assert!(g < 0.0);
    }
}

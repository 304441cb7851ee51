//! A conformance checker for `Env` implementations, in the spirit of Gymnasium's `check_env`.

use crate::Env;

/// A conformance failure found by [`check_env`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("env check failed: {0}")]
pub struct CheckError(pub String);

fn fail<T>(msg: String) -> Result<T, CheckError> {
    Err(CheckError(msg))
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Deterministic probe actions spanning the action space (and past it, where bounded).
fn probe_action(low: &[f64], high: &[f64], t: usize) -> Vec<f64> {
    low.iter()
        .zip(high)
        .enumerate()
        .map(|(j, (&l, &h))| {
            let (l, h) = if l.is_finite() && h.is_finite() {
                (l, h)
            } else {
                (-1.0, 1.0)
            };
            let phase = ((t * 7 + j * 3) % 11) as f64 / 10.0; // 0..1
            l + (h - l) * (phase * 1.2 - 0.1) // 10% beyond each bound
        })
        .collect()
}

/// Checks that an environment behaves as Gymnasium's `env_checker` expects: valid spaces,
/// observations inside them, seeded resets that reproduce, steps that reproduce to the bit,
/// finite rewards whose terms sum to the reward, a time limit that truncates, and rejected
/// actions that leave the environment unchanged.
///
/// `make` builds a fresh copy; `max_steps` is the episode length its time limit enforces.
pub fn check_env(make: &dyn Fn() -> Box<dyn Env>, max_steps: usize) -> Result<(), CheckError> {
    let mut a = make();
    let mut b = make();
    let os = a.observation_space().clone();
    let acts = a.action_space().clone();
    if os.dim() == 0 || acts.dim() == 0 {
        return fail("empty observation or action space".into());
    }
    for (name, s) in [("observation", &os), ("action", &acts)] {
        if s.low
            .iter()
            .zip(&s.high)
            .any(|(l, h)| l.is_nan() || h.is_nan() || l > h)
        {
            return fail(format!("{name} space has a low bound above its high bound"));
        }
    }
    if acts.low.iter().chain(&acts.high).any(|v| !v.is_finite()) {
        return fail("action space is unbounded".into());
    }
    // Seeded resets reproduce; different seeds differ; an unseeded reset continues the stream.
    let o1 = a
        .reset(Some(42))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    let o2 = b
        .reset(Some(42))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    if bits(&o1) != bits(&o2) {
        return fail(format!("reset(42) gave {o1:?} then {o2:?}"));
    }
    if !os.contains(&o1) {
        return fail(format!(
            "reset observation {o1:?} is outside the observation space"
        ));
    }
    let o3 = b
        .reset(Some(43))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    if bits(&o1) == bits(&o3) {
        return fail("reset(42) and reset(43) gave the same observation".into());
    }
    let n1 = a
        .reset(None)
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    let _ = b
        .reset(Some(42))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    let n2 = b
        .reset(None)
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    if bits(&n1) != bits(&n2) {
        return fail("reset(None) after reset(42) does not continue the same stream".into());
    }
    if bits(&n1) == bits(&o1) {
        return fail("reset(None) repeated the seeded episode".into());
    }
    // Steps reproduce to the bit, stay in the space, and the time limit truncates.
    a.reset(Some(7))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    b.reset(Some(7))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    for t in 0..max_steps {
        let action = probe_action(&acts.low, &acts.high, t);
        let ta = a
            .step(&action)
            .map_err(|e| CheckError(format!("step {t}: {e}")))?;
        let tb = b
            .step(&action)
            .map_err(|e| CheckError(format!("step {t}: {e}")))?;
        if bits(&ta.obs) != bits(&tb.obs)
            || ta.info != tb.info
            || bits(&ta.terms) != bits(&tb.terms)
        {
            return fail(format!("step {t} differs between two identical copies"));
        }
        if !os.contains(&ta.obs) {
            return fail(format!(
                "step {t}: observation {:?} is outside the space",
                ta.obs
            ));
        }
        if !ta.info.reward.is_finite() {
            return fail(format!("step {t}: reward {}", ta.info.reward));
        }
        let sum: f64 = ta.terms.iter().sum();
        if (sum - ta.info.reward).abs() > 1e-9 * (1.0 + sum.abs()) {
            return fail(format!(
                "step {t}: terms sum to {sum}, reward is {}",
                ta.info.reward
            ));
        }
        let last = t + 1 == max_steps;
        if ta.info.truncated != last {
            return fail(format!(
                "step {t}: truncated is {} with a limit of {max_steps}",
                ta.info.truncated
            ));
        }
    }
    // A rejected action leaves the env unchanged: the next good step matches the twin's.
    a.reset(Some(9))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    b.reset(Some(9))
        .map_err(|e| CheckError(format!("reset: {e}")))?;
    let good = probe_action(&acts.low, &acts.high, 3);
    let mut too_long = good.clone();
    too_long.push(0.0);
    let mut nan = good.clone();
    nan[0] = f64::NAN;
    let mut inf = good.clone();
    inf[acts.dim() - 1] = f64::INFINITY;
    for bad in [&too_long[..], &good[..acts.dim() - 1], &nan[..], &inf[..]] {
        if a.step(bad).is_ok() {
            return fail(format!("step accepted the bad action {bad:?}"));
        }
    }
    let ta = a.step(&good).map_err(|e| CheckError(e.to_string()))?;
    let tb = b.step(&good).map_err(|e| CheckError(e.to_string()))?;
    if bits(&ta.obs) != bits(&tb.obs) {
        return fail("a rejected action changed the environment".into());
    }
    Ok(())
}

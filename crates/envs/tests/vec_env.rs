//! The vectorised env: auto-reset with true final observations, and bit-identical results for
//! every thread count.

use sacsim_envs::*;

fn run(kind: &str, num_envs: usize, threads: usize, steps: usize) -> Vec<u64> {
    let mut venv = make_vec(kind, &EnvParams::new(), num_envs, threads).unwrap();
    venv.reset(11).unwrap();
    let ad = venv.act_dim();
    let mut trace = Vec::new();
    let mut actions = vec![0.0; num_envs * ad];
    for t in 0..steps {
        for (k, a) in actions.iter_mut().enumerate() {
            *a = ((t * 31 + k * 17) as f64 * 0.173).sin() * 1.5;
        }
        venv.step(&actions).unwrap();
        trace.extend(venv.obs().iter().map(|x| x.to_bits()));
        trace.extend(venv.rewards().iter().map(|x| x.to_bits()));
        for i in 0..num_envs {
            trace.push(venv.truncated()[i] as u64);
            trace.extend(venv.next_obs(i).iter().map(|x| x.to_bits()));
        }
    }
    trace
}

#[test]
fn results_are_identical_for_every_thread_count() {
    for reg in registrations() {
        let kind = reg.id.as_str();
        let steps = reg.default_spec().unwrap().max_episode_steps + 20;
        let one = run(kind, 7, 1, steps);
        assert_eq!(one, run(kind, 7, 2, steps), "{kind}: 2 threads");
        assert_eq!(one, run(kind, 7, 3, steps), "{kind}: 3 threads");
        assert_eq!(one, run(kind, 7, 7, steps), "{kind}: 7 threads");
    }
}

#[test]
fn copies_are_independent_of_batch_size() {
    // Copy i depends only on i and the seed: its trajectory is the same in a batch of 3 or 5.
    let mut small = make_vec("pendulum", &EnvParams::new(), 3, 1).unwrap();
    let mut large = make_vec("pendulum", &EnvParams::new(), 5, 2).unwrap();
    small.reset(5).unwrap();
    large.reset(5).unwrap();
    for _ in 0..250 {
        small.step(&[0.5, -0.5, 1.0]).unwrap();
        large.step(&[0.5, -0.5, 1.0, 0.0, 0.0]).unwrap();
        assert_eq!(small.obs(), &large.obs()[..9]);
    }
}

#[test]
fn auto_reset_hands_back_the_true_final_observation() {
    let mut venv = make_vec("pendulum", &EnvParams::new(), 2, 2).unwrap();
    venv.reset(1).unwrap();
    // A twin single env follows copy 0 to know its true final observation.
    let mut twin = make("pendulum", &EnvParams::new()).unwrap();
    twin.reset(Some(derive_seed(1, 0))).unwrap();
    let mut returns = 0.0;
    for t in 0..PENDULUM_MAX_EPISODE_STEPS {
        venv.step(&[0.3, 0.3]).unwrap();
        let tr = twin.step(&[0.3]).unwrap();
        returns += tr.info.reward;
        let last = t + 1 == PENDULUM_MAX_EPISODE_STEPS;
        assert_eq!(venv.truncated()[0], last);
        assert!(!venv.terminated()[0]);
        if last {
            assert_eq!(venv.final_obs(0).unwrap(), &tr.obs[..]);
            assert_eq!(venv.next_obs(0), &tr.obs[..]);
            // The row now holds the next episode's first observation, from the continued stream.
            let first = twin.reset(None).unwrap();
            assert_eq!(&venv.obs()[..3], &first[..]);
            let (ret, len) = venv.ended_episode(0).unwrap();
            assert_eq!(len, PENDULUM_MAX_EPISODE_STEPS);
            assert!((ret - returns).abs() < 1e-9);
        } else {
            assert!(venv.final_obs(0).is_none());
            assert_eq!(&venv.obs()[..3], &tr.obs[..]);
        }
    }
}

#[test]
fn bad_batched_actions_are_rejected_before_any_copy_moves() {
    let mut venv = make_vec("reacher", &EnvParams::new(), 3, 2).unwrap();
    venv.reset(0).unwrap();
    let before = venv.obs().to_vec();
    assert!(venv.step(&[0.0; 5]).is_err());
    // A non-finite value anywhere in the batch is refused, naming its index within the copy's
    // action, and nothing moves.
    for pos in 0..6 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut a = [0.1; 6];
            a[pos] = bad;
            match venv.step(&a) {
                Err(sacsim_envs::EnvError::ActionNotFinite { index, value }) => {
                    assert_eq!(index, pos % 2, "position {pos}");
                    assert!(value.is_nan() == bad.is_nan() && !value.is_finite());
                }
                other => panic!("position {pos}, {bad}: {other:?}"),
            }
            assert_eq!(venv.obs(), &before[..]);
        }
    }
    // The first bad value is the one named.
    assert!(matches!(
        venv.step(&[0.0, 0.0, 0.1, f64::NAN, f64::INFINITY, 0.0]),
        Err(sacsim_envs::EnvError::ActionNotFinite { index: 1, .. })
    ));
    // Large finite actions are fine (they clip).
    assert!(venv.step(&[1e300, -1e300, 0.0, 0.0, 5.0, -5.0]).is_ok());
    assert!(make_vec("reacher", &EnvParams::new(), 0, 1).is_err());
}

/// Copy `fails_at.0` refuses its step number `fails_at.1` (as a physics error would).
struct Failing {
    index: usize,
    steps: usize,
    fails_at: (usize, usize),
    space: BoxSpace,
}

impl Env for Failing {
    fn observation_space(&self) -> &BoxSpace {
        &self.space
    }
    fn action_space(&self) -> &BoxSpace {
        &self.space
    }
    fn reward_terms(&self) -> &'static [&'static str] {
        &["r"]
    }
    fn reset_into(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        obs[0] = 0.0;
        Ok(())
    }
    fn step_into(
        &mut self,
        a: &[f64],
        obs: &mut [f64],
        t: &mut [f64],
    ) -> Result<StepInfo, EnvError> {
        validate_action(&self.space, a)?;
        self.steps += 1;
        if (self.index, self.steps) == self.fails_at {
            return Err(EnvError::BadState(format!("copy {} diverged", self.index)));
        }
        obs[0] = self.steps as f64;
        t[0] = 0.0;
        Ok(StepInfo::default())
    }
    fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            state: vec![],
            rng: rng_from_seed(0),
            elapsed: 0,
            engine: None,
        }
    }
    fn restore(&mut self, _s: &EnvSnapshot) -> Result<(), EnvError> {
        Ok(())
    }
}

#[test]
fn a_copy_that_fails_its_step_is_an_error_of_the_vectorised_step_on_any_thread_count() {
    for threads in [1, 2] {
        let envs: Vec<Box<dyn Env>> = (0..64)
            .map(|index| -> Box<dyn Env> {
                Box::new(Failing {
                    index,
                    steps: 0,
                    fails_at: (37, 3),
                    space: BoxSpace::uniform(1, -1.0, 1.0),
                })
            })
            .collect();
        let mut venv = VecEnv::new(envs, threads).unwrap();
        venv.reset(0).unwrap();
        let actions = vec![0.0; 64];
        venv.step(&actions).unwrap();
        venv.step(&actions).unwrap();
        let e = venv.step(&actions).unwrap_err().to_string();
        assert!(e.contains("copy 37 diverged"), "{threads} threads: {e}");
        // The error is handed back once; the copies that did not fail go on.
        venv.step(&actions).unwrap();
        assert_eq!(venv.obs()[0], 4.0);
    }
}

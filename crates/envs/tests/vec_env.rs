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
    assert!(venv.step(&[0.0, 0.0, 0.1, 0.1, f64::NAN, 0.0]).is_err());
    assert_eq!(venv.obs(), &before[..]);
    assert!(make_vec("reacher", &EnvParams::new(), 0, 1).is_err());
}

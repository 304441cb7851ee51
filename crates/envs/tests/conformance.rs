//! Every environment passes the conformance checker; resets draw from the reference
//! distributions; bad actions are rejected and leave the environment unchanged.

use sacsim_envs::*;

#[test]
fn every_env_passes_check_env() {
    let all = registrations();
    assert!(
        all.len() >= 4,
        "pendulum, reacher and the two shipped reach envs"
    );
    for reg in all {
        let spec = reg.default_spec().unwrap();
        let make = || spec.make().unwrap();
        check_env(&make, spec.max_episode_steps).unwrap_or_else(|e| panic!("{}: {e}", spec.id));
    }
}

#[test]
fn checker_catches_a_broken_env() {
    /// Ignores its seed: resets are not reproducible.
    struct Broken(u64, BoxSpace, BoxSpace);
    impl Env for Broken {
        fn observation_space(&self) -> &BoxSpace {
            &self.1
        }
        fn action_space(&self) -> &BoxSpace {
            &self.2
        }
        fn reward_terms(&self) -> &'static [&'static str] {
            &["r"]
        }
        fn reset_into(
            &mut self,
            _seed: Option<u64>,
            obs: &mut [f64],
        ) -> Result<(), sacsim_envs::EnvError> {
            self.0 += 1;
            obs[0] = self.0 as f64;
            Ok(())
        }
        fn step_into(
            &mut self,
            a: &[f64],
            obs: &mut [f64],
            t: &mut [f64],
        ) -> Result<StepInfo, EnvError> {
            validate_action(&self.2, a)?;
            obs[0] = 0.0;
            t[0] = 0.0;
            Ok(StepInfo::default())
        }
        fn snapshot(&self) -> EnvSnapshot {
            EnvSnapshot {
                state: vec![self.0 as f64],
                rng: rng_from_seed(0),
                elapsed: 0,
                engine: None,
            }
        }
        fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
            self.0 = s.state[0] as u64;
            Ok(())
        }
    }
    let make = || -> Box<dyn Env> {
        Box::new(TimeLimit::new(
            Broken(
                0,
                BoxSpace::uniform(1, -1e9, 1e9),
                BoxSpace::uniform(1, -1.0, 1.0),
            ),
            5,
        ))
    };
    assert!(check_env(&make, 5).is_err());
}

#[test]
fn pendulum_resets_cover_the_reference_ranges() {
    let mut env = Pendulum::new();
    env.reset(Some(1)).unwrap();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for _ in 0..20_000 {
        env.reset(None).unwrap();
        let s = env.state();
        for k in 0..2 {
            lo[k] = lo[k].min(s[k]);
            hi[k] = hi[k].max(s[k]);
        }
    }
    let pi = std::f64::consts::PI;
    assert!(
        lo[0] >= -pi && hi[0] < pi && lo[0] < -pi + 0.01 && hi[0] > pi - 0.01,
        "{lo:?} {hi:?}"
    );
    assert!(
        lo[1] >= -1.0 && hi[1] < 1.0 && lo[1] < -0.99 && hi[1] > 0.99,
        "{lo:?} {hi:?}"
    );
}

#[test]
fn reacher_resets_follow_the_reference_distributions() {
    let mut env = Reacher::new(ReacherOptions::default()).unwrap();
    env.reset(Some(3)).unwrap();
    let n = 20_000;
    let (mut q_max, mut qd_max, mut goal_max): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut goal_coord_max: f64 = 0.0;
    let mut inside_disc = 0;
    let mut sum = [0.0; 2];
    for _ in 0..n {
        let obs = env.reset(None).unwrap();
        let q = env.simulation().q();
        let qd = env.simulation().qd();
        let g = env.target();
        q_max = q_max.max(q[0].abs()).max(q[1].abs());
        qd_max = qd_max.max(qd[0].abs()).max(qd[1].abs());
        goal_max = goal_max.max(g[0].hypot(g[1]));
        goal_coord_max = goal_coord_max.max(g[0].abs()).max(g[1].abs());
        if g[0].hypot(g[1]) < 0.1 {
            inside_disc += 1;
        }
        sum[0] += g[0];
        sum[1] += g[1];
        // Observation layout: target at 4..6, fingertip - target at 8..10.
        assert_eq!([obs[4], obs[5]], g);
        let tip = env.fingertip();
        assert!((obs[8] - (tip[0] - g[0])).abs() < 1e-12);
    }
    // q ~ U(-0.1, 0.1) (set in f32 by the multibody), qd ~ U(-0.005, 0.005).
    assert!(q_max <= 0.1 + 1e-6 && q_max > 0.099, "{q_max}");
    assert!(qd_max <= 0.005 + 1e-8 && qd_max > 0.00499, "{qd_max}");
    // Rejection rule: norm < 0.2, uniform over the disc: a quarter of goals within radius 0.1.
    assert!(goal_max < 0.2 && goal_max > 0.199, "{goal_max}");
    assert!(goal_coord_max > 0.199, "{goal_coord_max}");
    let frac = inside_disc as f64 / n as f64;
    assert!((frac - 0.25).abs() < 0.015, "fraction within 0.1: {frac}");
    assert!(sum[0].abs() / (n as f64) < 0.005 && sum[1].abs() / (n as f64) < 0.005);
}

#[test]
fn bad_actions_are_rejected_and_out_of_bound_actions_clip() {
    let mut env = Reacher::new(ReacherOptions::default()).unwrap();
    env.reset(Some(0)).unwrap();
    let before = env.simulation().q();
    assert!(matches!(
        env.step(&[0.1]),
        Err(EnvError::ActionLength {
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        env.step(&[f64::NAN, 0.0]),
        Err(EnvError::ActionNotFinite { index: 0, .. })
    ));
    assert!(env.step(&[0.0, f64::NEG_INFINITY]).is_err());
    assert_eq!(env.simulation().q(), before);
    // Beyond the bounds the torque clips, but the control cost uses the raw action.
    let mut twin = Reacher::new(ReacherOptions::default()).unwrap();
    twin.reset(Some(0)).unwrap();
    let big = env.step(&[3.0, -2.0]).unwrap();
    let clipped = twin.step(&[1.0, -1.0]).unwrap();
    assert_eq!(big.obs, clipped.obs);
    assert_eq!(big.terms[1], -13.0);
    assert_eq!(clipped.terms[1], -2.0);

    let mut p = Pendulum::new();
    p.reset(Some(0)).unwrap();
    let mut q = p.clone();
    let a = p.step(&[5.0]).unwrap();
    let b = q.step(&[2.0]).unwrap();
    assert_eq!(a.obs, b.obs);
    assert!(p.step(&[]).is_err());
}

#[test]
fn unknown_env_name_is_an_error() {
    let e = lookup("cartpole").unwrap_err();
    assert!(e.to_string().contains("cartpole"), "{e}");
    assert!(
        e.to_string().contains("reach-arm7"),
        "lists the known ids: {e}"
    );
    assert_eq!(lookup("Reacher-v5").unwrap().id, "reacher");
    assert_eq!(lookup("PENDULUM").unwrap().id, "pendulum");
}

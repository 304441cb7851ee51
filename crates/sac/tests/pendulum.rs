//! The Pendulum presets solve Pendulum-v1: deterministic evaluation mean of at least -200 over
//! 10 episodes within the preset's step budget, seed 0, for `sac` (about 20 s on two cores)
//! and for `sac-v` as shipped (fixed temperature and reward scale; about 40 s).

use std::ops::ControlFlow;

use sacsim_envs::EnvConfig;
use sacsim_sac::{Callback, EvalResult, RunConfig, SacConfig, Trainer, Variant};

struct Evals(Vec<(u64, f64)>);

impl Callback for Evals {
    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        self.0.push((r.step, r.mean()));
        ControlFlow::Continue(())
    }
}

#[test]
fn pendulum_preset_solves_pendulum() {
    solves(SacConfig::preset_of("pendulum", Variant::Sac).unwrap());
}

#[test]
fn pendulum_sac_v_preset_solves_pendulum() {
    let config = SacConfig::preset_of("pendulum", Variant::SacV).unwrap();
    assert!(!config.autotune && config.reward_scale > 1.0);
    solves(config);
}

fn solves(config: SacConfig) {
    assert_eq!(config.seed, 0);
    assert_eq!(config.eval_episodes, 10);
    let budget = config.total_steps;
    let mut trainer = Trainer::new(
        RunConfig {
            env: EnvConfig::id("pendulum"),
            sac: config,
        },
        2,
    )
    .unwrap();
    let mut evals = Evals(Vec::new());
    trainer.run(u64::MAX, &mut evals).unwrap();
    assert_eq!(trainer.env_steps(), budget);
    eprintln!("pendulum evals: {:?}", evals.0);
    let (_, last) = *evals.0.last().unwrap();
    assert!(last >= -200.0, "final deterministic eval {last}");
    // It stays solved over the last quarter of training.
    let late: Vec<f64> = evals
        .0
        .iter()
        .filter(|(s, _)| *s >= budget * 3 / 4)
        .map(|e| e.1)
        .collect();
    assert!(late.iter().all(|&r| r >= -200.0), "late evals {late:?}");
    let fresh = trainer.evaluate(10).unwrap();
    assert!(fresh.mean() >= -200.0);
}

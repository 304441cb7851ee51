//! Steps one environment N times; run under `valgrind --tool=callgrind` with two values of N to
//! get instructions per env step (the difference divided by the difference in N):
//!
//! ```sh
//! cargo build --release -p sacsim-envs --example step_count
//! valgrind --tool=callgrind target/release/examples/step_count reacher 1000
//! valgrind --tool=callgrind target/release/examples/step_count reacher 3000
//! ```
//!
//! A third argument sets the env's substeps (`push-arm7 1000 1`); without it the env keeps its own.

use sacsim_envs::{EnvParams, make};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = args.get(1).map_or("pendulum", |s| s.as_str());
    let steps: usize = args.get(2).map_or(1000, |s| s.parse().expect("step count"));
    let mut params = EnvParams::new();
    if let Some(substeps) = args.get(3) {
        let n: i64 = substeps.parse().expect("substeps");
        params.insert("substeps".into(), toml::Value::Integer(n));
    }
    let mut env = make(kind, &params).expect("env");
    let dim = env.action_space().dim();
    let mut obs = vec![0.0; env.observation_space().dim()];
    let mut terms = vec![0.0; env.reward_terms().len()];
    env.reset_into(Some(0), &mut obs).expect("reset");
    let mut action = vec![0.0; dim];
    let mut total = 0.0;
    for t in 0..steps {
        for (j, a) in action.iter_mut().enumerate() {
            *a = ((t * 7 + j * 3) as f64 * 0.1).sin();
        }
        let info = env
            .step_into(&action, &mut obs, &mut terms)
            .expect("valid action");
        total += info.reward;
        if info.truncated {
            env.reset_into(None, &mut obs).expect("reset");
        }
    }
    println!("{kind}: {steps} steps, return sum {total:.3}");
}

//! How push-arm7's physics moves with its substeps: the tool's path under the same actions, and
//! the cube left alone on the table, at 1, 2, 4 and 8 substeps of its 0.02 s physics step, each
//! against 8 substeps (the finest). `docs/bench/push_substeps.txt` is its output:
//!
//! ```sh
//! cargo run --release -p sacsim-envs --example push_substeps
//! ```

use sacsim_envs::{EnvParams, make, spec};

const EPISODES: u64 = 20;

/// One list of numbers of push-arm7's resolved spec (`home`, `target_min`, `target_max`).
fn spec_list(params: &EnvParams, key: &str) -> Vec<f64> {
    let physics = spec("push-arm7", params).expect("push-arm7").physics;
    let list = physics.get(key).and_then(|v| v.as_array());
    let list = list.unwrap_or_else(|| panic!("push-arm7 resolves no list `{key}`"));
    list.iter()
        .map(|v| v.as_float().unwrap_or_else(|| panic!("`{key}` holds {v}")))
        .collect()
}

/// The tool's position after every env step of `EPISODES` episodes of smooth pseudo-random
/// actions, and the cube's position after every step of an episode whose arm holds still.
fn run(substeps: i64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut params = EnvParams::new();
    params.insert("substeps".into(), toml::Value::Integer(substeps));
    // 10 s with the arm held: 250 env steps of 0.04 s.
    params.insert("max_episode_steps".into(), toml::Value::Integer(250));
    let mut env = make("push-arm7", &params).expect("push-arm7");
    let dim = env.action_space().dim();
    let k = 3 * dim;
    let mut obs = vec![0.0; env.observation_space().dim()];
    let mut terms = vec![0.0; env.reward_terms().len()];
    let mut tool = Vec::new();
    for seed in 0..EPISODES {
        env.reset_into(Some(seed), &mut obs).expect("reset");
        for t in 0..50 {
            let action: Vec<f64> = (0..dim)
                .map(|j| ((t * 7 + j * 3 + seed as usize * 11) as f64 * 0.1).sin())
                .collect();
            env.step_into(&action, &mut obs, &mut terms).expect("step");
            tool.push([obs[k], obs[k + 1], obs[k + 2]]);
        }
    }
    // The arm held at home, its servos' targets the home pose (reset adds noise to the start
    // only): the action that push-arm7's target box maps onto home.
    env.reset_into(Some(0), &mut obs).expect("reset");
    let mut cube = vec![[obs[k + 9], obs[k + 10], obs[k + 11]]];
    let (lo, hi) = (
        spec_list(&params, "target_min"),
        spec_list(&params, "target_max"),
    );
    let hold: Vec<f64> = spec_list(&params, "home")
        .iter()
        .zip(lo.iter().zip(&hi))
        .map(|(h, (lo, hi))| 2.0 * (h - lo) / (hi - lo) - 1.0)
        .collect();
    for _ in 0..250 {
        env.step_into(&hold, &mut obs, &mut terms).expect("step");
        cube.push([obs[k + 9], obs[k + 10], obs[k + 11]]);
    }
    (tool, cube)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn main() {
    let (fine_tool, _) = run(8);
    println!(
        "# push-arm7 (dt 0.02, action_repeat 2), {EPISODES} episodes of 50 steps of smooth actions; the tool's distance from its path at 8 substeps, and the cube's drift over 10 s with the arm held"
    );
    println!("substeps  tool mean (mm)  tool max (mm)  cube drift 10 s (mm)  cube z change (mm)");
    for substeps in [1, 2, 4, 8] {
        let (tool, cube) = run(substeps);
        let errors: Vec<f64> = tool
            .iter()
            .zip(&fine_tool)
            .map(|(a, b)| dist(*a, *b) * 1e3)
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let max = errors.iter().cloned().fold(0.0, f64::max);
        let (first, last) = (cube[0], cube[cube.len() - 1]);
        let drift = ((last[0] - first[0]).powi(2) + (last[1] - first[1]).powi(2)).sqrt() * 1e3;
        println!(
            "{substeps:>8}  {mean:>14.3}  {max:>13.3}  {drift:>20.4}  {:>18.4}",
            (last[2] - first[2]) * 1e3
        );
    }
}

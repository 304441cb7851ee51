//! Runs SAC updates in a loop on a fixed random minibatch, for profilers (`perf record`,
//! `valgrind --tool=callgrind`): `cargo run --profile profiling -p sacsim-sac --example
//! update_loop -- [updates] [threads] [hidden] [obs_dim] [act_dim]`. With `--features
//! phase-timing` it prints the wall-clock time per phase of the update.

use std::sync::Arc;

use sacsim_envs::WorkerPool;
use sacsim_sac::{Agent, Batch, SacConfig};

fn main() {
    let arg = |i: usize, default: usize| {
        std::env::args()
            .nth(i)
            .and_then(|a| a.parse().ok())
            .unwrap_or(default)
    };
    let (updates, threads, hidden, od, ad) =
        (arg(1, 500), arg(2, 2), arg(3, 256), arg(4, 10), arg(5, 2));
    let mut config = SacConfig::preset_of("reacher", sacsim_sac::Variant::Sac).unwrap();
    config.hidden = vec![hidden, hidden];
    config.batch_size = 256;
    let mut agent = Agent::new(&config, od, ad, Arc::new(WorkerPool::new(threads)));
    let batch = Batch::uniform_random(256, od, ad, 1);
    for _ in 0..10 {
        agent.update(&batch);
    }
    sacsim_sac::phases::reset();
    let start = std::time::Instant::now();
    for _ in 0..updates {
        agent.update(&batch);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / updates as f64;
    if let Some(phases) = sacsim_sac::phases::totals() {
        let total: f64 = phases.iter().map(|p| p.1).sum();
        for (name, secs) in phases {
            println!(
                "  {name:<28} {:7.3} ms  {:5.1}%",
                secs * 1e3 / updates as f64,
                100.0 * secs / total
            );
        }
    }
    // Equal digests mean bit-identical training.
    let h = agent.parameter_digest();
    println!(
        "{updates} updates, {threads} threads, {hidden}x{hidden}: {ms:.3} ms per update; weights fnv1a {h:016x}"
    );
}

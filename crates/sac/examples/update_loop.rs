//! Runs SAC updates in a loop on a fixed random minibatch, for profilers (`perf record`,
//! `valgrind --tool=callgrind`): `cargo run --profile profiling -p sacsim-sac --example
//! update_loop -- [updates] [threads] [hidden] [obs_dim] [act_dim]`.

use std::sync::Arc;

use sacsim_envs::{EnvKind, WorkerPool};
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
    let mut config = SacConfig::preset(EnvKind::Reacher);
    config.hidden = vec![hidden, hidden];
    config.batch_size = 256;
    let mut agent = Agent::new(&config, od, ad, Arc::new(WorkerPool::new(threads)));
    let mut batch = Batch::new(256, od, ad);
    let mut rng = sacsim_envs::rng_from_seed(1);
    for v in batch
        .obs
        .iter_mut()
        .chain(batch.next_obs.iter_mut())
        .chain(batch.action.iter_mut())
        .chain(batch.reward.iter_mut())
    {
        *v = sacsim_envs::uniform(&mut rng, -1.0, 1.0) as f32;
    }
    let start = std::time::Instant::now();
    for _ in 0..updates {
        agent.update(&batch);
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / updates as f64;
    // FNV-1a of every weight's bits: equal hashes mean bit-identical training.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for net in agent.networks() {
        for p in &net.params {
            for b in p.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    println!(
        "{updates} updates, {threads} threads, {hidden}x{hidden}: {ms:.3} ms per update; weights fnv1a {h:016x}"
    );
}

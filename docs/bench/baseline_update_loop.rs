//! The update loop for c99681d, the code before the update-speed work (copy it into that
//! commit's crates/sac/examples/ and build it there): ms per update on a fixed minibatch.
use std::sync::Arc;
use sacsim_envs::{EnvKind, WorkerPool};
use sacsim_sac::{Agent, Batch, SacConfig};
fn main() {
    let arg = |i: usize, d: usize| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (updates, threads, hidden, od, ad) = (arg(1, 500), arg(2, 2), arg(3, 256), arg(4, 10), arg(5, 2));
    let mut config = SacConfig::preset(EnvKind::Reacher);
    config.hidden = vec![hidden, hidden];
    config.batch_size = 256;
    let mut agent = Agent::new(&config, od, ad, Arc::new(WorkerPool::new(threads)));
    let mut batch = Batch::new(256, od, ad);
    let mut s: u64 = 1;
    let mut r = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0 };
    for v in batch.obs.iter_mut().chain(batch.action.iter_mut()).chain(batch.reward.iter_mut()).chain(batch.next_obs.iter_mut()) { *v = r(); }
    for _ in 0..20 { agent.update(&batch); }
    let start = std::time::Instant::now();
    for _ in 0..updates { agent.update(&batch); }
    let ms = start.elapsed().as_secs_f64() * 1e3 / updates as f64;
    println!("baseline {updates} updates, {threads} threads, {hidden}x{hidden}: {ms:.3} ms per update");
}

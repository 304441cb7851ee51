use sacsim_sac::*;
use std::sync::Arc;
fn main() {
    for (od, ad) in [(3usize, 1usize), (10, 2)] {
        for threads in [1usize, 2] {
            let mut c = SacConfig::preset(sacsim_envs::EnvKind::Reacher);
            c.hidden = vec![256, 256];
            let pool = Arc::new(sacsim_envs::WorkerPool::new(threads));
            let mut agent = Agent::new(&c, od, ad, pool);
            let mut b = Batch::new(256, od, ad);
            let mut rng = sacsim_envs::rng_from_seed(1);
            for v in b
                .obs
                .iter_mut()
                .chain(b.next_obs.iter_mut())
                .chain(b.action.iter_mut())
                .chain(b.reward.iter_mut())
            {
                *v = sacsim_envs::uniform(&mut rng, -1.0, 1.0) as f32;
            }
            for _ in 0..20 {
                agent.update(&b);
            }
            let mut times = vec![];
            for _ in 0..7 {
                let t = std::time::Instant::now();
                for _ in 0..20 {
                    agent.update(&b);
                }
                times.push(t.elapsed().as_secs_f64() / 20.0 * 1e3);
            }
            times.sort_by(|a, b| a.partial_cmp(b).unwrap());
            println!(
                "obs {od} act {ad} threads {threads}: median {:.2} ms/update (min {:.2})",
                times[3], times[0]
            );
        }
    }
}

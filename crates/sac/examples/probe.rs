use sacsim_sac::*;
use std::ops::ControlFlow;
struct P(Vec<i64>);
impl Callback for P {
    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        self.0.push(r.mean() as i64);
        ControlFlow::Continue(())
    }
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: Vec<u64> = args[1].split(',').map(|s| s.parse().unwrap()).collect();
    for seed in seeds {
        let mut c = SacConfig::preset(sacsim_envs::EnvKind::Pendulum);
        c.seed = seed;
        for kv in &args[2..] {
            let (k, v) = kv.split_once('=').unwrap();
            c.set(k, v).unwrap();
        }
        let t0 = std::time::Instant::now();
        let mut t = Trainer::new(c, 1).unwrap();
        let mut p = P(vec![]);
        t.run(u64::MAX, &mut p).unwrap();
        let cfg = t.config().clone();
        let mut venv = sacsim_envs::VecEnv::new(make_config_envs(&cfg, 100).unwrap(), 1).unwrap();
        let space = venv.env(0).action_space().clone();
        let r = evaluate_policy(
            t.agent_mut(),
            &mut venv,
            100,
            12345,
            0,
            &space.low,
            &space.high,
        );
        let mut rs = r.returns.clone();
        rs.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "seed {seed}: {:?} {:.0}s  eval100 mean {:.1} worst {:.0} {:.0} {:.0}",
            p.0,
            t0.elapsed().as_secs_f64(),
            r.mean(),
            rs[0],
            rs[1],
            rs[2]
        );
    }
}

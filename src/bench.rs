//! `sacsim bench envs|sac|learn`. Figures are medians over `--repeats` timed runs.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use sacsim_envs::{EnvConfig, VecEnv, WorkerPool};
use sacsim_sac::{
    Agent, Batch, Callback, EvalResult, RunConfig, SacConfig, Trainer, evaluate_policy, gemm_gflops,
};
use serde_json::json;

use crate::cli::{BenchArgs, BenchWhat, parse_seeds};

/// The file `bench learn --save-runs` writes beside each kept run: its final evaluation and curve.
pub const BENCH_LEARN_RECORD: &str = "bench_learn.json";

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `f(iterations)` so that one timed repeat takes at least `min_secs`; returns the median
/// of `repeats` rates in units per second, where one iteration is `units` units.
fn rate(repeats: usize, units: f64, min_secs: f64, mut f: impl FnMut(u64)) -> f64 {
    let mut iters = 1u64;
    loop {
        let t = Instant::now();
        f(iters);
        if t.elapsed().as_secs_f64() >= min_secs / 4.0 {
            let per = t.elapsed().as_secs_f64() / iters as f64;
            iters = ((min_secs / per).ceil() as u64).max(1);
            break;
        }
        iters *= 4;
    }
    let rates = (0..repeats.max(1))
        .map(|_| {
            let t = Instant::now();
            f(iters);
            units * iters as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    median(rates)
}

fn actions(n: usize, ad: usize, low: &[f64], high: &[f64]) -> Vec<f64> {
    (0..n * ad)
        .map(|k| {
            let j = k % ad;
            let u = ((k as f64) * 0.618_033_988_7).fract();
            low[j] + u * (high[j] - low[j])
        })
        .collect()
}

/// Steps per second of one environment stepped directly (no vectorisation), with a fixed
/// spread of actions, resetting at episode ends; the median of `repeats`.
fn single_env_rate(e: &mut dyn sacsim_envs::Env, repeats: usize) -> f64 {
    let space = e.action_space().clone();
    let acts = actions(997, space.dim(), &space.low, &space.high);
    let (od, nt) = (e.observation_space().dim(), e.reward_terms().len());
    let (mut obs, mut terms) = (vec![0.0; od], vec![0.0; nt]);
    e.reset_into(Some(0), &mut obs).expect("the env resets");
    let mut k = 0usize;
    rate(repeats, 1.0, 0.3, |iters| {
        for _ in 0..iters {
            let a = &acts[(k % 997) * space.dim()..(k % 997 + 1) * space.dim()];
            k += 1;
            let info = e.step_into(a, &mut obs, &mut terms).expect("valid action");
            if info.truncated || info.terminated {
                e.reset_into(None, &mut obs).expect("the env resets");
            }
        }
    })
}

/// The env configs a bench runs on: `--env-file`, `--env`, or (`all`) every registered env;
/// `--set env.KEY=VALUE` and (for reacher) `--substeps` set parameters.
fn bench_env_configs(args: &BenchArgs, all: bool) -> Result<Vec<EnvConfig>> {
    let mut configs = match (&args.env_file, &args.env) {
        (Some(f), _) => vec![crate::cli::env_file_config(f, "--env-file")?],
        (None, Some(id)) => vec![EnvConfig::id(
            sacsim_envs::lookup(id)
                .with_context(|| format!("--env {id}"))?
                .id,
        )],
        (None, None) if all => sacsim_envs::registrations()
            .into_iter()
            .map(|r| EnvConfig::id(r.id))
            .collect(),
        (None, None) => vec![EnvConfig::id("pendulum")],
    };
    let (env_sets, _) = crate::cli::split_sets(&args.set)?;
    for c in &mut configs {
        for (k, v) in &env_sets {
            c.params.insert(k.clone(), crate::cli::toml_value(v));
        }
        // `--substeps` goes to every env that takes a `substeps` parameter.
        if let Some(n) = args.substeps
            && c.spec()?.physics.contains_key("substeps")
        {
            c.params
                .insert("substeps".into(), toml::Value::Integer(n as i64));
        }
    }
    Ok(configs)
}

fn bench_envs(args: &BenchArgs) -> Result<()> {
    let configs = bench_env_configs(args, true)?;
    if !args.json {
        println!(
            "{:<14} {:>9} {:>8} {:>16}",
            "env", "num_envs", "threads", "env-steps/s"
        );
    }
    let print = |env: &str, mode: &str, n: usize, threads: usize, sps: f64| {
        if args.json {
            println!(
                "{}",
                json!({"env": env, "mode": mode, "num_envs": n, "threads": threads, "steps_per_sec": sps})
            );
        } else {
            let label = if mode == "single" {
                "single".to_string()
            } else {
                n.to_string()
            };
            println!("{env:<14} {label:>9} {threads:>8} {sps:>16.0}");
        }
    };
    for config in configs {
        let spec = config.spec()?;
        let env = spec.id.as_str();
        // One environment, stepped directly.
        let mut e = spec.make()?;
        let space = e.action_space().clone();
        let sps = single_env_rate(e.as_mut(), args.repeats);
        print(env, "single", 1, 1, sps);
        for n in [1usize, 16, 64, 256] {
            for threads in [1usize, 2] {
                let mut venv = spec.make_vec(n, threads)?;
                venv.reset(0)?;
                let acts = actions(n, space.dim(), &space.low, &space.high);
                let sps = rate(args.repeats, n as f64, 0.3, |iters| {
                    for _ in 0..iters {
                        venv.step(&acts).expect("valid actions");
                    }
                });
                print(env, "vec", n, threads, sps);
            }
        }
    }
    Ok(())
}

/// Multiply-adds of one forward pass of an MLP of `sizes` on `batch` rows.
fn forward_macs(sizes: &[usize], batch: usize) -> f64 {
    sizes.windows(2).map(|w| (w[0] * w[1]) as f64).sum::<f64>() * batch as f64
}

/// FLOPs of one twin-Q SAC update, counted from the shapes: the actor's forward on `s'` and
/// `s`, its weight gradient and its input-side backward (all layers but the first); per critic,
/// the target forward, the forward, weight gradient and backward of the regression (no input
/// gradient of the first layer), the forward on the policy's actions and the input gradient of
/// the actor loss through every layer.
fn sac_update_flops(od: usize, ad: usize, hidden: &[usize], batch: usize) -> f64 {
    let sizes = |input: usize, output: usize| -> Vec<usize> {
        std::iter::once(input)
            .chain(hidden.iter().copied())
            .chain(std::iter::once(output))
            .collect()
    };
    let (actor, critic) = (sizes(od, 2 * ad), sizes(od + ad, 1));
    let (fa, fc) = (forward_macs(&actor, batch), forward_macs(&critic, batch));
    let first = |s: &[usize]| (s[0] * s[1] * batch) as f64;
    let actor_macs = 4.0 * fa - first(&actor);
    let critic_macs = 2.0 * (6.0 * fc - first(&critic));
    2.0 * (actor_macs + critic_macs)
}

fn bench_sac(args: &BenchArgs) -> Result<()> {
    let gflops = gemm_gflops(256, args.repeats.max(3));
    if !args.json {
        println!(
            "single-thread GEMM 256x256x256: {gflops:.1} GFLOP/s (the floor below is the update's FLOPs at this rate on every thread)"
        );
        println!(
            "{:<9} {:>8} {:>6} {:>8} {:>11} {:>13} {:>9} {:>9}",
            "env",
            "threads",
            "batch",
            "hidden",
            "ms/update",
            "GFLOP/update",
            "floor ms",
            "of floor"
        );
    }
    for hidden in [256usize, 128] {
        for (env, od, ad) in [("pendulum", 3usize, 1usize), ("reacher", 10, 2)] {
            for threads in [1usize, 2] {
                let mut config = SacConfig {
                    hidden: vec![hidden, hidden],
                    ..SacConfig::default()
                };
                config.hidden = vec![hidden, hidden];
                config.batch_size = 256;
                let pool = Arc::new(WorkerPool::new(threads));
                let mut agent = Agent::new(&config, od, ad, pool);
                let batch = Batch::uniform_random(256, od, ad, 1);
                for _ in 0..10 {
                    agent.update(&batch);
                }
                let ups = rate(args.repeats, 1.0, 0.5, |iters| {
                    for _ in 0..iters {
                        agent.update(&batch);
                    }
                });
                let ms = 1e3 / ups;
                let flops = sac_update_flops(od, ad, &config.hidden, 256);
                let floor_ms = flops / (threads as f64 * gflops * 1e9) * 1e3;
                let label = format!("{hidden}x{hidden}");
                if args.json {
                    println!(
                        "{}",
                        json!({"env": env, "threads": threads, "batch": 256, "hidden": [hidden, hidden],
                            "ms_per_update": ms, "gflop_per_update": flops / 1e9, "floor_ms": floor_ms,
                            "fraction_of_floor": floor_ms / ms, "gemm_gflops": gflops})
                    );
                } else {
                    println!(
                        "{:<9} {:>8} {:>6} {:>8} {:>11.2} {:>13.3} {:>9.2} {:>8.0}%",
                        env,
                        threads,
                        256,
                        label,
                        ms,
                        flops / 1e9,
                        floor_ms,
                        100.0 * floor_ms / ms
                    );
                }
            }
        }
    }
    Ok(())
}

struct Curve {
    start: Instant,
    /// `(step, mean return, seconds, success rate)` of every evaluation.
    points: Vec<(u64, f64, f64, Option<f64>)>,
}

impl Callback for Curve {
    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        self.points.push((
            r.step,
            r.mean(),
            self.start.elapsed().as_secs_f64(),
            r.success_rate(),
        ));
        ControlFlow::Continue(())
    }
}

fn bench_learn(args: &BenchArgs) -> Result<()> {
    let env = bench_env_configs(args, false)?.remove(0);
    let spec = env.spec()?;
    let id = spec.id.clone();
    // Tasks with a success criterion are judged on the success rate, others on the return.
    let by_success = spec.success_threshold.is_some() && args.threshold.is_none();
    let threshold = match (args.threshold, spec.reward_threshold) {
        (Some(t), _) => t,
        (None, Some(t)) => t,
        (None, None) if by_success => f64::NAN,
        (None, None) => {
            bail!("env '{id}' has no reward threshold and no success criterion: pass --threshold")
        }
    };
    let target = args.success_rate;
    let met = |mean: f64, success: Option<f64>| {
        if by_success {
            success.is_some_and(|s| s >= target)
        } else {
            mean >= threshold
        }
    };
    let criterion = if by_success {
        format!(
            "success rate of the final policy over {} episodes >= {:.0}%",
            args.final_episodes,
            100.0 * target
        )
    } else {
        format!(
            "mean return of the final policy over {} episodes >= {threshold}",
            args.final_episodes
        )
    };
    let seeds = parse_seeds(&args.seeds)?;
    if seeds.is_empty() {
        bail!("--seeds {}: no seeds", args.seeds);
    }
    if args.final_episodes == 0 {
        bail!("--final-episodes 0: expected at least 1");
    }
    let save_dir = |seed: u64| {
        args.save_runs
            .as_ref()
            .map(|d| d.join(format!("seed-{seed}")))
    };
    for &seed in &seeds {
        // Refused before any training: an existing folder is never touched.
        if let Some(dir) = save_dir(seed).filter(|d| d.exists()) {
            bail!(
                "--save-runs: {} exists; nothing was touched (choose another DIR or move it)",
                dir.display()
            );
        }
    }
    let mut finals = Vec::new();
    let mut times = Vec::new();
    let mut walls = Vec::new();
    let mut solved = 0;
    let mut solved_10 = 0;
    for &seed in &seeds {
        let variant = sacsim_sac::variant_override(args.set.iter().map(String::as_str))?
            .unwrap_or(sacsim_sac::Variant::Sac);
        let mut config = SacConfig::preset_for(&spec, variant)?;
        config.seed = seed;
        for kv in &args.set {
            let (k, v) = kv
                .split_once('=')
                .with_context(|| format!("--set {kv}: expected KEY=VALUE"))?;
            if k.trim().starts_with("env.") {
                continue;
            }
            config.set(k.trim(), v.trim())?;
        }
        config.validate()?;
        let start = Instant::now();
        let mut trainer = Trainer::new(
            RunConfig {
                env: env.clone(),
                sac: config.clone(),
            },
            args.threads,
        )?;
        let mut curve = Curve {
            start,
            points: Vec::new(),
        };
        trainer.run(u64::MAX, &mut curve)?;
        let total = start.elapsed().as_secs_f64();
        walls.push(total);
        if let Some(dir) = save_dir(seed) {
            sacsim_sac::run_folder::create(&dir, false)
                .with_context(|| format!("--save-runs {}", dir.display()))?;
            let resolved = trainer
                .run_config()
                .context("a trainer built from a run config")?;
            sacsim_sac::run_folder::write_atomic(
                &dir.join(sacsim_sac::run_folder::CONFIG),
                resolved.to_toml().as_bytes(),
            )?;
            sacsim_sac::run_folder::write_env_record(&dir, &spec)?;
            trainer.save_checkpoint(&dir)?;
        }
        let first = curve.points.iter().find(|p| met(p.1, p.3)).copied();
        let last = curve.points.last().copied();
        // A larger independent evaluation of the final policy.
        let n = args.final_episodes;
        let mut venv = VecEnv::new(spec.make_many(n)?, args.threads)?;
        let steps_done = trainer.env_steps();
        let (low, high) = {
            let (l, h) = trainer.action_bounds();
            (l.to_vec(), h.to_vec())
        };
        let big = evaluate_policy(
            trainer.agent_mut(),
            &mut venv,
            n,
            sacsim_envs::derive_seed(seed, 99),
            steps_done,
            &low,
            &high,
        )?;
        let rate = big.success_rate();
        let final_dist = big.final_term_mean("reward_dist").map(|d| -d);
        // The criterion: the final policy over fresh episodes. The last 10-episode evaluation
        // during training is printed beside it (it is noisier).
        let passed = met(big.mean(), rate);
        let last_met = last.is_some_and(|p| met(p.1, p.3));
        solved += passed as usize;
        solved_10 += last_met as usize;
        finals.push(if by_success {
            rate.unwrap_or(0.0)
        } else {
            big.mean()
        });
        if let Some(f) = first {
            times.push(f.2);
        }
        let record = json!({
            "env": id, "seed": seed, "criterion": criterion, "solved": passed,
            "threshold": if by_success { None } else { Some(threshold) },
            "success_target": if by_success { Some(target) } else { None },
            "final_eval_return": big.mean(), "final_success_rate": rate,
            "final_mean_distance": final_dist, "final_episodes": n,
            "final_eval_seed": sacsim_envs::derive_seed(seed, 99),
            "last_eval_10": last.map(|p| p.1), "last_eval_10_success": last.and_then(|p| p.3),
            "first_step_meeting_criterion": first.map(|f| f.0),
            "seconds_to_criterion": first.map(|f| f.2),
            "seconds_total": total, "env_steps": steps_done,
            "curve": curve.points.iter().map(|p| json!([p.0, p.1, p.3])).collect::<Vec<_>>(),
        });
        if let Some(dir) = save_dir(seed) {
            // The final evaluation beside the run it judged, so a kept run carries its figure.
            let mut text = serde_json::to_string_pretty(&record)?;
            text.push('\n');
            sacsim_sac::run_folder::write_atomic(&dir.join(BENCH_LEARN_RECORD), text.as_bytes())?;
        }
        if args.json {
            println!("{record}");
        } else {
            let mut outcome = Vec::new();
            if let Some(r) = rate {
                outcome.push(format!("success {:.1}%", 100.0 * r));
            }
            if let Some(d) = final_dist {
                outcome.push(format!("mean final distance {d:.4} m"));
            }
            outcome.push(format!("mean return {:.2}", big.mean()));
            let outcome = outcome.join(", ");
            println!(
                "seed {seed}: {} (final policy over {n} episodes: {outcome}); first 10-episode eval meeting it: {}; total {total:.1}s for {steps_done} steps",
                if passed { "SOLVED" } else { "NOT SOLVED" },
                first.map_or("none".to_string(), |f| format!(
                    "step {} ({:.1}s)",
                    f.0, f.2
                )),
            );
            let curve_text: Vec<String> = curve
                .points
                .iter()
                .map(|p| match p.3 {
                    Some(sr) => format!("{}:{:.2}/{:.0}%", p.0, p.1, 100.0 * sr),
                    None => format!("{}:{:.2}", p.0, p.1),
                })
                .collect();
            println!("  curve {}", curve_text.join(" "));
        }
    }
    if !args.json {
        println!(
            "{id}: {solved}/{} seeds solved (criterion: {criterion}); {solved_10}/{} by the last 10-episode evaluation; median final {} {}; median time to a first 10-episode eval meeting it {}; median wall time {:.1}s",
            seeds.len(),
            seeds.len(),
            if by_success { "success rate" } else { "return" },
            if by_success {
                format!("{:.1}%", 100.0 * median(finals.clone()))
            } else {
                format!("{:.1}", median(finals.clone()))
            },
            if times.is_empty() {
                "-".to_string()
            } else {
                format!("{:.1}s", median(times.clone()))
            },
            median(walls.clone())
        );
    }
    Ok(())
}

/// Every env that declares a fidelity measure against recorded cases (`--env` picks one), at
/// each setting of its sweep (or `--substeps`): per case the mean and largest error and the
/// return against the reference's, the worst figures of the easy and the hard cases, and the
/// cost of one env step.
fn bench_fidelity(args: &BenchArgs) -> Result<()> {
    let mut measured = 0;
    for registration in sacsim_envs::registrations() {
        let Some(reference) = registration.reference else {
            continue;
        };
        let Some(measure) = reference.fidelity else {
            continue;
        };
        if let Some(id) = &args.env
            && !sacsim_envs::lookup(id)
                .with_context(|| format!("--env {id}"))?
                .id
                .eq(&registration.id)
        {
            continue;
        }
        measured += 1;
        fidelity_of(args, &registration.id, &reference, measure)?;
    }
    if measured == 0 {
        bail!(
            "--env {}: it declares no fidelity measure against recorded cases",
            args.env.as_deref().unwrap_or("")
        );
    }
    Ok(())
}

fn fidelity_of(
    args: &BenchArgs,
    id: &str,
    reference: &sacsim_envs::golden::Reference,
    measure: sacsim_envs::golden::FidelityFn,
) -> Result<()> {
    let (text, source) = match &args.cases {
        Some(path) => (
            std::fs::read_to_string(path)
                .with_context(|| format!("--cases {}: cannot read the file", path.display()))?,
            path.display().to_string(),
        ),
        None => (reference.cases.to_string(), reference.source.to_string()),
    };
    // The physics options are the env's own parameters, passed through.
    let mut params = sacsim_envs::EnvParams::new();
    if let Some(e) = &args.engine {
        params.insert("engine".into(), toml::Value::String(e.clone()));
    }
    let (env_sets, sac_sets) = crate::cli::split_sets(&args.set)?;
    if let Some((k, _)) = sac_sets.first() {
        bail!("--set {k}: `fidelity` takes the env's parameters only, as env.KEY=VALUE");
    }
    for (k, v) in &env_sets {
        params.insert(k.clone(), crate::cli::toml_value(v));
    }
    let settings = match args.substeps {
        Some(0) => bail!("--substeps 0: expected at least 1"),
        Some(n) => vec![n],
        None => (reference.sweep)(&params)?,
    };
    let soft_limit = args.solref.map(|[tc, dr]| sacsim_envs::SoftLimit {
        timeconst: tc,
        dampratio: dr,
        ..sacsim_envs::SoftLimit::default()
    });
    let [easy, hard] = reference.groups;
    for substeps in settings {
        params.insert("substeps".into(), toml::Value::Integer(substeps as i64));
        let (rows, label) =
            measure(&text, &params, soft_limit).with_context(|| format!("--cases {source}"))?;
        if !args.json {
            println!("{id} on {label}, against {source}:");
            println!(
                "case  {:>9}  mean error  max error  return (sacsim vs reference)",
                reference.detail
            );
        }
        // (mean error mm, return error %) worst of the easy and of the hard cases.
        let mut worst = [(0.0f64, 0.0f64); 2];
        let mut count = [0usize; 2];
        for (i, f) in rows.iter().enumerate() {
            let (mean_mm, ret_pct) = (f.mean_error * 1e3, f.relative_return_error() * 100.0);
            let w = &mut worst[f.hard as usize];
            w.0 = w.0.max(mean_mm);
            w.1 = w.1.max(ret_pct);
            count[f.hard as usize] += 1;
            if args.json {
                println!(
                    "{}",
                    json!({"env": id, "physics": label, "substeps": substeps, "case": i, hard: f.hard,
                        "detail": f.detail, "mean_error_m": f.mean_error, "max_error_m": f.max_error,
                        "return": f.episode_return, "reference_return": f.reference_return})
                );
            } else {
                println!(
                    "{i:4}  {:9.2}  {mean_mm:7.2} mm  {:6.2} mm  {:.3} vs {:.3} ({ret_pct:.2}%){}",
                    f.detail,
                    f.max_error * 1e3,
                    f.episode_return,
                    f.reference_return,
                    if f.hard {
                        format!("  {hard}")
                    } else {
                        String::new()
                    }
                );
            }
        }
        let mut env = (reference.env)(&params)?;
        let us = 1e6 / single_env_rate(env.as_mut(), args.repeats);
        if args.json {
            println!(
                "{}",
                json!({"env": id, "physics": label, "substeps": substeps, "solref": args.solref,
                    format!("{easy}_cases"): count[0], format!("{hard}_cases"): count[1],
                    format!("{easy}_worst_mean_mm"): worst[0].0, format!("{easy}_worst_return_pct"): worst[0].1,
                    format!("{hard}_worst_mean_mm"): worst[1].0, format!("{hard}_worst_return_pct"): worst[1].1,
                    "us_per_env_step": us})
            );
        } else {
            println!(
                "substeps {substeps}: {} {easy} cases: worst mean error {:.2} mm, worst return error {:.2}%; {} {hard} cases: worst mean error {:.2} mm, worst return error {:.2}%; {us:.1} us per env step (one env, median of {})",
                count[0], worst[0].0, worst[0].1, count[1], worst[1].0, worst[1].1, args.repeats
            );
        }
    }
    Ok(())
}

pub fn run(args: BenchArgs) -> Result<i32> {
    match args.what {
        BenchWhat::Envs => bench_envs(&args)?,
        BenchWhat::Sac => bench_sac(&args)?,
        BenchWhat::Learn => bench_learn(&args)?,
        BenchWhat::Fidelity => bench_fidelity(&args)?,
    }
    Ok(0)
}

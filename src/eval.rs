//! `sacsim eval`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use sacsim_sac::{EvalResult, Policy, evaluate_with, find_checkpoint};

use crate::cli::EvalArgs;
use crate::run_dir;

/// The checkpoint folder to use: the one saved at `step`, or the newest.
pub fn pick_checkpoint(run: &Path, step: Option<u64>) -> Result<PathBuf> {
    run_dir::read_config(run)?;
    let ck = find_checkpoint(run, step).map_err(|e| match step {
        Some(s) => anyhow::anyhow!("--checkpoint {s}: {e}"),
        None => anyhow::anyhow!("{e}"),
    })?;
    Ok(ck.path)
}

/// Loads a run's policy (on its own, without a trainer) and the env it trained on: by default
/// the copy of its spec and robot files saved with the run (an env spec file's), or the current
/// build's native env, which is refused if its record changed; with `current_env`, the env as
/// the current files define it, with a warning for what changed.
pub fn load_policy(
    run: &Path,
    checkpoint: Option<u64>,
    current_env: bool,
) -> Result<(Policy, sacsim_envs::EnvSpec)> {
    let ck = pick_checkpoint(run, checkpoint)?;
    let policy = Policy::load_checkpoint(&ck)
        .with_context(|| format!("{}: cannot load the checkpoint", run.display()))?;
    let env = match policy.env_config() {
        Some(e) => e.clone(),
        None => run_dir::read_config(run)?.env,
    };
    let saved = run_dir::read_env_record(run)?;
    let from_copy = match (&saved, current_env) {
        (Some(s), false) => s.spec(&env.params)?,
        _ => None,
    };
    let spec = match from_copy {
        Some(spec) => {
            eprintln!(
                "note: on the env saved with the run ({}); --current-env uses the current files",
                run.join(run_dir::ENV_DIR).display()
            );
            spec
        }
        None => {
            let spec = env.spec().with_context(|| {
                format!("{}: cannot build the run's environment", run.display())
            })?;
            if let Some(s) = &saved {
                let changes = s.record.differences(&sacsim_envs::EnvRecord::of(&spec));
                if !changes.is_empty() && !current_env {
                    bail!(
                        "{}: the env changed since the run was trained: {}; pass --current-env to use it anyway",
                        run.display(),
                        changes.join("; ")
                    );
                }
                if !changes.is_empty() {
                    eprintln!(
                        "warning: the env changed since the run was trained: {}",
                        changes.join("; ")
                    );
                }
            }
            spec
        }
    };
    policy.check_fits(&spec)?;
    Ok((policy, spec))
}

/// Loads a run's policy and evaluates it on `episodes` fresh episodes.
pub fn evaluate_run(
    run: &Path,
    checkpoint: Option<u64>,
    episodes: usize,
    seed: u64,
    current_env: bool,
) -> Result<EvalResult> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least 1");
    }
    let (mut policy, spec) = load_policy(run, checkpoint, current_env)?;
    let mut venv = spec.make_vec(episodes, 2)?;
    let (low, high) = {
        let (l, h) = policy.action_bounds();
        (l.to_vec(), h.to_vec())
    };
    let step = policy.step();
    Ok(evaluate_with(
        &mut |obs, rows, out| policy.act_normalized(obs, rows, out),
        &mut venv,
        episodes,
        seed,
        step,
        0,
        &low,
        &high,
    )?)
}

pub fn run(args: EvalArgs) -> Result<i32> {
    let r = evaluate_run(
        &args.run_dir,
        args.checkpoint,
        args.episodes,
        args.seed,
        args.current_env,
    )?;
    let min = r.returns.iter().copied().fold(f64::INFINITY, f64::min);
    let max = r.returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let dist = r.term_mean("reward_dist");
    if args.json {
        let mut obj = serde_json::json!({
            "episodes": r.returns.len(),
            "mean_return": r.mean(),
            "std_return": r.std(),
            "min_return": min,
            "max_return": max,
            "checkpoint_step": r.step,
        });
        if let Some(d) = dist {
            obj["mean_reward_dist"] = serde_json::json!(d);
        }
        if let Some(rate) = r.success_rate() {
            obj["success_rate"] = serde_json::json!(rate);
            obj["mean_final_distance"] =
                serde_json::json!(-r.final_term_mean("reward_dist").unwrap_or(f64::NAN));
        }
        println!("{obj}");
    } else {
        println!("run          {}", args.run_dir.display());
        println!("checkpoint   step {}", r.step);
        println!("episodes     {}", r.returns.len());
        println!("mean return  {:.3}", r.mean());
        println!("std return   {:.3}", r.std());
        println!("min return   {:.3}", min);
        println!("max return   {:.3}", max);
        if let Some(d) = dist {
            println!("reward_dist  {d:.3} (mean per episode)");
        }
        if let Some(rate) = r.success_rate() {
            println!(
                "success      {:.1}% (is_success at the final step)",
                100.0 * rate
            );
            if let Some(d) = r.final_term_mean("reward_dist") {
                println!("final dist   {:.4} m (mean)", -d);
            }
        }
    }
    Ok(0)
}

//! `sacsim eval`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use sacsim_sac::{
    EvalResult, Trainer, evaluate_policy, latest_checkpoint, list_checkpoints, make_config_envs,
};

use crate::cli::EvalArgs;
use crate::run_dir;

/// The checkpoint folder to use: the one saved at `step`, or the newest.
pub fn pick_checkpoint(run: &Path, step: Option<u64>) -> Result<PathBuf> {
    run_dir::read_config(run)?;
    match step {
        Some(s) => {
            let all = list_checkpoints(run);
            match all.iter().find(|c| c.step == s) {
                Some(c) => Ok(c.path.clone()),
                None => bail!(
                    "--checkpoint {s}: {} has no checkpoint at that step (it has: {})",
                    run.display(),
                    if all.is_empty() {
                        "none".to_string()
                    } else {
                        all.iter()
                            .map(|c| c.step.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ),
            }
        }
        None => Ok(latest_checkpoint(run)
            .with_context(|| format!("{}: the run has no complete checkpoint", run.display()))?
            .path),
    }
}

/// Loads a run's policy and evaluates it on `episodes` fresh episodes.
pub fn evaluate_run(
    run: &Path,
    checkpoint: Option<u64>,
    episodes: usize,
    seed: u64,
) -> Result<EvalResult> {
    if episodes == 0 {
        bail!("--episodes 0: expected at least 1");
    }
    let ck = pick_checkpoint(run, checkpoint)?;
    let mut trainer = Trainer::load_for_eval(&ck, 1)
        .with_context(|| format!("{}: cannot load the checkpoint", run.display()))?;
    let config = trainer.config().clone();
    let envs = make_config_envs(&config, episodes)?;
    let space = envs[0].action_space().clone();
    let mut venv = sacsim_envs::VecEnv::new(envs, 2)?;
    let steps_done = trainer.env_steps();
    Ok(evaluate_policy(
        trainer.agent_mut(),
        &mut venv,
        episodes,
        seed,
        steps_done,
        &space.low,
        &space.high,
    )?)
}

pub fn run(args: EvalArgs) -> Result<i32> {
    let r = evaluate_run(&args.run_dir, args.checkpoint, args.episodes, args.seed)?;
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
    }
    Ok(0)
}

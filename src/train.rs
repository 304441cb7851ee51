//! `sacsim train`.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use sacsim_envs::EnvConfig;
use sacsim_sac::{
    EvalResult, LogRow, Run, RunConfig, RunEnd, RunHooks, RunStart, SacConfig, SacError, Variant,
    latest_checkpoint,
};

use crate::cli::{TrainArgs, VariantName, env_file_config, split_sets, toml_value};
use crate::plots;
use crate::progress::Progress;
use crate::run_dir::{self, CONFIG, METRICS};

/// The env and its preset from `--env`/`--env-file`, then `--config`, then the typed flags,
/// then every `--set`.
pub fn resolve_config(args: &TrainArgs) -> Result<RunConfig> {
    let mut file_config = None;
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("--config {}: cannot read the file", path.display()))?;
        let source = path.display().to_string();
        let (file_env, file_variant) = RunConfig::file_choices(&text, &source)
            .with_context(|| format!("--config {}", path.display()))?;
        file_config = Some((text, source, file_env, file_variant));
    }
    let (env_sets, sac_sets) = split_sets(&args.set)?;
    let mut env = match (&args.env_file, &args.env) {
        (Some(f), _) => env_file_config(f, "--env-file")?,
        (None, Some(id)) => {
            let reg = sacsim_envs::lookup(id).with_context(|| format!("--env {id}"))?;
            EnvConfig::id(reg.id)
        }
        (None, None) => match file_config.as_ref().and_then(|f| f.2.clone()) {
            // An env spec file named by the config is relative to the config file, and is kept
            // absolute (with the id inside it) so eval and --resume work from any folder.
            Some(EnvConfig {
                file: Some(file), ..
            }) => {
                let config_path = args.config.as_deref().unwrap_or(Path::new("."));
                let base = config_path.parent().unwrap_or(Path::new("."));
                let joined = if file.is_absolute() {
                    file.clone()
                } else {
                    base.join(&file)
                };
                env_file_config(
                    &joined,
                    &format!("--config {}: [env] file", config_path.display()),
                )?
            }
            Some(env) => env,
            None => EnvConfig::id("pendulum"),
        },
    };
    if let Some((_, source, Some(file_env), _)) = &file_config
        && (args.env.is_some() || args.env_file.is_some())
        && (file_env.id != env.id || file_env.file.is_some() != env.file.is_some())
    {
        bail!(
            "--config {source} is for env {}, but {} {} was given",
            file_env.id,
            if args.env_file.is_some() {
                "--env-file"
            } else {
                "--env"
            },
            env.id
        );
    }
    if let Some((_, _, Some(file_env), _)) = &file_config
        && (file_env.id == env.id || (args.env.is_none() && args.env_file.is_none()))
    {
        env.params.extend(file_env.params.clone());
    }
    for (k, v) in &env_sets {
        env.params.insert(k.clone(), toml_value(v));
    }
    let spec = env.spec().context("the environment")?;
    // The variant picks the preset: --variant, else a --set variant=..., else the file's.
    let variant = match args.variant {
        Some(VariantName::Sac) => Some(Variant::Sac),
        Some(VariantName::SacV) => Some(Variant::SacV),
        None => None,
    }
    .or(sacsim_sac::variant_override(args.set.iter().map(String::as_str)).context("--set")?)
    .or(file_config.as_ref().and_then(|f| f.3))
    .unwrap_or(Variant::Sac);
    let mut config = RunConfig {
        sac: SacConfig::preset_for(&spec, variant)?,
        env,
    };
    if let Some((text, source, _, _)) = &file_config {
        let env_before = config.env.clone();
        config
            .merge_toml(text, source)
            .with_context(|| format!("--config {source}"))?;
        // The env was chosen above (flags over the file); the file's [sac] keys apply.
        config.env = env_before;
    }
    let sac = &mut config.sac;
    if let Some(s) = args.seed {
        sac.seed = s;
    }
    if let Some(s) = args.steps {
        sac.total_steps = s;
    }
    if let Some(n) = args.num_envs {
        sac.num_envs = n;
    }
    for (k, v) in &sac_sets {
        sac.set(k, v).context("--set")?;
    }
    sac.validate()?;
    Ok(config)
}

/// What the command line adds to a run: progress, Rerun streaming, Ctrl-C, plots.
struct CliHooks {
    progress: Progress,
    total: u64,
    interrupted: Arc<AtomicBool>,
    rerun: Option<rerun::RecordingStream>,
}

impl CliHooks {
    fn stream(&self, step: u64, values: &[(&str, f64)]) {
        if let Some(rec) = &self.rerun {
            rec.set_time_sequence("step", step as i64);
            for (path, v) in values {
                if v.is_finite() {
                    let _ = rec.log(*path, &rerun::Scalars::single(*v));
                }
            }
        }
    }
}

impl RunHooks for CliHooks {
    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        self.progress.log(row, self.total);
        self.stream(
            row.step,
            &[
                ("charts/episode_return", row.episode_return),
                ("charts/alpha", row.alpha),
                ("charts/entropy", row.entropy),
                ("charts/env_steps_per_sec", row.env_steps_per_sec),
                ("losses/critic", row.critic_loss),
                ("losses/actor", row.actor_loss),
                ("losses/alpha", row.alpha_loss),
                ("losses/q_mean", row.q_mean),
            ],
        );
        ControlFlow::Continue(())
    }

    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        self.progress.eval(r);
        self.stream(r.step, &[("eval/episode_return", r.mean())]);
        ControlFlow::Continue(())
    }

    fn should_stop(&mut self) -> bool {
        self.interrupted.load(Ordering::Relaxed)
    }

    fn after_save(&mut self, dir: &Path) -> Result<(), SacError> {
        plots::write_all(dir).map_err(|e| SacError::RunFolder(format!("{e:#}")))
    }
}

fn install_ctrl_c() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = Arc::clone(&flag);
    // A second Ctrl-C exits at once; the last complete checkpoint stays loadable.
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(crate::EXIT_INTERRUPTED);
        }
    });
    flag
}

pub fn run(args: TrainArgs) -> Result<i32> {
    if !(1..=sacsim_envs::MAX_THREADS).contains(&args.threads) {
        bail!(
            "--threads {}: expected from 1 to {}",
            args.threads,
            sacsim_envs::MAX_THREADS
        );
    }
    let start = match &args.resume {
        Some(dir) => RunStart::Resume {
            dir: dir.clone(),
            steps: args.steps,
            allow_env_change: args.allow_env_change,
        },
        None => {
            let config = resolve_config(&args)?;
            let dir = args
                .out
                .clone()
                .unwrap_or_else(|| run_dir::default_run_dir(&config));
            RunStart::New {
                config: Box::new(config),
                dir,
                force: args.force,
            }
        }
    };
    let mut run = Run::start(start, args.threads)?;
    for note in &run.notes {
        eprintln!("note: {note}");
    }
    let dir = run.dir.clone();
    let config = run.trainer.config().clone();
    if run.trainer.finished() {
        println!(
            "{}: already trained for {} steps; pass --steps to train longer",
            dir.display(),
            run.trainer.env_steps()
        );
        return Ok(0);
    }
    let rerun = match &args.rerun {
        Some(path) => Some(
            rerun::RecordingStreamBuilder::new("sacsim-train")
                .save(path)
                .with_context(|| {
                    format!("--rerun {}: cannot create the recording", path.display())
                })?,
        ),
        None => None,
    };
    let mut hooks = CliHooks {
        progress: Progress::new(args.quiet, config.total_steps, run.trainer.env_steps()),
        total: config.total_steps,
        interrupted: install_ctrl_c(),
        rerun,
    };
    if !args.quiet {
        let what = match run.resumed_at {
            Some(s) => format!("resuming {} from step {s}", dir.display()),
            None => format!(
                "training {} into {}",
                run.trainer.env_config().map_or("?", |e| e.id.as_str()),
                dir.display()
            ),
        };
        hooks.progress.println(&format!(
            "{what}: {} {} steps, seed {}, {} env copies, {} threads (config: {})",
            config.variant.name(),
            config.total_steps,
            config.seed,
            config.num_envs,
            args.threads,
            dir.join(CONFIG).display()
        ));
    }
    match run.train(&mut hooks) {
        Ok(RunEnd::Finished) => {}
        Ok(RunEnd::Stopped { checkpoint }) => {
            hooks.progress.finish();
            eprintln!(
                "interrupted at step {}: checkpoint saved to {}; continue with: sacsim train --resume {}",
                run.trainer.env_steps(),
                checkpoint.display(),
                dir.display()
            );
            return Ok(crate::EXIT_INTERRUPTED);
        }
        Err(e @ SacError::Diverged { .. }) => {
            hooks.progress.finish();
            let _ = plots::write_all(&dir);
            let last = latest_checkpoint(&dir)
                .map_or("none".to_string(), |c| c.path.display().to_string());
            return Err(anyhow::Error::new(e).context(format!(
                "{}: training stopped; last good checkpoint: {last}",
                dir.display()
            )));
        }
        Err(e) => return Err(e.into()),
    }
    hooks.progress.finish();
    if let Some(rec) = &hooks.rerun {
        let _ = rec.flush_blocking();
    }
    let eval = run.evaluate(config.eval_episodes)?;
    println!(
        "done: {} steps in {}; final deterministic eval {:.1} +- {:.1} over {} episodes",
        run.trainer.env_steps(),
        dir.display(),
        eval.mean(),
        eval.std(),
        eval.returns.len()
    );
    println!(
        "  metrics: {}  plots: {}  next: sacsim eval {} / sacsim replay {}",
        dir.join(METRICS).display(),
        dir.join("plots").display(),
        dir.display(),
        dir.display()
    );
    Ok(0)
}

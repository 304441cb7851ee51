//! `sacsim train`.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use sacsim_sac::{
    Callback, EvalResult, LogRow, SacConfig, SacError, Trainer, Variant, latest_checkpoint,
};

use crate::cli::{TrainArgs, VariantName};
use crate::plots;
use crate::progress::Progress;
use crate::run_dir::{
    self, ACTIONS, ActionHistograms, CONFIG, Csv, EVALS, EVALS_HEADER, METRICS, METRICS_HEADER,
};

/// The preset of `--env`, then `--config`, then the typed flags, then every `--set`.
pub fn resolve_config(args: &TrainArgs) -> Result<SacConfig> {
    let mut file_config = None;
    if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("--config {}: cannot read the file", path.display()))?;
        let table: toml::Table = toml::from_str(&text)
            .with_context(|| format!("--config {}: not valid TOML", path.display()))?;
        let file_env = match table.get("env") {
            Some(v) => Some(
                v.as_str()
                    .unwrap_or_default()
                    .parse::<sacsim_envs::EnvKind>()
                    .with_context(|| format!("--config {}: key 'env'", path.display()))?,
            ),
            None => None,
        };
        let file_variant = match table.get("variant") {
            Some(v) => Some(
                v.as_str()
                    .unwrap_or_default()
                    .parse::<Variant>()
                    .with_context(|| format!("--config {}: key 'variant'", path.display()))?,
            ),
            None => None,
        };
        if let (Some(a), Some(f)) = (args.env, file_env)
            && a.kind() != f
        {
            {
                bail!(
                    "--config {} is for env {f}, but --env {} was given",
                    path.display(),
                    a.kind()
                );
            }
        }
        file_config = Some((text, path, file_env, file_variant));
    }
    let env = args
        .env
        .map(|e| e.kind())
        .or(file_config.as_ref().and_then(|f| f.2))
        .unwrap_or(sacsim_envs::EnvKind::Pendulum);
    // The variant picks the preset: --variant, else a --set variant=..., else the file's.
    let variant = match args.variant {
        Some(VariantName::Sac) => Some(Variant::Sac),
        Some(VariantName::SacV) => Some(Variant::SacV),
        None => None,
    }
    .or(sacsim_sac::variant_override(args.set.iter().map(String::as_str)).context("--set")?)
    .or(file_config.as_ref().and_then(|f| f.3))
    .unwrap_or(Variant::Sac);
    let mut config = SacConfig::preset_for(env, variant);
    if let Some((text, path, _, _)) = &file_config {
        config
            .merge_toml(text, &path.display().to_string())
            .with_context(|| format!("--config {}", path.display()))?;
    }
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if let Some(s) = args.steps {
        config.total_steps = s;
    }
    if let Some(n) = args.num_envs {
        config.num_envs = n;
    }
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set {kv}: expected KEY=VALUE"))?;
        config.set(k.trim(), v.trim()).context("--set")?;
    }
    config.validate()?;
    Ok(config)
}

struct TrainCallback {
    progress: Progress,
    metrics: Csv,
    evals: Csv,
    actions: ActionHistograms,
    total: u64,
    interrupted: Arc<AtomicBool>,
    rerun: Option<rerun::RecordingStream>,
    write_error: Option<anyhow::Error>,
}

impl TrainCallback {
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

impl Callback for TrainCallback {
    fn on_actions(&mut self, step: u64, actions: &[f64]) {
        self.actions.record(step, actions);
    }

    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        if let Err(e) = self.metrics.row(&run_dir::metrics_line(row)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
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
        if let Err(e) = self.evals.row(&run_dir::eval_line(r)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
        self.progress.eval(r);
        self.stream(r.step, &[("eval/episode_return", r.mean())]);
        ControlFlow::Continue(())
    }

    fn should_stop(&mut self) -> bool {
        self.interrupted.load(Ordering::Relaxed)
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

fn save(trainer: &Trainer, dir: &Path, cb: &TrainCallback) -> Result<PathBuf> {
    let ck = trainer.save_checkpoint(dir)?;
    cb.actions.save(&dir.join(ACTIONS))?;
    plots::write_all(dir)?;
    Ok(ck)
}

pub fn run(args: TrainArgs) -> Result<i32> {
    if args.threads == 0 {
        bail!("--threads 0: expected at least 1");
    }
    let (mut trainer, dir, resumed_at) = if let Some(dir) = &args.resume {
        let on_disk = run_dir::read_config(dir)?;
        let ck = latest_checkpoint(dir).with_context(|| {
            format!(
                "--resume {}: the run has no complete checkpoint to continue from",
                dir.display()
            )
        })?;
        let mut t = Trainer::load_checkpoint(&ck.path, args.threads, None)
            .with_context(|| format!("--resume {}", dir.display()))?;
        if t.config().env != on_disk.env {
            bail!(
                "--resume {}: config.toml and the checkpoint disagree on the env",
                dir.display()
            );
        }
        if !run_dir::is_run_dir(dir) {
            // A run folder of the first release, from before the marker: it has a loadable
            // checkpoint, so it is a run.
            run_dir::write_marker(dir)?;
        }
        if let Some(s) = args.steps {
            t.set_total_steps(s);
            run_dir::write_atomic(&dir.join(CONFIG), t.config().to_toml().as_bytes())?;
        }
        (t, dir.clone(), Some(ck.step))
    } else {
        let config = resolve_config(&args)?;
        let dir = args
            .out
            .clone()
            .unwrap_or_else(|| run_dir::default_run_dir(&config));
        let t = Trainer::new(config, args.threads)?;
        run_dir::create(&dir, args.force)?;
        run_dir::write_atomic(&dir.join(CONFIG), t.config().to_toml().as_bytes())?;
        (t, dir, None)
    };
    let config = trainer.config().clone();
    if trainer.finished() {
        println!(
            "{}: already trained for {} steps; pass --steps to train longer",
            dir.display(),
            trainer.env_steps()
        );
        return Ok(0);
    }
    let (low, high) = trainer.action_bounds();
    let mut actions = resumed_at
        .and_then(|_| ActionHistograms::load(&dir.join(ACTIONS)))
        .unwrap_or_else(|| ActionHistograms::new(low, high, config.total_steps));
    let late_from = config.total_steps - config.total_steps / 10;
    if actions.late_from != late_from {
        // The budget changed on resume: the "late" window moves to the new last tenth.
        actions.late_from = late_from;
        actions.late.iter_mut().for_each(|h| h.fill(0));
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
    let mut cb = TrainCallback {
        progress: Progress::new(args.quiet, config.total_steps, trainer.env_steps()),
        metrics: Csv::open(&dir.join(METRICS), METRICS_HEADER, resumed_at)?,
        evals: Csv::open(&dir.join(EVALS), EVALS_HEADER, resumed_at)?,
        actions,
        total: config.total_steps,
        interrupted: install_ctrl_c(),
        rerun,
        write_error: None,
    };
    if !args.quiet {
        let what = match resumed_at {
            Some(s) => format!("resuming {} from step {s}", dir.display()),
            None => format!("training {} into {}", config.env, dir.display()),
        };
        cb.progress.println(&format!(
            "{what}: {} {} steps, seed {}, {} env copies, {} threads (config: {})",
            config.variant.name(),
            config.total_steps,
            config.seed,
            config.num_envs,
            args.threads,
            dir.join(CONFIG).display()
        ));
    }
    let every = config.checkpoint_interval;
    loop {
        let steps = trainer.env_steps();
        let next = steps
            .checked_div(every)
            .map_or(config.total_steps, |k| (k + 1) * every);
        let stopped = match trainer.run(next, &mut cb) {
            Ok(s) => s,
            Err(e @ SacError::Diverged { .. }) => {
                cb.progress.finish();
                let _ = plots::write_all(&dir);
                let last = latest_checkpoint(&dir)
                    .map_or("none".to_string(), |c| c.path.display().to_string());
                return Err(anyhow::Error::new(e).context(format!(
                    "{}: training stopped; last good checkpoint: {last}",
                    dir.display()
                )));
            }
            Err(e) => return Err(e.into()),
        };
        if let Some(e) = cb.write_error.take() {
            return Err(e.context(format!("{}: cannot write metrics", dir.display())));
        }
        let ck = save(&trainer, &dir, &cb)?;
        if stopped {
            cb.progress.finish();
            eprintln!(
                "interrupted at step {}: checkpoint saved to {}; continue with: sacsim train --resume {}",
                trainer.env_steps(),
                ck.display(),
                dir.display()
            );
            return Ok(crate::EXIT_INTERRUPTED);
        }
        if trainer.finished() {
            break;
        }
    }
    cb.progress.finish();
    if let Some(rec) = &cb.rerun {
        let _ = rec.flush_blocking();
    }
    let eval = trainer.evaluate(config.eval_episodes.max(1))?;
    println!(
        "done: {} steps in {}; final deterministic eval {:.1} +- {:.1} over {} episodes",
        trainer.env_steps(),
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

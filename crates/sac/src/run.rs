//! One run driver for the command line and the Python package: create or resume a run folder,
//! its config, CSVs, action histograms and env record, check that a resumed run still has the
//! physics it trained on, and train checkpoint by checkpoint. The callers add only what is
//! theirs through [`RunHooks`] (the command line: progress, plots, Rerun, Ctrl-C; Python: its
//! callback and signals), so a run started in one continues byte for byte in the other.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use crate::run_folder::{
    self, ACTIONS, ActionHistograms, CONFIG, Csv, EVALS, EVALS_HEADER, METRICS, METRICS_HEADER,
};
use crate::{Callback, EvalResult, LogRow, RunConfig, SacError, Trainer, latest_checkpoint};

type Result<T> = std::result::Result<T, SacError>;

/// How a run starts.
#[derive(Debug, Clone)]
pub enum RunStart {
    /// A new run in `dir` (`force`: replace the sacsim run folder there).
    New {
        /// Env and algorithm, resolved.
        config: Box<RunConfig>,
        /// The run folder.
        dir: PathBuf,
        /// Replace an existing run folder.
        force: bool,
    },
    /// Continue `dir` from its newest complete checkpoint.
    Resume {
        /// The run folder.
        dir: PathBuf,
        /// A new budget of environment steps.
        steps: Option<u64>,
        /// Continue although the env's parameters or files changed since the run started.
        allow_env_change: bool,
    },
}

/// What a caller adds to a run. Every method has a default that does nothing.
pub trait RunHooks {
    /// A metrics row was written; `Break` stops the run (with a checkpoint).
    fn on_log(&mut self, _row: &LogRow) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// An evaluation row was written; `Break` stops the run.
    fn on_eval(&mut self, _result: &EvalResult) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// Polled between steps: `true` stops the run (with a checkpoint).
    fn should_stop(&mut self) -> bool {
        false
    }
    /// After each checkpoint (and the action histograms) is saved.
    fn after_save(&mut self, _dir: &Path) -> Result<()> {
        Ok(())
    }
}

/// How [`Run::train`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    /// The budget is done; the last checkpoint is at the final step.
    Finished,
    /// A hook stopped it; this checkpoint was saved first.
    Stopped {
        /// The checkpoint saved at the stop.
        checkpoint: PathBuf,
    },
}

/// A run folder and its trainer, ready to train.
#[derive(Debug)]
pub struct Run {
    /// The trainer.
    pub trainer: Trainer,
    /// The run folder.
    pub dir: PathBuf,
    /// The step of the checkpoint a resumed run continues from.
    pub resumed_at: Option<u64>,
    /// What the user should be told (a changed env allowed, a marker written).
    pub notes: Vec<String>,
    metrics: Csv,
    evals: Csv,
    actions: ActionHistograms,
}

/// Writes the run folder's rows, then hands them to the hooks.
struct Rows<'a> {
    metrics: &'a mut Csv,
    evals: &'a mut Csv,
    actions: &'a mut ActionHistograms,
    hooks: &'a mut dyn RunHooks,
    write_error: Option<SacError>,
}

impl Callback for Rows<'_> {
    fn on_actions(&mut self, step: u64, actions: &[f64]) {
        self.actions.record(step, actions);
    }

    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        if let Err(e) = self.metrics.row(&run_folder::metrics_line(row)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
        self.hooks.on_log(row)
    }

    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        if let Err(e) = self.evals.row(&run_folder::eval_line(r)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
        self.hooks.on_eval(r)
    }

    fn should_stop(&mut self) -> bool {
        self.hooks.should_stop()
    }
}

/// Refuses (or, allowed, notes) a resume whose env is no longer the one the run started on.
fn check_env_unchanged(
    dir: &Path,
    trainer: &Trainer,
    checkpoint: &Path,
    allow: bool,
    notes: &mut Vec<String>,
) -> Result<()> {
    let Some(env) = trainer.env_config() else {
        return Ok(());
    };
    let spec = env.spec()?;
    let now = sacsim_envs::EnvRecord::of(&spec);
    let changes = match run_folder::read_env_record(dir)? {
        Some(saved) => saved.record.differences(&now),
        None => match crate::saved_env_fingerprint(checkpoint)? {
            Some(f) if !now.fingerprints().contains(&f) => vec![format!(
                "its fingerprint is {}, the checkpoint's {f}",
                now.fingerprint()
            )],
            _ => Vec::new(),
        },
    };
    if changes.is_empty() {
        return Ok(());
    }
    let what = changes.join("; ");
    if !allow {
        return Err(SacError::RunFolder(format!(
            "--resume {}: the env changed since the run started: {what}. Nothing was touched; restore the files (copies in {}), or pass --allow-env-change (Python: allow_env_change=True) to continue on the changed env",
            dir.display(),
            dir.join(run_folder::ENV_DIR).display()
        )));
    }
    notes.push(format!(
        "continuing on a changed env ({what}); the run's env record now describes it"
    ));
    run_folder::write_env_record(dir, &spec)
}

impl Run {
    /// Creates or resumes the run folder and its trainer on `threads` threads. A new run is
    /// refused before anything is written if its config is bad; a resume is refused, with
    /// nothing touched, if the run's env changed (unless allowed) or its files disagree.
    pub fn start(start: RunStart, threads: usize) -> Result<Run> {
        let mut notes = Vec::new();
        let (trainer, dir, resumed_at) = match start {
            RunStart::New { config, dir, force } => {
                let config = *config;
                let trainer = Trainer::new(config.clone(), threads)?;
                let spec = config.env.spec()?;
                run_folder::create(&dir, force)?;
                let resolved = trainer
                    .run_config()
                    .expect("a trainer built from a run config");
                run_folder::write_atomic(&dir.join(CONFIG), resolved.to_toml().as_bytes())?;
                run_folder::write_env_record(&dir, &spec)?;
                (trainer, dir, None)
            }
            RunStart::Resume {
                dir,
                steps,
                allow_env_change,
            } => {
                let on_disk = run_folder::read_config(&dir)?;
                let ck = latest_checkpoint(&dir).ok_or_else(|| {
                    SacError::RunFolder(format!(
                        "--resume {}: the run has no complete checkpoint to continue from",
                        dir.display()
                    ))
                })?;
                let mut t = Trainer::load_checkpoint(&ck.path, threads, None)?;
                if t.env_config().is_some_and(|e| e.id != on_disk.env.id) {
                    return Err(SacError::RunFolder(format!(
                        "--resume {}: config.toml and the checkpoint disagree on the env",
                        dir.display()
                    )));
                }
                check_env_unchanged(&dir, &t, &ck.path, allow_env_change, &mut notes)?;
                if !run_folder::is_run_dir(&dir) {
                    // A run folder of the first release, from before the marker: it has a
                    // loadable checkpoint, so it is a run.
                    run_folder::write_marker(&dir)?;
                    notes.push(format!("{}: marked as a sacsim run folder", dir.display()));
                }
                if let Some(s) = steps {
                    t.set_total_steps(s);
                    let run = t.run_config().unwrap_or(RunConfig {
                        env: on_disk.env.clone(),
                        sac: t.config().clone(),
                    });
                    run_folder::write_atomic(&dir.join(CONFIG), run.to_toml().as_bytes())?;
                }
                (t, dir, Some(ck.step))
            }
        };
        let total = trainer.config().total_steps;
        let (low, high) = trainer.action_bounds();
        let saved = match resumed_at {
            Some(_) => {
                ActionHistograms::load(&dir.join(ACTIONS))?.filter(|h| h.low.len() == low.len())
            }
            None => None,
        };
        let mut actions = saved.unwrap_or_else(|| ActionHistograms::new(low, high, total));
        let late_from = total - total / 10;
        if actions.late_from != late_from {
            // The budget changed on resume: the "late" window moves to the new last tenth.
            actions.late_from = late_from;
            actions.late.iter_mut().for_each(|h| h.fill(0));
        }
        let metrics = Csv::open(&dir.join(METRICS), METRICS_HEADER, resumed_at)?;
        let evals = Csv::open(&dir.join(EVALS), EVALS_HEADER, resumed_at)?;
        Ok(Run {
            trainer,
            dir,
            resumed_at,
            notes,
            metrics,
            evals,
            actions,
        })
    }

    /// Trains to the budget, saving a checkpoint (and `actions.json`) every
    /// `checkpoint_interval` steps and at the end, or until a hook stops it (then saving first).
    /// Divergence is an error; the last good checkpoint stays.
    pub fn train(&mut self, hooks: &mut dyn RunHooks) -> Result<RunEnd> {
        let every = self.trainer.config().checkpoint_interval;
        let total = self.trainer.config().total_steps;
        while !self.trainer.finished() {
            let steps = self.trainer.env_steps();
            let next = steps
                .checked_div(every)
                .map_or(total, |k| ((k + 1) * every).min(total));
            let mut rows = Rows {
                metrics: &mut self.metrics,
                evals: &mut self.evals,
                actions: &mut self.actions,
                hooks: &mut *hooks,
                write_error: None,
            };
            let stopped = self.trainer.run(next, &mut rows)?;
            if let Some(e) = rows.write_error.take() {
                return Err(SacError::RunFolder(format!(
                    "{}: cannot write metrics: {e}",
                    self.dir.display()
                )));
            }
            let checkpoint = self.trainer.save_checkpoint(&self.dir)?;
            self.actions.save(&self.dir.join(ACTIONS))?;
            hooks.after_save(&self.dir)?;
            if stopped {
                return Ok(RunEnd::Stopped { checkpoint });
            }
        }
        Ok(RunEnd::Finished)
    }

    /// The final deterministic evaluation over `episodes` fresh episodes.
    pub fn evaluate(&mut self, episodes: usize) -> Result<EvalResult> {
        self.trainer.evaluate(episodes.max(1))
    }
}

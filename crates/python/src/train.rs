//! `sacsim.train`: the Rust trainer writing the same run folder as `sacsim train` (resumable by
//! the command line and back), with the GIL released, a Python callback per log row, and Ctrl-C
//! stopping with a checkpoint.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use sacsim_sac::run_folder::{
    self, ACTIONS, ActionHistograms, CONFIG, Csv, EVALS, EVALS_HEADER, METRICS, METRICS_HEADER,
};
use sacsim_sac::{
    Callback, EvalResult, LogRow, RunConfig, SacConfig, SacError, Trainer, Variant,
    latest_checkpoint,
};

use crate::{env_config, json_to_toml, sac_err};

/// Writes the run folder's rows and hands each log row to the Python callback.
struct PyCallback {
    metrics: Csv,
    evals: Csv,
    actions: ActionHistograms,
    callback: Option<Py<PyAny>>,
    /// A Python error raised by the callback or a signal (Ctrl-C): training stops on it.
    error: Option<PyErr>,
    write_error: Option<SacError>,
    steps_since_signal_check: u64,
}

fn row_dict<'py>(py: Python<'py>, r: &LogRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("wall_time", r.wall_time),
        ("episode_return", r.episode_return),
        ("episode_length", r.episode_length),
        ("eval_return", r.eval_return),
        ("critic_loss", r.critic_loss),
        ("actor_loss", r.actor_loss),
        ("alpha_loss", r.alpha_loss),
        ("value_loss", r.value_loss),
        ("alpha", r.alpha),
        ("entropy", r.entropy),
        ("q_mean", r.q_mean),
        ("env_steps_per_sec", r.env_steps_per_sec),
        ("updates_per_sec", r.updates_per_sec),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("step", r.step)?;
    d.set_item("episodes", r.episodes)?;
    d.set_item("updates", r.updates)?;
    Ok(d)
}

impl Callback for PyCallback {
    fn on_actions(&mut self, step: u64, actions: &[f64]) {
        self.actions.record(step, actions);
    }

    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        if let Err(e) = self.metrics.row(&run_folder::metrics_line(row)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
        if let Some(cb) = &self.callback {
            let result = Python::attach(|py| -> PyResult<()> {
                cb.call1(py, (row_dict(py, row)?,))?;
                Ok(())
            });
            if let Err(e) = result {
                self.error = Some(e);
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    }

    fn on_eval(&mut self, r: &EvalResult) -> ControlFlow<()> {
        if let Err(e) = self.evals.row(&run_folder::eval_line(r)) {
            self.write_error = Some(e);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }

    fn should_stop(&mut self) -> bool {
        // Ctrl-C reaches Python as a pending signal: look every 200 steps (a few ms).
        self.steps_since_signal_check += 1;
        if self.steps_since_signal_check >= 200 {
            self.steps_since_signal_check = 0;
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.error = Some(e);
            }
        }
        self.error.is_some()
    }
}

fn eval_dict<'py>(py: Python<'py>, r: &EvalResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", r.step)?;
    d.set_item("mean_return", r.mean())?;
    d.set_item("std_return", r.std())?;
    d.set_item("returns", r.returns.clone())?;
    d.set_item("success_rate", r.success_rate())?;
    d.set_item(
        "mean_final_distance",
        r.final_term_mean("reward_dist").map(|d| -d),
    )?;
    Ok(d)
}

/// The algorithm config: the env's preset for the variant named in `config`, then `config`'s
/// keys, then `seed` and `steps`.
fn resolve(
    env: &sacsim_envs::EnvConfig,
    config: &str,
    seed: Option<u64>,
    steps: Option<u64>,
) -> PyResult<SacConfig> {
    let parsed: serde_json::Value =
        serde_json::from_str(config).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
    let mut table = toml::Table::new();
    if let serde_json::Value::Object(o) = parsed {
        for (k, v) in &o {
            table.insert(k.clone(), json_to_toml(v)?);
        }
    }
    let variant = match table.get("variant") {
        Some(v) => v
            .as_str()
            .ok_or_else(|| {
                PyValueError::new_err("config 'variant': expected \"sac\" or \"sac-v\"")
            })?
            .parse::<Variant>()
            .map_err(sac_err)?,
        None => Variant::Sac,
    };
    let spec = env.spec().map_err(crate::env_err)?;
    let mut sac = SacConfig::preset_for(&spec, variant).map_err(sac_err)?;
    sac.merge_table(table, "config").map_err(sac_err)?;
    if let Some(s) = seed {
        sac.seed = s;
    }
    if let Some(s) = steps {
        sac.total_steps = s;
    }
    sac.validate().map_err(sac_err)?;
    Ok(sac)
}

/// Trains in `out` (a new run folder, or with `resume` an existing one from its newest
/// checkpoint) and returns the folder and the final deterministic evaluation.
#[pyfunction]
#[pyo3(signature = (env_id=None, env_file=None, env_params="{}", config="{}", out=None, steps=None, seed=None, threads=1, callback=None, force=false, resume=false))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    env_id: Option<String>,
    env_file: Option<String>,
    env_params: &str,
    config: &str,
    out: Option<PathBuf>,
    steps: Option<u64>,
    seed: Option<u64>,
    threads: usize,
    callback: Option<Py<PyAny>>,
    force: bool,
    resume: bool,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    crate::guard(move || {
        if !(1..=sacsim_envs::MAX_THREADS).contains(&threads) {
            return Err(PyValueError::new_err(format!(
                "threads is {threads}: expected from 1 to {}",
                sacsim_envs::MAX_THREADS
            )));
        }
        let (mut trainer, dir, resumed_at) = if resume {
            let dir =
                out.ok_or_else(|| PyValueError::new_err("resume needs out: the run folder"))?;
            let on_disk = run_folder::read_config(&dir).map_err(sac_err)?;
            let ck = latest_checkpoint(&dir).ok_or_else(|| {
                pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                    "{}: the run has no complete checkpoint to continue from",
                    dir.display()
                ))
            })?;
            let mut t = py
                .detach(|| Trainer::load_checkpoint(&ck.path, threads, None))
                .map_err(sac_err)?;
            if let Some(s) = steps {
                t.set_total_steps(s);
                let run = t.run_config().unwrap_or(RunConfig {
                    env: on_disk.env.clone(),
                    sac: t.config().clone(),
                });
                run_folder::write_atomic(&dir.join(CONFIG), run.to_toml().as_bytes())
                    .map_err(sac_err)?;
            }
            (t, dir, Some(ck.step))
        } else {
            let env = env_config(env_id, env_file, env_params)?;
            let sac = resolve(&env, config, seed, steps)?;
            let run = RunConfig { env, sac };
            let dir = out.unwrap_or_else(|| run_folder::default_run_dir(&run));
            let t = py
                .detach(|| Trainer::new(run.clone(), threads))
                .map_err(sac_err)?;
            run_folder::create(&dir, force).map_err(sac_err)?;
            let resolved = RunConfig {
                env: run.env,
                sac: t.config().clone(),
            };
            run_folder::write_atomic(&dir.join(CONFIG), resolved.to_toml().as_bytes())
                .map_err(sac_err)?;
            (t, dir, None)
        };
        let total = trainer.config().total_steps;
        let (low, high) = trainer.action_bounds();
        let saved = match resumed_at {
            Some(_) => ActionHistograms::load(&dir.join(ACTIONS))
                .map_err(sac_err)?
                .filter(|h| h.low.len() == low.len()),
            None => None,
        };
        let actions = saved.unwrap_or_else(|| ActionHistograms::new(low, high, total));
        let mut cb = PyCallback {
            metrics: Csv::open(&dir.join(METRICS), METRICS_HEADER, resumed_at).map_err(sac_err)?,
            evals: Csv::open(&dir.join(EVALS), EVALS_HEADER, resumed_at).map_err(sac_err)?,
            actions,
            callback,
            error: None,
            write_error: None,
            steps_since_signal_check: 0,
        };
        let every = trainer.config().checkpoint_interval;
        let save = |trainer: &Trainer, cb: &PyCallback, dir: &Path| -> Result<PathBuf, SacError> {
            let ck = trainer.save_checkpoint(dir)?;
            cb.actions.save(&dir.join(ACTIONS))?;
            Ok(ck)
        };
        while !trainer.finished() {
            let steps_now = trainer.env_steps();
            let next = steps_now
                .checked_div(every)
                .map_or(total, |k| ((k + 1) * every).min(total));
            let result = py.detach(|| {
                let r = trainer.run(next, &mut cb);
                r.map(|stopped| (stopped, save(&trainer, &cb, &dir)))
            });
            let (stopped, saved) = result.map_err(sac_err)?;
            saved.map_err(sac_err)?;
            if let Some(e) = cb.write_error.take() {
                return Err(sac_err(e));
            }
            if stopped {
                // Ctrl-C (KeyboardInterrupt) or the callback's own error, after the checkpoint.
                return Err(cb.error.take().unwrap_or_else(|| {
                    pyo3::exceptions::PyKeyboardInterrupt::new_err("training stopped")
                }));
            }
        }
        let episodes = trainer.config().eval_episodes.max(1);
        let eval = py.detach(|| trainer.evaluate(episodes)).map_err(sac_err)?;
        Ok((dir.display().to_string(), eval_dict(py, &eval)?))
    })
}

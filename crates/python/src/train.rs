//! `sacsim.train`: the Rust trainer writing the same run folder as `sacsim train` (resumable by
//! the command line and back), with the GIL released, a Python callback per log row, and Ctrl-C
//! stopping with a checkpoint.

use std::ops::ControlFlow;
use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use sacsim_sac::run_folder;
use sacsim_sac::{
    EvalResult, LogRow, Run, RunConfig, RunEnd, RunHooks, RunStart, SacConfig, Variant,
};

use crate::{env_config, py_table, sac_err};

/// What Python adds to a run: its callback per log row, and Ctrl-C.
struct PyHooks {
    callback: Option<Py<PyAny>>,
    /// Called with each evaluation's result.
    eval_callback: Option<Py<PyAny>>,
    /// A Python error raised by the callback or a signal (Ctrl-C): training stops on it.
    error: Option<PyErr>,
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

impl RunHooks for PyHooks {
    fn on_log(&mut self, row: &LogRow) -> ControlFlow<()> {
        call(&self.callback, &mut self.error, |py| row_dict(py, row))
    }

    fn on_eval(&mut self, result: &EvalResult) -> ControlFlow<()> {
        call(&self.eval_callback, &mut self.error, |py| {
            eval_dict(py, result)
        })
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

/// Calls the optional Python callback `cb` with the dict `dict` builds; an exception it raises
/// (or one building the dict) is kept in `error` and stops the run.
fn call(
    cb: &Option<Py<PyAny>>,
    error: &mut Option<PyErr>,
    dict: impl for<'py> FnOnce(Python<'py>) -> PyResult<Bound<'py, PyDict>>,
) -> ControlFlow<()> {
    let Some(cb) = cb else {
        return ControlFlow::Continue(());
    };
    match Python::attach(|py| cb.call1(py, (dict(py)?,)).map(drop)) {
        Ok(()) => ControlFlow::Continue(()),
        Err(e) => {
            *error = Some(e);
            ControlFlow::Break(())
        }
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
    config: Option<&Bound<'_, PyDict>>,
    seed: Option<u64>,
    steps: Option<u64>,
) -> PyResult<SacConfig> {
    let table = match config {
        Some(d) => py_table("config", d)?,
        None => toml::Table::new(),
    };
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

/// The complete run config (`config.toml`'s text) that [`train`] would start with these
/// arguments, without training: the preset, `config`'s keys, `seed` and `steps` resolved and
/// checked.
#[pyfunction]
#[pyo3(signature = (env_id=None, env_file=None, env_params=None, config=None, seed=None, steps=None))]
pub fn resolve_run_config(
    env_id: Option<String>,
    env_file: Option<String>,
    env_params: Option<&Bound<'_, PyDict>>,
    config: Option<&Bound<'_, PyDict>>,
    seed: Option<u64>,
    steps: Option<u64>,
) -> PyResult<String> {
    crate::guard(move || {
        let env = env_config(env_id, env_file, env_params)?;
        let sac = resolve(&env, config, seed, steps)?;
        let spec = env.spec().map_err(crate::env_err)?;
        let env = env.resolved(&spec);
        Ok(RunConfig { env, sac }.to_toml())
    })
}

/// Trains in `out` (a new run folder, or with `resume` an existing one from its newest
/// checkpoint) and returns the folder and the final deterministic evaluation.
#[pyfunction]
#[pyo3(signature = (env_id=None, env_file=None, env_params=None, config=None, out=None, steps=None, seed=None, threads=1, callback=None, force=false, resume=false, allow_env_change=false, eval_callback=None))]
#[allow(clippy::too_many_arguments)]
pub fn train<'py>(
    py: Python<'py>,
    env_id: Option<String>,
    env_file: Option<String>,
    env_params: Option<&Bound<'py, PyDict>>,
    config: Option<&Bound<'py, PyDict>>,
    out: Option<PathBuf>,
    steps: Option<u64>,
    seed: Option<u64>,
    threads: usize,
    callback: Option<Py<PyAny>>,
    force: bool,
    resume: bool,
    allow_env_change: bool,
    eval_callback: Option<Py<PyAny>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    crate::guard(move || {
        if !(1..=sacsim_envs::MAX_THREADS).contains(&threads) {
            return Err(PyValueError::new_err(format!(
                "threads is {threads}: expected from 1 to {}",
                sacsim_envs::MAX_THREADS
            )));
        }
        let start = if resume {
            let dir =
                out.ok_or_else(|| PyValueError::new_err("resume needs out: the run folder"))?;
            RunStart::Resume {
                dir,
                steps,
                allow_env_change,
            }
        } else {
            let env = env_config(env_id, env_file, env_params)?;
            let sac = resolve(&env, config, seed, steps)?;
            let run = RunConfig { env, sac };
            let dir = out.unwrap_or_else(|| run_folder::default_run_dir(&run));
            RunStart::New {
                config: Box::new(run),
                dir,
                force,
            }
        };
        let mut run = py.detach(|| Run::start(start, threads)).map_err(sac_err)?;
        for note in &run.notes {
            let warnings = py.import("warnings")?;
            warnings.call_method1("warn", (note.as_str(),))?;
        }
        let mut hooks = PyHooks {
            callback,
            eval_callback,
            error: None,
            steps_since_signal_check: 0,
        };
        let end = py.detach(|| run.train(&mut hooks)).map_err(sac_err)?;
        if let RunEnd::Stopped { .. } = end {
            // Ctrl-C (KeyboardInterrupt) or the callback's own error, after the checkpoint.
            return Err(hooks.error.take().unwrap_or_else(|| {
                pyo3::exceptions::PyKeyboardInterrupt::new_err("training stopped")
            }));
        }
        let episodes = run.trainer.config().eval_episodes;
        let eval = py.detach(|| run.evaluate(episodes)).map_err(sac_err)?;
        Ok((run.dir.display().to_string(), eval_dict(py, &eval)?))
    })
}

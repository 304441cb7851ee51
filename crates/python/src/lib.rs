//! `sacsim._sacsim`: the Rust side of the Python package — environments and the vectorised env
//! from the registry or an env spec file, the trainer, and trained policies, with numpy arrays
//! in and out and the GIL released while stepping and training.

use std::path::PathBuf;

use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use sacsim_envs::{Env, EnvConfig, EnvError, EnvParams, EnvSpec, VecEnv};
use sacsim_sac::{Policy, SacError};

mod train;

create_exception!(
    _sacsim,
    DivergedError,
    PyRuntimeError,
    "Training diverged: a loss, a parameter or an action became NaN or infinite."
);

create_exception!(
    _sacsim,
    InternalError,
    PyRuntimeError,
    "A bug in sacsim: Rust code panicked. The message says where; please report it."
);

/// Runs `f`, turning a Rust panic into [`InternalError`] with the panic's message, so that no
/// `PanicException` (a `BaseException` that `except Exception` does not catch) reaches Python.
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic without a message".into());
        Err(InternalError::new_err(format!(
            "internal error (a bug in sacsim, please report it): {message}"
        )))
    })
}

/// A Python exception with the CLI's message: `FileNotFoundError` for a file that is not there,
/// `ValueError` for bad parameters.
fn env_err(e: EnvError) -> PyErr {
    let text = e.to_string();
    let missing = text.contains("cannot read")
        || text.contains("not a file")
        || text.contains("No such file");
    if missing {
        PyFileNotFoundError::new_err(text)
    } else {
        PyValueError::new_err(text)
    }
}

/// [`env_err`] for the trainer's errors; divergence is [`DivergedError`].
fn sac_err(e: SacError) -> PyErr {
    match e {
        SacError::Env(e) => env_err(e),
        e @ SacError::Diverged { .. } => DivergedError::new_err(e.to_string()),
        e @ SacError::Export { .. } => PyOSError::new_err(e.to_string()),
        e => {
            let text = e.to_string();
            if text.contains("cannot read")
                || text.contains("no complete checkpoint")
                || text.contains("no such run folder")
            {
                PyFileNotFoundError::new_err(text)
            } else {
                PyValueError::new_err(text)
            }
        }
    }
}

/// A Python value as TOML: `bool`, `int`, `float`, `str`, lists and tuples of them, dicts with
/// string keys, and numpy scalars and arrays (through `tolist()`). `what` names the parameter
/// in the error.
pub(crate) fn py_to_toml(what: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            PyValueError::new_err(format!("{what}: {v} does not fit in a 64-bit integer"))
        });
    }
    if let Ok(f) = v.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(py_table(what, d)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            items.push(py_to_toml(&format!("{what}[{i}]"), &item?)?);
        }
        return Ok(toml::Value::Array(items));
    }
    if v.is_none() {
        return Err(PyValueError::new_err(format!(
            "{what} is None: expected a number, a string, a bool, a list or a dict"
        )));
    }
    if v.hasattr("tolist")? {
        // numpy scalars and arrays: their Python value.
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return py_to_toml(what, &plain);
        }
    }
    Err(PyValueError::new_err(format!(
        "{what} is a {}: expected a number, a string, a bool, a list or a dict",
        v.get_type().name()?
    )))
}

/// A dict of parameters (string keys) as a TOML table; `what` names the dict in errors.
pub(crate) fn py_table(what: &str, d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| PyValueError::new_err(format!("{what}: the key {k} is not a string")))?;
        let value = py_to_toml(&format!("{what} '{key}'"), &v)?;
        t.insert(key, value);
    }
    Ok(t)
}

/// The env config of `id` or `file` with `params` (a dict of the env's parameters).
pub(crate) fn env_config(
    id: Option<String>,
    file: Option<String>,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<EnvConfig> {
    let mut p = EnvParams::new();
    if let Some(d) = params {
        for (k, v) in py_table("env parameter", d)? {
            p.insert(k, v);
        }
    }
    match (id, file) {
        (_, Some(f)) => {
            let path = PathBuf::from(&f);
            let abs = std::fs::canonicalize(&path).map_err(|e| {
                PyFileNotFoundError::new_err(format!("{f}: cannot read the env spec file: {e}"))
            })?;
            let spec = sacsim_envs::load_spec_file(&abs, &EnvParams::new()).map_err(env_err)?;
            Ok(EnvConfig {
                id: spec.id,
                file: Some(abs),
                params: p,
            })
        }
        (Some(id), None) => {
            let reg = sacsim_envs::lookup(&id).map_err(env_err)?;
            Ok(EnvConfig {
                id: reg.id,
                file: None,
                params: p,
            })
        }
        (None, None) => Err(PyValueError::new_err(
            "expected an env id or an env spec file",
        )),
    }
}

fn spec_dict<'py>(py: Python<'py>, spec: &EnvSpec, env: &dyn Env) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &spec.id)?;
    d.set_item("summary", &spec.summary)?;
    d.set_item("source", &spec.source)?;
    d.set_item("obs_dim", spec.obs_dim)?;
    d.set_item("act_dim", spec.act_dim)?;
    d.set_item("max_episode_steps", spec.max_episode_steps)?;
    d.set_item("reward_threshold", spec.reward_threshold)?;
    d.set_item("success_threshold", spec.success_threshold)?;
    d.set_item("reward_terms", env.reward_terms().to_vec())?;
    d.set_item(
        "obs_low",
        PyArray1::from_slice(py, &env.observation_space().low),
    )?;
    d.set_item(
        "obs_high",
        PyArray1::from_slice(py, &env.observation_space().high),
    )?;
    d.set_item("act_low", PyArray1::from_slice(py, &env.action_space().low))?;
    d.set_item(
        "act_high",
        PyArray1::from_slice(py, &env.action_space().high),
    )?;
    Ok(d)
}

/// The registered env ids.
#[pyfunction]
fn env_ids() -> Vec<String> {
    sacsim_envs::registrations()
        .into_iter()
        .map(|r| r.id)
        .collect()
}

/// The spec of an env: dimensions, bounds, episode length, thresholds, reward terms.
#[pyfunction]
#[pyo3(signature = (id=None, file=None, params=None))]
fn spec_info<'py>(
    py: Python<'py>,
    id: Option<String>,
    file: Option<String>,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::guard(move || {
        let config = env_config(id, file, params)?;
        let spec = config.spec().map_err(env_err)?;
        let env = spec.make().map_err(env_err)?;
        spec_dict(py, &spec, env.as_ref())
    })
}

/// One environment copy (time-limited), stepped from Python.
#[pyclass]
struct RawEnv {
    env: Box<dyn Env>,
    obs: Vec<f64>,
    terms: Vec<f64>,
    action: Vec<f64>,
}

#[pymethods]
impl RawEnv {
    #[new]
    #[pyo3(signature = (id=None, file=None, params=None))]
    fn new(
        id: Option<String>,
        file: Option<String>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::guard(move || {
            let config = env_config(id, file, params)?;
            let env = config.spec().and_then(|s| s.make()).map_err(env_err)?;
            Ok(RawEnv {
                obs: vec![0.0; env.observation_space().dim()],
                terms: vec![0.0; env.reward_terms().len()],
                action: vec![0.0; env.action_space().dim()],
                env,
            })
        })
    }

    /// Starts an episode (reseeding with `seed` if given); returns the first observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::guard(move || {
            self.env.reset_into(seed, &mut self.obs).map_err(env_err)?;
            Ok(PyArray1::from_slice(py, &self.obs))
        })
    }

    /// One step: `(obs, reward, terminated, truncated, info)`, the info holding the reward
    /// terms by name and `is_success` for tasks with a success criterion.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        f64,
        bool,
        bool,
        Bound<'py, PyDict>,
    )> {
        crate::guard(move || {
            if action.len() != self.action.len() {
                return Err(PyValueError::new_err(format!(
                    "action has {} values: expected {}",
                    action.len(),
                    self.action.len()
                )));
            }
            match action.as_slice() {
                Ok(a) => self.action.copy_from_slice(a),
                Err(_) => {
                    for (d, s) in self.action.iter_mut().zip(action.as_array().iter()) {
                        *d = *s;
                    }
                }
            }
            let info = self
                .env
                .step_into(&self.action, &mut self.obs, &mut self.terms)
                .map_err(env_err)?;
            let d = PyDict::new(py);
            for (name, v) in self.env.reward_terms().iter().zip(&self.terms) {
                d.set_item(*name, *v)?;
            }
            if let Some(s) = info.success {
                d.set_item("is_success", s)?;
            }
            Ok((
                PyArray1::from_slice(py, &self.obs),
                info.reward,
                info.terminated,
                info.truncated,
                d,
            ))
        })
    }
}

/// `num_envs` copies stepped together by the Rust `VecEnv` (same-step autoreset).
#[pyclass]
struct RawVecEnv {
    venv: VecEnv,
    actions: Vec<f64>,
}

#[pymethods]
impl RawVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, threads=1, id=None, file=None, params=None))]
    fn new(
        num_envs: usize,
        threads: usize,
        id: Option<String>,
        file: Option<String>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::guard(move || {
            if num_envs == 0 {
                return Err(PyValueError::new_err("num_envs is 0: expected at least 1"));
            }
            if threads == 0 {
                return Err(PyValueError::new_err("threads is 0: expected at least 1"));
            }
            let config = env_config(id, file, params)?;
            let venv = config
                .spec()
                .and_then(|s| s.make_vec(num_envs, threads))
                .map_err(env_err)?;
            Ok(RawVecEnv {
                actions: vec![0.0; num_envs * venv.act_dim()],
                venv,
            })
        })
    }

    /// Resets every copy (copy `i` with `derive_seed(seed, i)`, or continuing its stream);
    /// returns the observations, `num_envs x obs_dim`.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        crate::guard(move || {
            let (n, d) = (self.venv.num_envs(), self.venv.obs_dim());
            let obs = self.venv.reset_with(seed).map_err(env_err)?;
            Ok(PyArray1::from_slice(py, obs).reshape([n, d])?.into_any())
        })
    }

    /// Steps every copy (the GIL released): `(obs, rewards, terminated, truncated, final_obs,
    /// success, terms)`; `final_obs` holds the true last observation in the rows of copies whose
    /// episode ended (their `obs` row is the next episode's first), `success` is 1, 0 or -1
    /// (the task has no success criterion).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyAny>,
        Bound<'py, PyArray1<i8>>,
        Bound<'py, PyAny>,
    )> {
        crate::guard(move || {
            let (n, od, ad) = (
                self.venv.num_envs(),
                self.venv.obs_dim(),
                self.venv.act_dim(),
            );
            let shape = actions.shape();
            if shape != [n, ad] {
                return Err(PyValueError::new_err(format!(
                    "actions have shape {shape:?}: expected ({n}, {ad})"
                )));
            }
            match actions.as_slice() {
                Ok(a) => self.actions.copy_from_slice(a),
                Err(_) => {
                    for (d, s) in self.actions.iter_mut().zip(actions.as_array().iter()) {
                        *d = *s;
                    }
                }
            }
            let (venv, acts) = (&mut self.venv, &self.actions);
            py.detach(|| venv.step(acts)).map_err(env_err)?;
            let venv = &self.venv;
            let obs = PyArray1::from_slice(py, venv.obs()).reshape([n, od])?;
            let final_obs = numpy::PyArray2::<f64>::zeros(py, [n, od], false);
            {
                // SAFETY: the array was just created here and nothing else refers to it.
                let f = unsafe { final_obs.as_slice_mut() }.expect("contiguous");
                for i in 0..n {
                    if let Some(row) = venv.final_obs(i) {
                        f[i * od..(i + 1) * od].copy_from_slice(row);
                    }
                }
            }
            let success: Vec<i8> = venv
                .success()
                .iter()
                .map(|s| s.map_or(-1, |b| b as i8))
                .collect();
            let nt = venv.reward_terms().len() / n.max(1);
            Ok((
                obs.into_any(),
                PyArray1::from_slice(py, venv.rewards()),
                PyArray1::from_slice(py, venv.terminated()),
                PyArray1::from_slice(py, venv.truncated()),
                final_obs.into_any(),
                PyArray1::from_vec(py, success),
                PyArray1::from_slice(py, venv.reward_terms())
                    .reshape([n, nt])?
                    .into_any(),
            ))
        })
    }

    /// Number of copies.
    #[getter]
    fn num_envs(&self) -> usize {
        self.venv.num_envs()
    }

    /// Threads stepping them.
    #[getter]
    fn threads(&self) -> usize {
        self.venv.threads()
    }
}

/// A trained policy loaded on its own from a run folder.
#[pyclass]
struct RawPolicy {
    policy: Policy,
}

#[pymethods]
impl RawPolicy {
    #[new]
    #[pyo3(signature = (run_dir, checkpoint=None))]
    fn new(run_dir: PathBuf, checkpoint: Option<u64>) -> PyResult<Self> {
        crate::guard(move || {
            if !run_dir.is_dir() {
                return Err(PyFileNotFoundError::new_err(format!(
                    "{}: no such run folder",
                    run_dir.display()
                )));
            }
            Ok(RawPolicy {
                policy: Policy::load(&run_dir, checkpoint).map_err(sac_err)?,
            })
        })
    }

    /// Deterministic actions in the env's bounds for a batch (`rows x obs_dim`) or one
    /// observation.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        crate::guard(move || {
            let od = self.policy.obs_dim();
            let ad = self.policy.act_dim();
            let shape = obs.shape().to_vec();
            let (rows, single) = match shape.as_slice() {
                [d] if *d == od => (1, true),
                [r, d] if *d == od => (*r, false),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "observations have shape {shape:?}: expected ({od},) or (rows, {od})"
                    )));
                }
            };
            let data: Vec<f64> = obs.as_array().iter().copied().collect();
            let mut out = vec![0.0; rows * ad];
            self.policy.act(&data, rows, &mut out);
            let arr = PyArray1::from_vec(py, out);
            Ok(if single {
                arr.into_any()
            } else {
                arr.reshape([rows, ad])?.into_any()
            })
        })
    }

    /// The actor's weights by their safetensors names, as float32 arrays of their shapes.
    fn tensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::guard(move || {
            let d = PyDict::new(py);
            for (name, shape, values) in self.policy.tensors() {
                d.set_item(name, PyArray1::from_vec(py, values).reshape(shape)?)?;
            }
            Ok(d)
        })
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.policy.obs_dim()
    }

    #[getter]
    fn act_dim(&self) -> usize {
        self.policy.act_dim()
    }

    /// Environment steps of the run at this checkpoint.
    #[getter]
    fn step(&self) -> u64 {
        self.policy.step()
    }

    /// The env's id.
    #[getter]
    fn env_id(&self) -> Option<String> {
        self.policy.env_config().map(|e| e.id.clone())
    }

    /// The action bounds `(low, high)`.
    fn action_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (low, high) = self.policy.action_bounds();
        (
            PyArray1::from_slice(py, low),
            PyArray1::from_slice(py, high),
        )
    }

    /// The SAC variant it was trained with (`sac` or `sac-v`).
    #[getter]
    fn variant(&self) -> &'static str {
        self.policy.config().variant.name()
    }

    /// Writes the deterministic policy as an ONNX model to `path` (as `sacsim export`).
    fn export_onnx(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        crate::guard(move || {
            let info = self.policy.export_info(None);
            py.detach(|| self.policy.export_onnx(&path, &info))
                .map_err(sac_err)
        })
    }
}

/// The keys of the `[sac]` table, sorted.
#[pyfunction]
fn sac_keys() -> PyResult<Vec<String>> {
    let table = toml::Value::try_from(sacsim_sac::SacConfig::default())
        .map_err(|e| InternalError::new_err(e.to_string()))?;
    let mut keys: Vec<String> = table
        .as_table()
        .map(|t| t.keys().cloned().collect())
        .unwrap_or_default();
    keys.sort();
    Ok(keys)
}

/// The seed of copy `i` of a vectorised env reset with `seed` (as the Rust crate derives it).
#[pyfunction]
fn derive_seed(seed: u64, i: u64) -> u64 {
    sacsim_envs::derive_seed(seed, i)
}

/// Seconds per step of the Rust `VecEnv` alone (no Python in the loop): `steps` steps of
/// `num_envs` copies with the fixed actions `actions` (`num_envs x act_dim`), after a reset
/// with `seed`; for comparing the Python call's overhead in the same process.
#[pyfunction]
#[pyo3(signature = (num_envs, threads, actions, steps, seed=0, id=None, file=None, params=None))]
#[allow(clippy::too_many_arguments)]
fn time_rust_vec_step(
    py: Python<'_>,
    num_envs: usize,
    threads: usize,
    actions: PyReadonlyArray2<'_, f64>,
    steps: usize,
    seed: u64,
    id: Option<String>,
    file: Option<String>,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<f64> {
    let config = env_config(id, file, params)?;
    let mut venv = config
        .spec()
        .and_then(|s| s.make_vec(num_envs, threads))
        .map_err(env_err)?;
    let a: Vec<f64> = actions.as_array().iter().copied().collect();
    if a.len() != num_envs * venv.act_dim() {
        return Err(PyValueError::new_err(
            "actions: expected num_envs x act_dim values",
        ));
    }
    venv.reset(seed).map_err(env_err)?;
    py.detach(|| {
        let start = std::time::Instant::now();
        for _ in 0..steps {
            venv.step(&a).map_err(env_err)?;
        }
        Ok(start.elapsed().as_secs_f64() / steps.max(1) as f64)
    })
}

#[pymodule]
fn _sacsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(derive_seed, m)?)?;
    m.add_function(wrap_pyfunction!(time_rust_vec_step, m)?)?;
    m.add_class::<RawEnv>()?;
    m.add_class::<RawVecEnv>()?;
    m.add_class::<RawPolicy>()?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(spec_info, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_function(wrap_pyfunction!(train::resolve_run_config, m)?)?;
    m.add_function(wrap_pyfunction!(sac_keys, m)?)?;
    m.add("DivergedError", m.py().get_type::<DivergedError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    Ok(())
}

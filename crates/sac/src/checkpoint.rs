//! Checkpoints: every network and optimizer moment as safetensors (loadable from PyTorch), the
//! replay buffer as safetensors, and a JSON file with the config, counters, temperature,
//! generator states and environment snapshots.
//!
//! A checkpoint is written into a temporary folder, each file flushed to disk, and then renamed
//! to `checkpoints/step-NNNNNNNNN`: a crash at any point leaves either the complete folder or
//! none. Every file's size and FNV-1a hash are recorded in `state.json` and checked on load.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use safetensors::SafeTensors;
use serde::{Deserialize, Serialize};

use sacsim_envs::EnvConfig;

use crate::tensors::{
    TensorsIn, TensorsOut, le_bytes, load_network, load_tensor, serialize_tensors,
};
use crate::trainer::EnvFactory;
use crate::{Mlp, MlpWorkspace, SacConfig, SacError, SimRng, Trainer};

/// Format 4 is format 3's layout with every env parameter recorded resolved (defaults included),
/// so a changed default never changes a saved run's physics. Formats 3 and 2 are the same
/// layout, whose configs may leave parameters to the defaults of their time, which loading
/// fills in ([`EnvConfig::complete_old_run`]: the Reacher of format 2 ran on rapier, of format 3
/// on the chain engine). Format 2 kept the environment's config apart from the algorithm's (and
/// the action bounds); format 1 (the first release) named the env inside the config and is
/// converted on load.
const FORMAT: u32 = EnvConfig::RESOLVED_FORMAT;
const MODEL: &str = "model.safetensors";
const OPTIMIZER: &str = "optimizer.safetensors";
const REPLAY: &str = "replay.safetensors";
const STATE: &str = "state.json";

/// A checkpoint folder of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckpointInfo {
    /// Environment steps when it was saved.
    pub step: u64,
    /// The folder.
    pub path: PathBuf,
}

#[derive(Debug, Serialize, Deserialize)]
struct FileDigest {
    bytes: u64,
    fnv1a64: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct ReplayState {
    len: usize,
    cursor: usize,
}

/// `state.json`; `C` is the config's type (a raw map when converting format 1).
#[derive(Debug, Serialize, Deserialize)]
struct CheckpointStateOf<C> {
    format: u32,
    config: C,
    /// The environment (absent for a trainer built on a custom factory).
    #[serde(default)]
    env: Option<EnvConfig>,
    /// [`sacsim_envs::EnvRecord::fingerprint`] of the env it trained on (absent before the
    /// record existed, and for a custom factory's env).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    env_fingerprint: Option<String>,
    /// The action space's bounds, so a policy loads without building its environment.
    #[serde(default)]
    action_low: Vec<f64>,
    #[serde(default)]
    action_high: Vec<f64>,
    obs_dim: usize,
    act_dim: usize,
    env_steps: u64,
    episodes: u64,
    updates: u64,
    last_eval: Option<f64>,
    log_alpha: f32,
    alpha_adam: [f32; 2],
    adam_steps: BTreeMap<String, u64>,
    agent_rng: SimRng,
    venv: sacsim_envs::VecEnvSnapshot,
    replay: Option<ReplayState>,
    /// Metric sums since the last row (absent in checkpoints of the first release).
    #[serde(default)]
    metrics_since_row: crate::trainer::Accumulator,
    files: BTreeMap<String, FileDigest>,
}

type CheckpointState = CheckpointStateOf<SacConfig>;

use sacsim_envs::fnv1a64;

fn err(path: &Path, message: impl Into<String>) -> SacError {
    SacError::checkpoint(path, message)
}

fn write_synced(path: &Path, bytes: &[u8]) -> Result<FileDigest, SacError> {
    let mut f =
        std::fs::File::create(path).map_err(|e| err(path, format!("cannot create: {e}")))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(|e| err(path, format!("cannot write: {e}")))?;
    Ok(FileDigest {
        bytes: bytes.len() as u64,
        fnv1a64: fnv1a64(bytes),
    })
}

/// Reads a file and checks it against its recorded digest.
fn read_checked(
    dir: &Path,
    name: &str,
    files: &BTreeMap<String, FileDigest>,
) -> Result<Vec<u8>, SacError> {
    let path = dir.join(name);
    let bytes = std::fs::read(&path).map_err(|e| err(&path, format!("cannot read: {e}")))?;
    let digest = files
        .get(name)
        .ok_or_else(|| err(&path, "not listed in state.json"))?;
    if bytes.len() as u64 != digest.bytes {
        return Err(err(
            &path,
            format!(
                "truncated or corrupted: {} bytes, state.json recorded {}",
                bytes.len(),
                digest.bytes
            ),
        ));
    }
    if fnv1a64(&bytes) != digest.fnv1a64 {
        return Err(err(
            &path,
            "corrupted: content hash does not match state.json",
        ));
    }
    Ok(bytes)
}

/// The fingerprint of the env a checkpoint was trained on, if it records one.
pub fn saved_env_fingerprint(checkpoint_dir: &Path) -> Result<Option<String>, SacError> {
    Ok(read_state(&checkpoint_dir.join(STATE))?.env_fingerprint)
}

/// The complete checkpoints of a run, oldest first.
pub fn list_checkpoints(run_dir: &Path) -> Vec<CheckpointInfo> {
    let Ok(entries) = std::fs::read_dir(run_dir.join("checkpoints")) else {
        return Vec::new();
    };
    let mut out: Vec<CheckpointInfo> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let step = name.strip_prefix("step-")?.parse().ok()?;
            e.path().join(STATE).is_file().then(|| CheckpointInfo {
                step,
                path: e.path(),
            })
        })
        .collect();
    out.sort_by_key(|c| c.step);
    out
}

/// The newest complete checkpoint of a run.
pub fn latest_checkpoint(run_dir: &Path) -> Option<CheckpointInfo> {
    list_checkpoints(run_dir).pop()
}

impl Trainer {
    /// Saves a checkpoint under `run_dir/checkpoints/step-NNNNNNNNN` atomically and returns its
    /// folder. Only the newest checkpoint keeps the replay buffer; older ones keep their weights
    /// (for evaluation) and drop it.
    pub fn save_checkpoint(&self, run_dir: &Path) -> Result<PathBuf, SacError> {
        if let Some(d) = &self.diverged {
            return Err(err(run_dir, format!("not saved: {}", d.error())));
        }
        self.check_parameters()?;
        let root = run_dir.join("checkpoints");
        std::fs::create_dir_all(&root).map_err(|e| err(&root, format!("cannot create: {e}")))?;
        let final_dir = root.join(format!("step-{:09}", self.env_steps));
        if final_dir.join(STATE).is_file() {
            // Same step, same state: the run is deterministic.
            return Ok(final_dir);
        }
        let tmp = root.join(format!(
            ".tmp-step-{:09}-{}",
            self.env_steps,
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| err(&tmp, format!("cannot create: {e}")))?;

        let mut tensors = TensorsOut::default();
        let agent = self.agent.save(&mut tensors);
        let TensorsOut {
            model,
            optim,
            mut adam_steps,
        } = tensors;
        adam_steps.insert("log_alpha".into(), agent.alpha_adam_steps);
        let mut files = BTreeMap::new();
        let model_bytes = serialize_tensors(&model, &tmp.join(MODEL))?;
        files.insert(
            MODEL.to_string(),
            write_synced(&tmp.join(MODEL), &model_bytes)?,
        );
        drop(model_bytes);
        let optim_bytes = serialize_tensors(&optim, &tmp.join(OPTIMIZER))?;
        files.insert(
            OPTIMIZER.to_string(),
            write_synced(&tmp.join(OPTIMIZER), &optim_bytes)?,
        );

        let replay = if self.config.save_replay {
            let b = &self.buffer;
            let rows = b.len();
            let tensors: Vec<_> = b
                .columns()
                .into_iter()
                .map(|(name, shape, values)| (name.to_string(), shape, le_bytes(values)))
                .collect();
            let bytes = serialize_tensors(&tensors, &tmp.join(REPLAY))?;
            files.insert(REPLAY.to_string(), write_synced(&tmp.join(REPLAY), &bytes)?);
            Some(ReplayState {
                len: rows,
                cursor: b.cursor(),
            })
        } else {
            None
        };

        let state = CheckpointState {
            format: FORMAT,
            config: self.config.clone(),
            env: self.env.clone(),
            env_fingerprint: self.env_fingerprint.clone(),
            action_low: self.low.clone(),
            action_high: self.high.clone(),
            obs_dim: self.venv.obs_dim(),
            act_dim: self.venv.act_dim(),
            env_steps: self.env_steps,
            episodes: self.episodes,
            updates: agent.updates,
            last_eval: self.last_eval,
            log_alpha: agent.log_alpha,
            alpha_adam: agent.alpha_adam,
            adam_steps,
            agent_rng: agent.rng,
            venv: self.venv.snapshot(),
            replay,
            metrics_since_row: self.acc.clone(),
            files,
        };
        let json = serde_json::to_vec_pretty(&state).map_err(|e| err(&tmp, e.to_string()))?;
        write_synced(&tmp.join(STATE), &json)?;
        std::fs::rename(&tmp, &final_dir).map_err(|e| {
            err(
                &final_dir,
                format!("cannot move the finished checkpoint into place: {e}"),
            )
        })?;
        if let Ok(d) = std::fs::File::open(&root) {
            let _ = d.sync_all();
        }
        // Older checkpoints keep their weights; only the newest keeps the replay buffer.
        for old in list_checkpoints(run_dir) {
            if old.step != self.env_steps {
                let _ = std::fs::remove_file(old.path.join(REPLAY));
            }
        }
        Ok(final_dir)
    }

    /// Loads a checkpoint folder into a trainer that continues exactly where it was saved (with
    /// the replay buffer it kept). `factory` builds the environments for a custom environment;
    /// `None` uses the config's built-in one.
    pub fn load_checkpoint(
        dir: &Path,
        threads: usize,
        factory: Option<&EnvFactory>,
    ) -> Result<Trainer, SacError> {
        let state_path = dir.join(STATE);
        let state = read_state(&state_path)?;
        let mut trainer = match (factory, &state.env) {
            (Some(f), _) => {
                let mut t = Trainer::with_factory(state.config.clone(), threads, f)?;
                t.env = state.env.clone();
                t
            }
            (None, Some(env)) => Trainer::new(
                crate::RunConfig {
                    env: env.clone(),
                    sac: state.config.clone(),
                },
                threads,
            )
            .map_err(|e| err(&state_path, format!("cannot rebuild its environment: {e}")))?,
            (None, None) => {
                return Err(err(
                    &state_path,
                    "saved by a trainer on a custom environment factory: load it with that factory",
                ));
            }
        };
        if trainer.venv.obs_dim() != state.obs_dim || trainer.venv.act_dim() != state.act_dim {
            return Err(err(
                &state_path,
                format!(
                    "saved for {}-d observations and {}-d actions; the environment has {} and {}",
                    state.obs_dim,
                    state.act_dim,
                    trainer.venv.obs_dim(),
                    trainer.venv.act_dim()
                ),
            ));
        }
        let model_path = dir.join(MODEL);
        let model_bytes = read_checked(dir, MODEL, &state.files)?;
        let model = SafeTensors::deserialize(&model_bytes)
            .map_err(|e| err(&model_path, format!("not a valid safetensors file: {e}")))?;
        let optim_path = dir.join(OPTIMIZER);
        let optim_bytes = read_checked(dir, OPTIMIZER, &state.files)?;
        let optim = SafeTensors::deserialize(&optim_bytes)
            .map_err(|e| err(&optim_path, format!("not a valid safetensors file: {e}")))?;
        let tensors = TensorsIn {
            model,
            model_path: &model_path,
            optim,
            optim_path: &optim_path,
            adam_steps: &state.adam_steps,
        };
        let counters = crate::agent::AgentCounters {
            updates: state.updates,
            log_alpha: state.log_alpha,
            alpha_adam: state.alpha_adam,
            alpha_adam_steps: state.adam_steps.get("log_alpha").copied().unwrap_or(0),
            rng: state.agent_rng.clone(),
        };
        trainer.agent.load(&tensors, &counters)?;

        let Some(rs) = &state.replay else {
            return Err(err(
                dir,
                "saved without its replay buffer (save_replay = false): a resume would not continue the same run",
            ));
        };
        if !dir.join(REPLAY).is_file() {
            return Err(err(
                dir,
                "its replay buffer was pruned (only the newest checkpoint keeps one): resume from the newest",
            ));
        }
        let path = dir.join(REPLAY);
        let bytes = read_checked(dir, REPLAY, &state.files)?;
        let st = SafeTensors::deserialize(&bytes)
            .map_err(|e| err(&path, format!("not a valid safetensors file: {e}")))?;
        trainer.buffer.load_columns(
            rs.len,
            rs.cursor,
            |name, shape, out| load_tensor(&st, &path, name, shape, out),
            |capacity| {
                err(
                    &path,
                    format!("{} transitions exceed buffer_size {capacity}", rs.len),
                )
            },
        )?;
        trainer
            .venv
            .restore(&state.venv)
            .map_err(|e| err(&state_path, e.to_string()))?;
        trainer.env_steps = state.env_steps;
        trainer.episodes = state.episodes;
        trainer.last_eval = state.last_eval;
        trainer.acc = state.metrics_since_row;
        trainer.check_parameters()?;
        Ok(trainer)
    }
}

/// Reads and checks `state.json`, converting the first release's format 1.
fn read_state(state_path: &Path) -> Result<CheckpointState, SacError> {
    let text = std::fs::read(state_path).map_err(|e| {
        err(
            state_path,
            format!("cannot read: {e} (is this a sacsim checkpoint?)"),
        )
    })?;
    // Numbers are read from the text directly (never through `serde_json::Value`, which
    // would round the generators' 128-bit states to f64).
    #[derive(Deserialize)]
    struct FormatOnly {
        format: u32,
    }
    let corrupted = |e: serde_json::Error| {
        err(
            state_path,
            format!("corrupted or not a sacsim checkpoint: {e}"),
        )
    };
    let format = serde_json::from_slice::<FormatOnly>(&text)
        .map_err(corrupted)?
        .format;
    let mut state: CheckpointState = match format {
        FORMAT => serde_json::from_slice(&text).map_err(corrupted)?,
        // Formats 2 and 3 are format 4's layout, from before every parameter was recorded.
        2 | 3 => {
            let mut state: CheckpointState = serde_json::from_slice(&text).map_err(corrupted)?;
            state.format = FORMAT;
            state
        }
        1 => {
            // Format 1 named the env inside the config (`env`, `reacher_substeps`).
            let old: CheckpointStateOf<serde_json::Map<String, serde_json::Value>> =
                serde_json::from_slice(&text).map_err(corrupted)?;
            let mut config = old.config;
            let id = config
                .remove("env")
                .and_then(|v| v.as_str().map(str::to_string))
                .ok_or_else(|| err(state_path, "format 1 checkpoint without config.env"))?;
            let substeps = config.remove("reacher_substeps");
            let mut env = EnvConfig::id(id.clone());
            if id == "reacher"
                && let Some(n) = substeps.and_then(|v| v.as_i64())
            {
                env.params
                    .insert("substeps".into(), toml::Value::Integer(n));
            }
            let config: SacConfig =
                serde_json::from_value(serde_json::Value::Object(config)).map_err(corrupted)?;
            CheckpointStateOf {
                format: FORMAT,
                config,
                env: Some(env),
                env_fingerprint: None,
                action_low: old.action_low,
                action_high: old.action_high,
                obs_dim: old.obs_dim,
                act_dim: old.act_dim,
                env_steps: old.env_steps,
                episodes: old.episodes,
                updates: old.updates,
                last_eval: old.last_eval,
                log_alpha: old.log_alpha,
                alpha_adam: old.alpha_adam,
                adam_steps: old.adam_steps,
                agent_rng: old.agent_rng,
                venv: old.venv,
                replay: old.replay,
                metrics_since_row: old.metrics_since_row,
                files: old.files,
            }
        }
        f => {
            return Err(err(
                state_path,
                format!(
                    "checkpoint format {f}: this sacsim reads formats 1 to {FORMAT} (a newer sacsim wrote it?)"
                ),
            ));
        }
    };
    if let Some(env) = &mut state.env {
        env.complete_old_run(format);
    }
    state
        .config
        .validate()
        .map_err(|e| err(state_path, e.to_string()))?;
    Ok(state)
}

/// The checkpoint of `run_dir` saved at `step`, or the newest (`None`).
pub fn find_checkpoint(run_dir: &Path, step: Option<u64>) -> Result<CheckpointInfo, SacError> {
    let all = list_checkpoints(run_dir);
    match step {
        None => all.into_iter().last().ok_or_else(|| {
            err(
                run_dir,
                "has no complete checkpoint (is it a sacsim run folder?)",
            )
        }),
        Some(s) => {
            let steps: Vec<String> = all.iter().map(|c| c.step.to_string()).collect();
            all.into_iter().find(|c| c.step == s).ok_or_else(|| {
                err(
                    run_dir,
                    format!(
                        "has no checkpoint at step {s} (checkpoints: {})",
                        if steps.is_empty() {
                            "none".to_string()
                        } else {
                            steps.join(", ")
                        }
                    ),
                )
            })
        }
    }
}

/// A trained policy on its own: the actor of a checkpoint, without a trainer, replay buffer or
/// environment. `act` gives the deterministic action (`tanh` of the mean) scaled to the
/// environment's action bounds, for batches of observations.
///
/// ```no_run
/// let mut policy = sacsim_sac::Policy::load("runs/my-run".as_ref(), None).unwrap();
/// let obs = vec![0.0; policy.obs_dim()];
/// let mut action = vec![0.0; policy.act_dim()];
/// policy.act(&obs, 1, &mut action);
/// ```
#[derive(Debug)]
pub struct Policy {
    actor: Mlp,
    ws: MlpWorkspace,
    rows: usize,
    obs_buf: Vec<f32>,
    act_buf: Vec<f32>,
    low: Vec<f64>,
    high: Vec<f64>,
    config: SacConfig,
    env: Option<EnvConfig>,
    step: u64,
    path: PathBuf,
}

impl Policy {
    /// The policy of `run_dir`'s checkpoint at `step` (`None`: the newest).
    pub fn load(run_dir: &Path, step: Option<u64>) -> Result<Self, SacError> {
        Self::load_checkpoint(&find_checkpoint(run_dir, step)?.path)
    }

    /// The policy of one checkpoint folder.
    pub fn load_checkpoint(dir: &Path) -> Result<Self, SacError> {
        let state_path = dir.join(STATE);
        let state = read_state(&state_path)?;
        let (od, ad) = (state.obs_dim, state.act_dim);
        let (low, high) = if state.action_low.len() == ad && state.action_high.len() == ad {
            (state.action_low.clone(), state.action_high.clone())
        } else {
            // Format 1 kept no bounds: build one copy of the environment to read them.
            let env = state.env.as_ref().ok_or_else(|| {
                err(
                    &state_path,
                    "keeps neither the action bounds nor the environment",
                )
            })?;
            let e = env.spec()?.make()?;
            (e.action_space().low.clone(), e.action_space().high.clone())
        };
        let mut sizes = vec![od];
        sizes.extend(&state.config.hidden);
        sizes.push(2 * ad);
        let mut actor = Mlp::new("actor", &sizes, &mut sacsim_envs::rng_from_seed(0));
        let model_path = dir.join(MODEL);
        let bytes = read_checked(dir, MODEL, &state.files)?;
        let model = SafeTensors::deserialize(&bytes)
            .map_err(|e| err(&model_path, format!("not a valid safetensors file: {e}")))?;
        load_network(&model, &model_path, &mut actor, |n| &mut n.params, "")?;
        if !actor.is_finite() {
            return Err(err(&model_path, "the actor holds a non-finite weight"));
        }
        Ok(Policy {
            ws: actor.workspace(1),
            rows: 1,
            obs_buf: vec![0.0; od],
            act_buf: vec![0.0; ad],
            actor,
            low,
            high,
            config: state.config,
            env: state.env,
            step: state.env_steps,
            path: dir.to_path_buf(),
        })
    }

    /// Checks that the policy fits the env of `spec`: its observation and action dimensions
    /// are the env's, or the error naming both shapes.
    pub fn check_fits(&self, spec: &sacsim_envs::EnvSpec) -> Result<(), SacError> {
        if (self.obs_dim(), self.act_dim()) == (spec.obs_dim, spec.act_dim)
            && self.low.len() == spec.act_dim
        {
            return Ok(());
        }
        Err(SacError::ShapeMismatch {
            policy: self.path.display().to_string(),
            env: spec.id.clone(),
            policy_obs: self.obs_dim(),
            policy_act: self.act_dim(),
            env_obs: spec.obs_dim,
            env_act: spec.act_dim,
        })
    }

    /// Observation dimension.
    pub fn obs_dim(&self) -> usize {
        self.actor.inputs()
    }

    /// Action dimension.
    pub fn act_dim(&self) -> usize {
        self.actor.outputs() / 2
    }

    /// The action bounds `(low, high)`.
    pub fn action_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }

    /// The algorithm config of the run.
    pub fn config(&self) -> &SacConfig {
        &self.config
    }

    /// The environment it was trained on (`None` for a custom factory).
    pub fn env_config(&self) -> Option<&EnvConfig> {
        self.env.as_ref()
    }

    /// Environment steps of the run when the checkpoint was saved.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// The checkpoint folder.
    pub fn checkpoint_path(&self) -> &Path {
        &self.path
    }

    /// The actor network.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }

    /// Deterministic actions in `[-1, 1]` for `rows` observations (`rows x obs_dim`).
    pub fn act_normalized(&mut self, obs: &[f64], rows: usize, out: &mut [f32]) {
        let (od, ad) = (self.obs_dim(), self.act_dim());
        if rows > self.rows {
            self.ws = self.actor.workspace(rows);
            self.rows = rows;
            self.obs_buf = vec![0.0; rows * od];
            self.act_buf = vec![0.0; rows * ad];
        }
        for (d, s) in self.obs_buf.iter_mut().zip(&obs[..rows * od]) {
            *d = *s as f32;
        }
        let y = self
            .actor
            .forward(&self.obs_buf[..rows * od], rows, &mut self.ws);
        crate::policy::deterministic_action(y, ad, rows, out);
    }

    /// Deterministic actions scaled to the environment's bounds, `rows x act_dim`.
    pub fn act(&mut self, obs: &[f64], rows: usize, out: &mut [f64]) {
        let ad = self.act_dim();
        let mut buf = std::mem::take(&mut self.act_buf);
        if buf.len() < rows * ad {
            buf.resize(rows * ad, 0.0);
        }
        self.act_normalized(obs, rows, &mut buf[..rows * ad]);
        crate::scale_actions(
            &buf[..rows * ad],
            &self.low,
            &self.high,
            &mut out[..rows * ad],
        );
        self.act_buf = buf;
    }

    /// The actor's weights by their safetensors names (`actor.fc1.weight`, ...), with shapes.
    pub fn tensors(&self) -> Vec<(String, Vec<usize>, Vec<f32>)> {
        self.actor
            .tensors()
            .into_iter()
            .map(|(name, shape, off, len)| {
                (name, shape, self.actor.params[off..off + len].to_vec())
            })
            .collect()
    }
}

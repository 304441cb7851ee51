//! The environment registry: every environment by id, with its spaces, episode length,
//! thresholds, hyperparameter preset and constructor (Gymnasium's `register`/`make`).
//!
//! A native environment registers itself with one line in [`BUILTIN`]; an env spec file in
//! `assets/envs/` is registered by being there (the files are compiled in); any other spec file
//! loads by path ([`EnvConfig::file`]); and a library user or a test adds its own with
//! [`register`].

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, LazyLock, RwLock};

use crate::{Env, EnvError, VecEnv};

/// Parameters of an environment: the `[env]` table of a run config without `id` and `file`.
pub type EnvParams = BTreeMap<String, toml::Value>;

/// Builds one fully configured (time-limited) copy of an environment.
pub type EnvConstructor = Arc<dyn Fn() -> Result<Box<dyn Env>, EnvError> + Send + Sync>;

/// Turns parameters into a bound [`EnvSpec`] (or the error naming the bad parameter).
pub type EnvEntry = Arc<dyn Fn(&EnvParams) -> Result<EnvSpec, EnvError> + Send + Sync>;

/// Everything known about an environment with its parameters bound: what `sacsim envs` lists,
/// what a trainer needs to pick its preset, and the constructor of its copies.
#[derive(Clone)]
pub struct EnvSpec {
    /// The id (`pendulum`, `reach-arm7`, ...).
    pub id: String,
    /// Other names it answers to (`Pendulum-v1`).
    pub aliases: Vec<String>,
    /// One line about it.
    pub summary: String,
    /// Where it comes from: the Rust module or the spec file.
    pub source: String,
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// Episodes are truncated after this many steps.
    pub max_episode_steps: usize,
    /// Mean evaluation return at which the task counts as solved.
    pub reward_threshold: Option<f64>,
    /// The task's success criterion: `is_success` while the goal distance is below this (m).
    pub success_threshold: Option<f64>,
    /// The parameters it accepts, with the values bound in this spec.
    pub params: EnvParams,
    /// Every resolved value that defines its physics and task (defaults included), as a run's
    /// [`crate::EnvRecord`] keeps them.
    pub physics: EnvParams,
    /// The files it is built from (spec file, robot file), with their text as loaded.
    pub sources: Vec<crate::SourceFile>,
    /// Hyperparameters of the environment's SAC preset, as `[sac]` keys over the defaults.
    pub preset: toml::Table,
    /// Reward scale of the `sac-v` preset (fixed temperature 1).
    pub sac_v_reward_scale: f64,
    /// Builds a copy.
    pub constructor: EnvConstructor,
}

impl std::fmt::Debug for EnvSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvSpec")
            .field("id", &self.id)
            .field("source", &self.source)
            .field("obs_dim", &self.obs_dim)
            .field("act_dim", &self.act_dim)
            .field("max_episode_steps", &self.max_episode_steps)
            .field("params", &self.params)
            .finish()
    }
}

impl EnvSpec {
    /// A time-limited copy, checked against the spec's dimensions.
    pub fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        let env = (self.constructor)()?;
        let (od, ad) = (env.observation_space().dim(), env.action_space().dim());
        if (od, ad) != (self.obs_dim, self.act_dim) {
            return Err(EnvError::BadSpec {
                source_name: self.id.clone(),
                key: "constructor".into(),
                message: format!(
                    "built a {od}-d observation and {ad}-d action: the spec says {} and {}",
                    self.obs_dim, self.act_dim
                ),
            });
        }
        Ok(env)
    }

    /// `num_envs` copies.
    pub fn make_many(&self, num_envs: usize) -> Result<Vec<Box<dyn Env>>, EnvError> {
        (0..num_envs).map(|_| self.make()).collect()
    }

    /// A [`VecEnv`] of `num_envs` copies stepped on `threads` threads.
    pub fn make_vec(&self, num_envs: usize, threads: usize) -> Result<VecEnv, EnvError> {
        VecEnv::new(self.make_many(num_envs)?, threads)
    }

    /// Whether `name` is this spec's id or an alias (case-insensitive).
    pub fn answers_to(&self, name: &str) -> bool {
        self.id.eq_ignore_ascii_case(name)
            || self.aliases.iter().any(|a| a.eq_ignore_ascii_case(name))
    }
}

/// Reads an environment's parameters by name and type; [`ParamReader::finish`] refuses the
/// ones nobody read. Errors name the env and the key.
#[derive(Debug)]
pub struct ParamReader<'a> {
    env: &'a str,
    params: &'a EnvParams,
    read: Vec<&'a str>,
    bound: EnvParams,
}

impl<'a> ParamReader<'a> {
    /// Reads `params` of env `env`.
    pub fn new(env: &'a str, params: &'a EnvParams) -> Self {
        ParamReader {
            env,
            params,
            read: Vec::new(),
            bound: EnvParams::new(),
        }
    }

    fn bad(&self, key: &str, message: String) -> EnvError {
        EnvError::BadSpec {
            source_name: format!("env '{}'", self.env),
            key: key.to_string(),
            message,
        }
    }

    /// A whole number in `min..=max`.
    pub fn usize(
        &mut self,
        key: &'static str,
        default: usize,
        (min, max): (usize, usize),
    ) -> Result<usize, EnvError> {
        self.read.push(key);
        let v = match self.params.get(key) {
            None => default,
            Some(toml::Value::Integer(i)) if *i >= min as i64 && *i as u64 <= max as u64 => {
                *i as usize
            }
            Some(other) => {
                return Err(self.bad(
                    key,
                    format!("is {other}: expected a whole number from {min} to {max}"),
                ));
            }
        };
        self.bound
            .insert(key.into(), toml::Value::Integer(v as i64));
        Ok(v)
    }

    /// A finite number.
    pub fn f64(&mut self, key: &'static str, default: f64) -> Result<f64, EnvError> {
        self.read.push(key);
        let v = match self.params.get(key) {
            None => default,
            Some(toml::Value::Float(f))
                if f.is_finite() && f.abs() <= sacsim_sim::MAX_MAGNITUDE =>
            {
                *f
            }
            Some(toml::Value::Integer(i)) if (*i as f64).abs() <= sacsim_sim::MAX_MAGNITUDE => {
                *i as f64
            }
            Some(other) => {
                return Err(self.bad(
                    key,
                    format!(
                        "is {other}: expected a finite number of magnitude at most {:e}",
                        sacsim_sim::MAX_MAGNITUDE
                    ),
                ));
            }
        };
        self.bound.insert(key.into(), toml::Value::Float(v));
        Ok(v)
    }

    /// One of the names in `allowed`.
    pub fn choice(
        &mut self,
        key: &'static str,
        default: &'static str,
        allowed: &[&'static str],
    ) -> Result<&'static str, EnvError> {
        self.read.push(key);
        let v = match self.params.get(key) {
            None => default,
            Some(toml::Value::String(s)) if allowed.contains(&s.as_str()) => allowed
                .iter()
                .copied()
                .find(|a| a == s)
                .expect("just checked"),
            Some(other) => {
                return Err(self.bad(
                    key,
                    format!("is {other}: expected one of \"{}\"", allowed.join("\", \"")),
                ));
            }
        };
        self.bound.insert(key.into(), toml::Value::String(v.into()));
        Ok(v)
    }

    /// Refuses any parameter not read; returns the bound values.
    pub fn finish(self) -> Result<EnvParams, EnvError> {
        if let Some(k) = self
            .params
            .keys()
            .find(|k| !self.read.contains(&k.as_str()))
        {
            let accepted = if self.read.is_empty() {
                "it takes no parameters".to_string()
            } else {
                format!("accepted: {}", self.read.join(", "))
            };
            return Err(self.bad(k, format!("unknown parameter ({accepted})")));
        }
        Ok(self.bound)
    }
}

impl std::fmt::Debug for Registration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Registration")
            .field("id", &self.id)
            .field("aliases", &self.aliases)
            .finish()
    }
}

/// Fills in, for a run saved in format `format` (checkpoint and run folder formats share
/// their numbers), the parameters such a run left unnamed with the values they meant then.
pub type OldRunDefaults = fn(format: u32, params: &mut EnvParams);

/// A registered environment: its id and aliases, and how to bind parameters.
#[derive(Clone)]
pub struct Registration {
    /// The id.
    pub id: String,
    /// Other names.
    pub aliases: Vec<String>,
    /// Binds parameters.
    pub entry: EnvEntry,
    /// What runs saved before every parameter was recorded resolved (formats before 4) meant by
    /// the parameters they left out, if a default of this env has changed since.
    pub old_run_defaults: Option<OldRunDefaults>,
    /// Its recorded reference trajectories, if it has any.
    pub reference: Option<crate::golden::Reference>,
}

impl Registration {
    /// A registration of `id` whose `entry` binds parameters into a spec.
    pub fn new(
        id: impl Into<String>,
        entry: impl Fn(&EnvParams) -> Result<EnvSpec, EnvError> + Send + Sync + 'static,
    ) -> Self {
        Registration {
            id: id.into(),
            aliases: Vec::new(),
            entry: Arc::new(entry),
            old_run_defaults: None,
            reference: None,
        }
    }

    /// With recorded reference trajectories ([`crate::golden::Reference`]).
    pub fn with_reference(mut self, reference: crate::golden::Reference) -> Self {
        self.reference = Some(reference);
        self
    }

    /// With the defaults of its runs saved in older formats ([`OldRunDefaults`]).
    pub fn with_old_run_defaults(mut self, defaults: OldRunDefaults) -> Self {
        self.old_run_defaults = Some(defaults);
        self
    }

    /// With aliases.
    pub fn with_aliases(mut self, aliases: &[&str]) -> Self {
        self.aliases = aliases.iter().map(|s| s.to_string()).collect();
        self
    }

    /// The spec with default parameters.
    pub fn default_spec(&self) -> Result<EnvSpec, EnvError> {
        (self.entry)(&EnvParams::new())
    }
}

/// The native environments: one line each.
const BUILTIN: &[fn() -> Registration] = &[
    crate::pendulum::registration,
    crate::reacher::registration,
    crate::pusher::registration,
];

static REGISTRY: LazyLock<RwLock<Vec<Registration>>> = LazyLock::new(|| {
    let mut all: Vec<Registration> = BUILTIN.iter().map(|r| r()).collect();
    all.extend(crate::reach::shipped_registrations());
    RwLock::new(all)
});

/// Adds an environment. Refused if its id or an alias is taken.
pub fn register(registration: Registration) -> Result<(), EnvError> {
    let mut all = REGISTRY.write().unwrap_or_else(|e| e.into_inner());
    let names = std::iter::once(&registration.id).chain(&registration.aliases);
    for name in names {
        if all.iter().any(|r| {
            r.id.eq_ignore_ascii_case(name)
                || r.aliases.iter().any(|a| a.eq_ignore_ascii_case(name))
        }) {
            return Err(EnvError::BadSpec {
                source_name: format!("env '{}'", registration.id),
                key: "id".into(),
                message: format!("'{name}' is already registered"),
            });
        }
    }
    all.push(registration);
    Ok(())
}

/// Every registration, in registration order.
pub fn registrations() -> Vec<Registration> {
    REGISTRY.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// The registered ids, comma-separated (for error messages).
pub fn registered_ids() -> String {
    registrations()
        .iter()
        .map(|r| r.id.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The registration answering to `name` (id or alias, case-insensitive).
pub fn lookup(name: &str) -> Result<Registration, EnvError> {
    registrations()
        .into_iter()
        .find(|r| {
            r.id.eq_ignore_ascii_case(name)
                || r.aliases.iter().any(|a| a.eq_ignore_ascii_case(name))
        })
        .ok_or_else(|| EnvError::UnknownEnv {
            id: name.to_string(),
            known: registered_ids(),
        })
}

/// The spec of registered env `name` with `params` bound.
pub fn spec(name: &str, params: &EnvParams) -> Result<EnvSpec, EnvError> {
    (lookup(name)?.entry)(params)
}

/// One time-limited copy of registered env `name` with `params`.
pub fn make(name: &str, params: &EnvParams) -> Result<Box<dyn Env>, EnvError> {
    spec(name, params)?.make()
}

/// A [`VecEnv`] of `num_envs` copies of registered env `name`, on `threads` threads.
pub fn make_vec(
    name: &str,
    params: &EnvParams,
    num_envs: usize,
    threads: usize,
) -> Result<VecEnv, EnvError> {
    spec(name, params)?.make_vec(num_envs, threads)
}

/// Which environment a run trains on: the `[env]` table of a run config. `id` names a
/// registered env; `file`, if given, is an env spec file loaded by path instead (its own `id`
/// then names it). Every other key is a parameter.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnvConfig {
    /// Registered id, or the spec file's id.
    pub id: String,
    /// An env spec file (absolute, so the run folder works from any directory).
    pub file: Option<PathBuf>,
    /// Parameters.
    pub params: EnvParams,
}

impl EnvConfig {
    /// Registered env `id` with default parameters.
    pub fn id(id: impl Into<String>) -> Self {
        EnvConfig {
            id: id.into(),
            ..Self::default()
        }
    }

    /// The first format of checkpoints and run folders whose configs record every parameter of
    /// their env resolved (defaults included): a run of this format never changes physics when
    /// a default changes.
    pub const RESOLVED_FORMAT: u32 = 4;

    /// This config with every parameter its env binds recorded, defaults included (the spec's
    /// [`EnvSpec::params`]): what a run saves, so that a later change of a default cannot
    /// change the physics it resumes or evaluates on. A spec file's env binds only the
    /// overrides given: its physics is bound by the run's copy of the file and its record
    /// ([`crate::EnvRecord`]), and pinning the file's values here would override an edit the
    /// user makes to the file. A parameter given here that the spec does not echo (an env
    /// registered by a library user may bind without reporting) is kept as given.
    pub fn resolved(&self, spec: &EnvSpec) -> EnvConfig {
        let mut params = spec.params.clone();
        for (k, v) in &self.params {
            params.entry(k.clone()).or_insert_with(|| v.clone());
        }
        EnvConfig {
            id: self.id.clone(),
            file: self.file.clone(),
            params,
        }
    }

    /// Completes the config of a run saved in `format` (before [`Self::RESOLVED_FORMAT`]) with
    /// what it meant by the parameters it left out, as its env's registration says
    /// ([`Registration::old_run_defaults`]): the Reacher of a format 1 or 2 run trained on
    /// rapier, of a format 3 run on the chain engine. Any other config is unchanged.
    pub fn complete_old_run(&mut self, format: u32) {
        if format >= Self::RESOLVED_FORMAT || self.file.is_some() {
            return;
        }
        if let Some(defaults) = lookup(&self.id).ok().and_then(|r| r.old_run_defaults) {
            defaults(format, &mut self.params);
        }
    }

    /// The spec with this config's parameters bound.
    pub fn spec(&self) -> Result<EnvSpec, EnvError> {
        match &self.file {
            Some(path) => crate::reach::load_spec_file(path, &self.params),
            None => spec(&self.id, &self.params),
        }
    }

    /// The `[env]` table.
    pub fn to_table(&self) -> toml::Table {
        let mut t = toml::Table::new();
        t.insert("id".into(), toml::Value::String(self.id.clone()));
        if let Some(f) = &self.file {
            t.insert("file".into(), toml::Value::String(f.display().to_string()));
        }
        for (k, v) in &self.params {
            t.insert(k.clone(), v.clone());
        }
        t
    }

    /// Reads an `[env]` table; `source` names it in errors.
    pub fn from_table(table: &toml::Table, source: &str) -> Result<Self, EnvError> {
        let bad = |key: &str, message: &str| EnvError::BadSpec {
            source_name: source.to_string(),
            key: format!("env.{key}"),
            message: message.to_string(),
        };
        let mut config = EnvConfig::default();
        for (k, v) in table {
            match k.as_str() {
                "id" => {
                    config.id = v
                        .as_str()
                        .ok_or_else(|| bad("id", "expected a string such as \"pendulum\""))?
                        .to_string()
                }
                "file" => {
                    config.file =
                        Some(PathBuf::from(v.as_str().ok_or_else(|| {
                            bad("file", "expected the path of an env spec file")
                        })?))
                }
                _ => {
                    config.params.insert(k.clone(), v.clone());
                }
            }
        }
        if config.id.is_empty() && config.file.is_none() {
            return Err(bad(
                "id",
                "missing: expected the env's id (see `sacsim envs`)",
            ));
        }
        Ok(config)
    }
}

impl serde::Serialize for EnvConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_table().serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for EnvConfig {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(d)?;
        EnvConfig::from_table(&table, "[env]").map_err(serde::de::Error::custom)
    }
}

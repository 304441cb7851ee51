//! Every hyperparameter of a run in one struct, its presets, overrides and checks.

use serde::{Deserialize, Serialize};

use sacsim_envs::{EnvConfig, EnvSpec};

use crate::SacError;

/// Which SAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Twin Q critics with Polyak targets and automatic temperature (Haarnoja et al. 2018b).
    Sac,
    /// The original formulation with a state-value network and its Polyak target
    /// (Haarnoja et al. 2018a).
    SacV,
}

impl Variant {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Sac => "sac",
            Variant::SacV => "sac-v",
        }
    }
}

impl std::str::FromStr for Variant {
    type Err = SacError;
    fn from_str(s: &str) -> Result<Self, SacError> {
        match s {
            "sac" => Ok(Variant::Sac),
            "sac-v" | "sacv" => Ok(Variant::SacV),
            _ => Err(SacError::Config {
                key: "variant".into(),
                message: format!("'{s}' is not a variant: expected sac or sac-v"),
            }),
        }
    }
}

/// The entropy target of the automatic temperature: `auto` (`-dim(A)`, SB3's and CleanRL's
/// default) or a number. Written as `"auto"` or a number in TOML; a trainer resolves `auto`
/// against its environment, so a run folder's `config.toml` holds the number it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetEntropy {
    /// `-dim(A)`.
    Auto,
    /// This value.
    Value(f64),
}

impl TargetEntropy {
    /// The value for an action space of `act_dim` dimensions.
    pub fn resolve(self, act_dim: usize) -> f64 {
        match self {
            TargetEntropy::Auto => -(act_dim as f64),
            TargetEntropy::Value(v) => v,
        }
    }
}

impl Serialize for TargetEntropy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TargetEntropy::Auto => s.serialize_str("auto"),
            TargetEntropy::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for TargetEntropy {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Float(f64),
            Int(i64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Float(v) => Ok(TargetEntropy::Value(v)),
            Raw::Int(v) => Ok(TargetEntropy::Value(v as f64)),
            Raw::Text(t) if t == "auto" => Ok(TargetEntropy::Auto),
            Raw::Text(t) => t.trim().parse().map(TargetEntropy::Value).map_err(|_| {
                serde::de::Error::custom(format!(
                    "target_entropy '{t}': expected \"auto\" (meaning -dim(A)) or a number"
                ))
            }),
        }
    }
}

/// Every hyperparameter of a training run (the `[sac]` table of a run config; the environment
/// is the `[env]` table, [`RunConfig`]). Defaults follow Stable-Baselines3 where SB3 and
/// CleanRL agree; where they differ the field says which it follows. Per-environment presets
/// come from the environment's spec ([`SacConfig::preset_for`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SacConfig {
    /// Algorithm variant. Default `sac`.
    pub variant: Variant,
    /// Seed of every random source (networks, noise, minibatches, env copies). Default 0.
    pub seed: u64,
    /// Environment steps (transitions, summed over copies) to train for.
    pub total_steps: u64,
    /// Environment copies stepped together. Default 1 (SB3 and CleanRL).
    pub num_envs: usize,
    /// Replay capacity in transitions. Default 1,000,000.
    pub buffer_size: usize,
    /// Minibatch size. Default 256.
    pub batch_size: usize,
    /// Discount. Default 0.99.
    pub gamma: f64,
    /// Polyak coefficient of the target networks. Default 0.005.
    pub tau: f64,
    /// Environment steps of uniform random actions before learning starts. SB3 uses 100,
    /// CleanRL 5,000; the presets choose.
    pub learning_starts: u64,
    /// Actor learning rate. Default 3e-4.
    pub actor_lr: f64,
    /// Critic (and value network) learning rate. Default 3e-4 (SB3; CleanRL uses 1e-3).
    pub critic_lr: f64,
    /// Temperature learning rate. Default 3e-4 (SB3; CleanRL uses the critic's 1e-3).
    pub alpha_lr: f64,
    /// Adam beta1. Default 0.9.
    pub adam_beta1: f64,
    /// Adam beta2. Default 0.999.
    pub adam_beta2: f64,
    /// Adam epsilon. Default 1e-8.
    pub adam_eps: f64,
    /// Hidden layer widths of every network. Default `[256, 256]`.
    pub hidden: Vec<usize>,
    /// Gradient updates per environment step (update-to-data ratio). Default 1. Fractions
    /// and ratios above 1 are exact: after `k` transitions past `learning_starts`, exactly
    /// `floor(k * updates_per_step)` updates have run.
    pub updates_per_step: f64,
    /// One actor (and temperature) step every this many critic updates, in both variants.
    /// Default 1 (SB3). CleanRL's `policy_frequency = k` instead takes `k` actor steps every
    /// `k` updates (the same number of actor steps, delayed); this is TD3's delayed policy
    /// update. Old configs' `policy_frequency` is read as this key.
    #[serde(alias = "policy_frequency")]
    pub actor_update_interval: u64,
    /// Polyak update every this many critic updates. Default 1.
    pub target_update_interval: u64,
    /// Learn the temperature toward `target_entropy`; else keep `alpha` fixed. Default true.
    pub autotune: bool,
    /// Initial (or fixed) temperature. Default 1.0 (SB3's and CleanRL's `log_alpha = 0`).
    pub alpha: f64,
    /// Entropy target of the automatic temperature. Default `auto`: `-dim(A)`.
    pub target_entropy: TargetEntropy,
    /// Lower clamp of the policy's log standard deviation. Default -5 (CleanRL; SB3 uses -20).
    pub log_std_min: f64,
    /// Upper clamp. Default 2.
    pub log_std_max: f64,
    /// Rewards are multiplied by this in the Q target (both variants). Default 1; the `sac-v`
    /// preset's fixed temperature relies on it.
    pub reward_scale: f64,
    /// Evaluate every this many environment steps (0: never). Default 5,000.
    pub eval_interval: u64,
    /// Episodes per evaluation, with the deterministic policy. Default 10.
    pub eval_episodes: usize,
    /// Report metrics every this many environment steps. Default 1,000.
    pub log_interval: u64,
    /// Save a checkpoint every this many environment steps (0: only at the end). Default 10,000.
    pub checkpoint_interval: u64,
    /// Keep the replay buffer in checkpoints (needed for a bit-identical resume). Default true.
    pub save_replay: bool,
}

/// The most environment copies (`num_envs`, and `eval_episodes`, which are stepped as copies).
pub const MAX_NUM_ENVS: usize = 65_536;
/// The largest minibatch.
pub const MAX_BATCH_SIZE: usize = 1 << 20;
/// The largest replay buffer, in transitions (a buffer that the machine cannot hold is refused
/// when it is allocated, below this).
pub const MAX_BUFFER_SIZE: usize = 1 << 32;
/// The most hidden layers.
pub const MAX_LAYERS: usize = 64;
/// The widest hidden layer.
pub const MAX_WIDTH: usize = 65_536;

/// Keys of the first release's flat config that belonged to the environment.
const OLD_ENV_KEYS: [&str; 2] = ["env", "reacher_substeps"];

/// The variant named by `variant=...` among `KEY=VALUE` overrides, if any (the preset depends
/// on it, so it is read before the others are applied).
pub fn variant_override<'a>(
    sets: impl IntoIterator<Item = &'a str>,
) -> Result<Option<Variant>, SacError> {
    let mut found = None;
    for kv in sets {
        if let Some((k, v)) = kv.split_once('=')
            && k.trim() == "variant"
        {
            found = Some(v.trim().parse()?);
        }
    }
    Ok(found)
}

/// Keys renamed since the first release: `(old, new)`. Old run folders' configs still load.
const RENAMED_KEYS: [(&str, &str); 1] = [("policy_frequency", "actor_update_interval")];

fn current_key(key: &str) -> &str {
    RENAMED_KEYS
        .iter()
        .find(|(old, _)| *old == key)
        .map_or(key, |(_, new)| new)
}

impl Default for SacConfig {
    /// The defaults before any environment's preset: SB3's where SB3 and CleanRL agree.
    fn default() -> Self {
        SacConfig {
            variant: Variant::Sac,
            seed: 0,
            total_steps: 1_000_000,
            num_envs: 1,
            buffer_size: 1_000_000,
            batch_size: 256,
            gamma: 0.99,
            tau: 0.005,
            learning_starts: 5_000,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            alpha_lr: 3e-4,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            hidden: vec![256, 256],
            updates_per_step: 1.0,
            actor_update_interval: 1,
            target_update_interval: 1,
            autotune: true,
            alpha: 1.0,
            target_entropy: TargetEntropy::Auto,
            log_std_min: -5.0,
            log_std_max: 2.0,
            reward_scale: 1.0,
            eval_interval: 5_000,
            eval_episodes: 10,
            log_interval: 1_000,
            checkpoint_interval: 10_000,
            save_replay: true,
        }
    }
}

impl SacConfig {
    /// [`SacConfig::preset_for`] the registered env `id` with its default parameters.
    pub fn preset_of(id: &str, variant: Variant) -> Result<Self, SacError> {
        Self::preset_for(&sacsim_envs::spec(id, &Default::default())?, variant)
    }

    /// The preset of an environment and a variant: the defaults with the spec's `preset` keys
    /// over them (e.g. Pendulum: 128x128 networks, learning rates 1e-3, 2,000 random steps,
    /// 20,000 steps in all; Reacher: the same networks and rates, 1,000 random steps, 200,000
    /// steps).
    ///
    /// `sac-v` follows the original value-network formulation (Haarnoja et al. 2018a and the
    /// reference code the project follows): a fixed temperature `alpha = 1` (`autotune =
    /// false`) with the spec's `sac_v_reward_scale` setting the balance of reward and entropy
    /// instead (Pendulum 5, Reacher 20), and target-network Polyak coefficient `tau = 0.01`;
    /// networks, learning rates and budgets are the env's `sac` preset. `--set autotune=true`
    /// learns the temperature instead.
    pub fn preset_for(spec: &EnvSpec, variant: Variant) -> Result<Self, SacError> {
        let mut sac = SacConfig::default();
        let source = format!("{} [sac] (the preset of env '{}')", spec.source, spec.id);
        sac.merge_table(spec.preset.clone(), &source)?;
        Ok(match variant {
            Variant::Sac => SacConfig { variant, ..sac },
            Variant::SacV => SacConfig {
                variant,
                autotune: false,
                alpha: 1.0,
                tau: 0.01,
                reward_scale: spec.sac_v_reward_scale,
                ..sac
            },
        })
    }

    /// Applies one `key=value` override, parsing the value as the key's type.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), SacError> {
        let err = |message: String| SacError::Config {
            key: key.to_string(),
            message,
        };
        let key = current_key(key);
        let mut table = toml::Value::try_from(&*self).map_err(|e| err(e.to_string()))?;
        let map = table.as_table_mut().expect("config serialises to a table");
        let old = map.get(key).ok_or_else(|| {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            err(format!(
                "unknown config key (expected one of: {})",
                keys.iter()
                    .map(|k| k.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        let new = match old {
            // A number or "auto": its own deserializer reads both from text.
            _ if key == "target_entropy" => toml::Value::String(value.to_string()),
            toml::Value::String(_) => toml::Value::String(value.to_string()),
            toml::Value::Integer(_) => toml::Value::Integer(
                value
                    .parse()
                    .map_err(|_| err(format!("'{value}' is not a whole number")))?,
            ),
            toml::Value::Float(_) => toml::Value::Float(
                value
                    .parse()
                    .map_err(|_| err(format!("'{value}' is not a number")))?,
            ),
            toml::Value::Boolean(_) => toml::Value::Boolean(
                value
                    .parse()
                    .map_err(|_| err(format!("'{value}' is not true or false")))?,
            ),
            toml::Value::Array(_) => {
                let parsed: Result<Vec<toml::Value>, _> = value
                    .trim_matches(|c| c == '[' || c == ']')
                    .split(',')
                    .map(|s| s.trim().parse::<i64>().map(toml::Value::Integer))
                    .collect();
                toml::Value::Array(parsed.map_err(|_| {
                    err(format!(
                        "'{value}' is not a list of whole numbers like 256,256"
                    ))
                })?)
            }
            other => return Err(err(format!("cannot override a {}", other.type_str()))),
        };
        map.insert(key.to_string(), new);
        *self = table
            .try_into()
            .map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        Ok(())
    }

    /// Parses a TOML config file's text over this config: keys it names replace these values.
    pub fn merge_toml(&mut self, text: &str, source: &str) -> Result<(), SacError> {
        let overrides: toml::Table = toml::from_str(text).map_err(|e| SacError::Config {
            key: source.to_string(),
            message: e.to_string(),
        })?;
        self.merge_table(overrides, source)
    }

    /// Puts the keys of `overrides` over this config.
    pub fn merge_table(&mut self, overrides: toml::Table, source: &str) -> Result<(), SacError> {
        let mut table = toml::Value::try_from(&*self).map_err(|e| SacError::Config {
            key: source.to_string(),
            message: e.to_string(),
        })?;
        let map = table.as_table_mut().expect("config serialises to a table");
        for (k, v) in overrides {
            let k = current_key(&k).to_string();
            if !map.contains_key(&k) {
                return Err(SacError::Config {
                    key: k,
                    message: format!("unknown config key in {source}"),
                });
            }
            map.insert(k, v);
        }
        *self = table
            .try_into()
            .map_err(|e: toml::de::Error| SacError::Config {
                key: source.to_string(),
                message: e.message().to_string(),
            })?;
        Ok(())
    }

    /// The config as TOML, every value written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serialises")
    }

    /// Checks every value's range; the error names the key and what was expected.
    pub fn validate(&self) -> Result<(), SacError> {
        let bad = |key: &str, message: String| {
            Err(SacError::Config {
                key: key.to_string(),
                message,
            })
        };
        let positive = [
            ("actor_lr", self.actor_lr),
            ("critic_lr", self.critic_lr),
            ("alpha_lr", self.alpha_lr),
            ("adam_eps", self.adam_eps),
            ("reward_scale", self.reward_scale),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, format!("is {v}: expected a positive number"));
            }
        }
        for (k, v) in [
            ("gamma", self.gamma),
            ("adam_beta1", self.adam_beta1),
            ("adam_beta2", self.adam_beta2),
        ] {
            if !(0.0..1.0).contains(&v) {
                return bad(k, format!("is {v}: expected a number in [0, 1)"));
            }
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad(
                "tau",
                format!("is {}: expected a number in (0, 1]", self.tau),
            );
        }
        if self.total_steps == 0 {
            return bad(
                "total_steps",
                "is 0: expected at least 1 environment step".into(),
            );
        }
        if self.num_envs == 0 {
            return bad("num_envs", "is 0: expected at least 1".into());
        }
        if self.batch_size == 0 {
            return bad("batch_size", "is 0: expected at least 1".into());
        }
        if self.buffer_size == 0 {
            return bad("buffer_size", "is 0: expected at least 1".into());
        }
        if self.batch_size > self.buffer_size {
            return bad(
                "batch_size",
                format!(
                    "is {}, larger than buffer_size {}: expected at most the buffer size",
                    self.batch_size, self.buffer_size
                ),
            );
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad(
                "hidden",
                format!("is {:?}: expected one or more positive widths", self.hidden),
            );
        }
        if !(self.updates_per_step.is_finite() && self.updates_per_step >= 0.0) {
            return bad(
                "updates_per_step",
                format!("is {}: expected a number >= 0", self.updates_per_step),
            );
        }
        if self.actor_update_interval == 0 {
            return bad("actor_update_interval", "is 0: expected at least 1".into());
        }
        if self.target_update_interval == 0 {
            return bad("target_update_interval", "is 0: expected at least 1".into());
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0) {
            return bad(
                "alpha",
                format!("is {}: expected a positive number", self.alpha),
            );
        }
        if let TargetEntropy::Value(v) = self.target_entropy
            && !v.is_finite()
        {
            return bad("target_entropy", "expected a finite number".into());
        }
        if self.log_std_min >= self.log_std_max
            || self.log_std_min.is_nan()
            || self.log_std_max.is_nan()
        {
            return bad(
                "log_std_min",
                format!(
                    "is {} with log_std_max {}: expected min < max",
                    self.log_std_min, self.log_std_max
                ),
            );
        }
        if self.eval_episodes == 0 && self.eval_interval > 0 {
            return bad("eval_episodes", "is 0: expected at least 1".into());
        }
        if self.log_interval == 0 {
            return bad("log_interval", "is 0: expected at least 1".into());
        }
        for (key, value, max) in [
            ("num_envs", self.num_envs, MAX_NUM_ENVS),
            ("eval_episodes", self.eval_episodes, MAX_NUM_ENVS),
            ("batch_size", self.batch_size, MAX_BATCH_SIZE),
            ("buffer_size", self.buffer_size, MAX_BUFFER_SIZE),
            ("hidden", self.hidden.len(), MAX_LAYERS),
        ] {
            if value > max {
                let what = if key == "hidden" { " layers" } else { "" };
                return bad(
                    key,
                    format!("is {value}{what}: expected at most {max}{what}"),
                );
            }
        }
        if let Some(w) = self.hidden.iter().find(|w| **w > MAX_WIDTH) {
            return bad(
                "hidden",
                format!("holds {w}: expected widths of at most {MAX_WIDTH}"),
            );
        }
        Ok(())
    }
}

/// A run's whole config: the environment (`[env]`) and the algorithm (`[sac]`), as a run
/// folder's `config.toml` holds them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// The environment and its parameters.
    pub env: EnvConfig,
    /// The algorithm's hyperparameters.
    pub sac: SacConfig,
}

impl RunConfig {
    /// The preset of registered env `env` for `variant`.
    pub fn preset(env: EnvConfig, variant: Variant) -> Result<Self, SacError> {
        let spec = env.spec()?;
        Ok(RunConfig {
            sac: SacConfig::preset_for(&spec, variant)?,
            env,
        })
    }

    /// The config as TOML: an `[env]` table and a `[sac]` table, every value written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serialises")
    }

    /// Reads a run config: the `[env]` and `[sac]` tables, or the first release's flat format
    /// (every key at the top, `env = "pendulum"` among them), which is converted. `source`
    /// names the text in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<Self, SacError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| SacError::Config {
            key: source.to_string(),
            message: e.to_string(),
        })?;
        Self::from_table(table, source)
    }

    /// [`RunConfig::from_toml`] on a parsed table.
    pub fn from_table(mut table: toml::Table, source: &str) -> Result<Self, SacError> {
        let bad = |key: &str, message: String| SacError::Config {
            key: key.to_string(),
            message: format!("{source}: {message}"),
        };
        let (env, sac_table) = match table.get("env") {
            Some(toml::Value::Table(_)) => {
                let Some(toml::Value::Table(env)) = table.remove("env") else {
                    unreachable!("checked above")
                };
                let sac = match table.remove("sac") {
                    Some(toml::Value::Table(t)) => t,
                    None => toml::Table::new(),
                    Some(other) => {
                        return Err(bad("sac", format!("is {other}: expected a [sac] table")));
                    }
                };
                if let Some(k) = table.keys().next() {
                    return Err(bad(
                        k,
                        "unknown top-level key: a run config has an [env] and a [sac] table".into(),
                    ));
                }
                (EnvConfig::from_table(&env, source)?, sac)
            }
            Some(toml::Value::String(id)) => {
                // The first release's flat format.
                let mut env = EnvConfig::id(id.clone());
                if let Some(v) = table.get("reacher_substeps") {
                    env.params.insert("substeps".into(), v.clone());
                }
                for k in OLD_ENV_KEYS {
                    table.remove(k);
                }
                (env, table)
            }
            Some(other) => return Err(bad("env", format!("is {other}: expected an [env] table"))),
            None => {
                return Err(bad(
                    "env",
                    "missing: expected an [env] table with the env's id".into(),
                ));
            }
        };
        let mut sac = SacConfig::default();
        sac.merge_table(sac_table, source)?;
        Ok(RunConfig { env, sac })
    }

    /// Puts a config file over this one: its `[env]` table replaces the env (the caller picks
    /// the preset from it first), its `[sac]` keys, or flat keys as in the first release,
    /// replace those of `sac`.
    pub fn merge_toml(&mut self, text: &str, source: &str) -> Result<(), SacError> {
        let mut table: toml::Table = toml::from_str(text).map_err(|e| SacError::Config {
            key: source.to_string(),
            message: e.to_string(),
        })?;
        match table.remove("env") {
            Some(toml::Value::Table(env)) => self.env = EnvConfig::from_table(&env, source)?,
            Some(toml::Value::String(id)) => {
                let mut env = EnvConfig::id(id);
                if let Some(v) = table.get("reacher_substeps") {
                    env.params.insert("substeps".into(), v.clone());
                }
                self.env = env;
            }
            Some(other) => {
                return Err(SacError::Config {
                    key: "env".into(),
                    message: format!("{source}: is {other}: expected an [env] table"),
                });
            }
            None => {}
        }
        table.remove("reacher_substeps");
        let sac = match table.remove("sac") {
            Some(toml::Value::Table(t)) => {
                if let Some(k) = table.keys().next() {
                    return Err(SacError::Config {
                        key: k.clone(),
                        message: format!("{source}: a key outside [env] and [sac]"),
                    });
                }
                t
            }
            Some(other) => {
                return Err(SacError::Config {
                    key: "sac".into(),
                    message: format!("{source}: is {other}: expected a [sac] table"),
                });
            }
            None => table,
        };
        self.sac.merge_table(sac, source)
    }

    /// The env and the variant a config file names, if it names them (they pick the preset).
    pub fn file_choices(
        text: &str,
        source: &str,
    ) -> Result<(Option<EnvConfig>, Option<Variant>), SacError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| SacError::Config {
            key: source.to_string(),
            message: e.to_string(),
        })?;
        let env = match table.get("env") {
            Some(toml::Value::Table(env)) => Some(EnvConfig::from_table(env, source)?),
            Some(toml::Value::String(id)) => {
                let mut env = EnvConfig::id(id.clone());
                if let Some(v) = table.get("reacher_substeps") {
                    env.params.insert("substeps".into(), v.clone());
                }
                Some(env)
            }
            _ => None,
        };
        let sac = match table.get("sac") {
            Some(toml::Value::Table(t)) => t,
            _ => &table,
        };
        let variant = match sac.get("variant") {
            Some(v) => Some(
                v.as_str()
                    .ok_or_else(|| SacError::Config {
                        key: "variant".into(),
                        message: format!("{source}: expected \"sac\" or \"sac-v\""),
                    })?
                    .parse::<Variant>()?,
            ),
            None => None,
        };
        Ok((env, variant))
    }
}

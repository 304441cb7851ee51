//! What defines an environment's physics, recorded with a run: the resolved parameters and the
//! content hash of every file the env was built from (spec file, robot file), so that a resume,
//! an evaluation or a replay can tell whether it still runs on the physics the run trained on.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::EnvSpec;

/// A file an environment is built from, with its text as it was loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceFile {
    /// What it is to the env: `"spec"` (an env spec file) or `"robot"` (its URDF).
    pub role: String,
    /// Where it was read from (a path, or a compiled-in asset's project path).
    pub path: String,
    /// Its text.
    pub text: Arc<str>,
    /// FNV-1a hashes of earlier texts of this file that give the same physics: a compiled-in
    /// file that moved a fact into it (or out of it) without changing what any engine steps, a
    /// move a test proves. A run recorded on one of them still matches.
    pub same_physics_as: Vec<String>,
}

impl SourceFile {
    /// A file with the role `role` (`"spec"` or `"robot"`), read from `path`.
    pub fn new(role: &str, path: impl Into<String>, text: impl Into<Arc<str>>) -> Self {
        SourceFile {
            role: role.into(),
            path: path.into(),
            text: text.into(),
            same_physics_as: Vec::new(),
        }
    }

    /// The same file, whose earlier texts of hash `hashes` give the same physics.
    pub fn with_same_physics_as(mut self, hashes: &[&str]) -> Self {
        self.same_physics_as = hashes.iter().map(|h| h.to_string()).collect();
        self
    }
}

pub use sacsim_sim::fnv1a64;

/// The key of an env's physics that names the links whose principal inertia frame the rapier
/// backend sets itself ([`sacsim_sim::engine::inertia_set_by_sacsim`]). Absent where there are
/// none (every robot bundled but the Pusher): a run recorded before the backend set them has no
/// such key, so the Pusher's earlier runs read as recorded on other physics, which they were.
pub const RAPIER_INERTIA_KEY: &str = "rapier_inertia_set_by_sacsim";

/// The key of an env's physics that names how the rapier backend's soft contacts take a capsule
/// and a cylinder ([`SOFT_CAPSULE_CYLINDER`]). Set by the Pusher on MuJoCo's soft contacts: a
/// run recorded before the backend computed this pair itself (parry3d's contact, one point) has
/// no such key, so it reads as recorded on other physics, which it was.
pub const SOFT_CAPSULE_CYLINDER_KEY: &str = "soft_contacts_capsule_cylinder";

/// The value of [`SOFT_CAPSULE_CYLINDER_KEY`]: MuJoCo 4.1.0's contacts of the pair.
pub const SOFT_CAPSULE_CYLINDER: &str = "mujoco-4.1.0";

/// Adds to `physics` what the engine `engine` does with `robot` beyond its file and parameters.
pub(crate) fn add_engine_physics(
    physics: &mut crate::EnvParams,
    robot: &sacsim_sim::RobotDescription,
    engine: sacsim_sim::EngineKind,
) {
    if engine != sacsim_sim::EngineKind::Rapier {
        return;
    }
    let links = sacsim_sim::engine::inertia_set_by_sacsim(robot);
    if !links.is_empty() {
        physics.insert(
            RAPIER_INERTIA_KEY.into(),
            toml::Value::Array(links.into_iter().map(toml::Value::String).collect()),
        );
    }
}

/// One file of an [`EnvRecord`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedFile {
    /// `"spec"` or `"robot"`.
    pub role: String,
    /// Where it was read from when the run started.
    pub path: String,
    /// FNV-1a of its bytes.
    pub fnv1a64: String,
    /// Its size in bytes.
    pub bytes: usize,
    /// Hashes of earlier texts that give the same physics ([`SourceFile::same_physics_as`]):
    /// known to the build, never saved.
    #[serde(skip)]
    pub same_physics_as: Vec<String>,
}

impl RecordedFile {
    /// Whether this file (as it is now) gives the physics of `earlier` (as it was recorded).
    fn has_the_physics_of(&self, earlier: &RecordedFile) -> bool {
        self.fnv1a64 == earlier.fnv1a64 || self.same_physics_as.contains(&earlier.fnv1a64)
    }
}

/// The fingerprint of an environment: everything that defines it. Two envs with equal
/// [`EnvRecord::fingerprint`]s step the same physics and task; the sacsim version and the files'
/// paths are kept for the reader but are not part of it (a run moved to another folder, or
/// resumed by a newer build whose env is unchanged, keeps its fingerprint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvRecord {
    /// The env's id.
    pub id: String,
    /// Observation dimension.
    pub obs_dim: usize,
    /// Action dimension.
    pub act_dim: usize,
    /// Episode length.
    pub max_episode_steps: usize,
    /// Every resolved parameter that defines the physics and the task (TOML-written values).
    pub physics: BTreeMap<String, String>,
    /// The files it was built from.
    pub files: Vec<RecordedFile>,
    /// The sacsim version that recorded it.
    pub sacsim_version: String,
}

impl EnvRecord {
    /// The record of a bound spec.
    pub fn of(spec: &EnvSpec) -> Self {
        EnvRecord {
            id: spec.id.clone(),
            obs_dim: spec.obs_dim,
            act_dim: spec.act_dim,
            max_episode_steps: spec.max_episode_steps,
            physics: spec
                .physics
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect(),
            files: spec
                .sources
                .iter()
                .map(|f| RecordedFile {
                    role: f.role.clone(),
                    path: f.path.clone(),
                    fnv1a64: fnv1a64(f.text.as_bytes()),
                    bytes: f.text.len(),
                    same_physics_as: f.same_physics_as.clone(),
                })
                .collect(),
            sacsim_version: env!("CARGO_PKG_VERSION").to_string(),
        }
    }

    /// The fingerprint: FNV-1a over the id, the dimensions, the episode length, the physics and
    /// each file's role and content hash.
    pub fn fingerprint(&self) -> String {
        self.fingerprint_with(None)
    }

    /// Every fingerprint an earlier record of this env may carry and still match it: the
    /// [`Self::fingerprint`] first, then one per earlier text of a file that gives the same
    /// physics ([`SourceFile::same_physics_as`]).
    pub fn fingerprints(&self) -> Vec<String> {
        let mut out = vec![self.fingerprint()];
        for (i, f) in self.files.iter().enumerate() {
            for earlier in &f.same_physics_as {
                out.push(self.fingerprint_with(Some((i, earlier))));
            }
        }
        out
    }

    /// The fingerprint, with file `i`'s hash taken as `hash` when `replace` is `Some((i, hash))`.
    fn fingerprint_with(&self, replace: Option<(usize, &str)>) -> String {
        let mut text = format!(
            "{}\n{} {} {}\n",
            self.id, self.obs_dim, self.act_dim, self.max_episode_steps
        );
        for (k, v) in &self.physics {
            text.push_str(&format!("{k}={v}\n"));
        }
        for (i, f) in self.files.iter().enumerate() {
            let hash = match replace {
                Some((j, h)) if j == i => h,
                _ => f.fnv1a64.as_str(),
            };
            text.push_str(&format!("{} {hash}\n", f.role));
        }
        fnv1a64(text.as_bytes())
    }

    /// What differs from `now`, one line each (empty when the fingerprints agree).
    pub fn differences(&self, now: &EnvRecord) -> Vec<String> {
        let mut out = Vec::new();
        if self.id != now.id {
            out.push(format!("the env is '{}', was '{}'", now.id, self.id));
        }
        if (self.obs_dim, self.act_dim) != (now.obs_dim, now.act_dim) {
            out.push(format!(
                "the observation and action are {}-d and {}-d, were {}-d and {}-d",
                now.obs_dim, now.act_dim, self.obs_dim, self.act_dim
            ));
        }
        if self.max_episode_steps != now.max_episode_steps {
            out.push(format!(
                "episodes are {} steps, were {}",
                now.max_episode_steps, self.max_episode_steps
            ));
        }
        let keys: std::collections::BTreeSet<&String> =
            self.physics.keys().chain(now.physics.keys()).collect();
        for k in keys {
            match (self.physics.get(k), now.physics.get(k)) {
                (Some(a), Some(b)) if a != b => out.push(format!("{k} is {b}, was {a}")),
                (Some(a), None) => out.push(format!("{k} is gone, was {a}")),
                (None, Some(b)) => out.push(format!("{k} is {b}, was not set")),
                _ => {}
            }
        }
        for f in &self.files {
            match now.files.iter().find(|g| g.role == f.role) {
                Some(g) if !g.has_the_physics_of(f) => out.push(format!(
                    "the {} file {} has changed (fnv1a {} {} bytes, was {} {} bytes)",
                    f.role, g.path, g.fnv1a64, g.bytes, f.fnv1a64, f.bytes
                )),
                None => out.push(format!("the {} file {} is no longer used", f.role, f.path)),
                _ => {}
            }
        }
        for g in &now.files {
            if !self.files.iter().any(|f| f.role == g.role) {
                out.push(format!("the env now reads a {} file, {}", g.role, g.path));
            }
        }
        out
    }
}

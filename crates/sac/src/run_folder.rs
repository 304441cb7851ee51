//! The run folder: its name, layout and the files a training run writes into it (the command
//! line and the Python package write the same folders, each resumable by the other).
//!
//! ```text
//! runs/<env>-<variant>-s<seed>-<YYYYmmdd-HHMMSS>/
//!   run.json           the marker only sacsim writes: run-folder format and sacsim version
//!   config.toml        every hyperparameter, resolved
//!   metrics.csv        one row per logging interval
//!   evals.csv          one row per evaluation
//!   actions.json       action histograms, early vs late in training
//!   env/record.json    what defines the env (resolved parameters, file hashes), and
//!   env/spec-*.toml, env/robot-*.urdf   copies of the files it was built from
//!   checkpoints/step-NNNNNNNNN/   model, optimizer, replay (newest only), state
//!   plots/*.png, plots/*.svg
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::{EvalResult, LogRow, RunConfig, SacError};

type Result<T> = std::result::Result<T, SacError>;

/// `bail!(...)`: a run-folder error with this message.
macro_rules! bail {
    ($($t:tt)*) => {
        return Err(SacError::RunFolder(format!($($t)*)))
    };
}

/// Errors with what was being done, as the binary's `anyhow` context would give them.
trait Context<T> {
    fn with_context<F: FnOnce() -> String>(self, f: F) -> Result<T>;
}

impl<T, E: std::fmt::Display> Context<T> for std::result::Result<T, E> {
    fn with_context<F: FnOnce() -> String>(self, f: F) -> Result<T> {
        self.map_err(|e| SacError::RunFolder(format!("{}: {e}", f())))
    }
}

/// The resolved run config.
pub const CONFIG: &str = "config.toml";
/// The marker that makes a folder a sacsim run folder (and so replaceable by `--force`).
pub const MARKER: &str = "run.json";
/// The run-folder layout version written into the marker.
pub const RUN_FORMAT: u32 = sacsim_envs::EnvConfig::RESOLVED_FORMAT;
/// One row per logging interval.
pub const METRICS: &str = "metrics.csv";
/// One row per evaluation.
pub const EVALS: &str = "evals.csv";
/// Action histograms.
pub const ACTIONS: &str = "actions.json";

/// `YYYYmmdd-HHMMSS` in UTC.
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// The default folder of a new run.
pub fn default_run_dir(config: &RunConfig) -> PathBuf {
    PathBuf::from("runs").join(format!(
        "{}-{}-s{}-{}",
        config.env.id,
        config.sac.variant.name(),
        config.sac.seed,
        timestamp()
    ))
}

/// The content of [`MARKER`].
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Marker {
    /// Always "sacsim-run": what wrote the folder.
    kind: String,
    format: u32,
    sacsim_version: String,
}

const MARKER_KIND: &str = "sacsim-run";

/// Whether `dir` is a sacsim run folder: it holds the marker sacsim writes, with the right kind.
pub fn is_run_dir(dir: &Path) -> bool {
    std::fs::read(dir.join(MARKER))
        .ok()
        .and_then(|b| serde_json::from_slice::<Marker>(&b).ok())
        .is_some_and(|m| m.kind == MARKER_KIND)
}

/// Writes the run-folder marker into `dir`.
pub fn write_marker(dir: &Path) -> Result<()> {
    let marker = Marker {
        kind: MARKER_KIND.to_string(),
        format: RUN_FORMAT,
        sacsim_version: env!("CARGO_PKG_VERSION").to_string(),
    };
    let bytes = serde_json::to_vec_pretty(&marker).with_context(|| "run.json".to_string())?;
    write_atomic(&dir.join(MARKER), &bytes)
}

/// Why `--force` must not replace `dir` even if it carries the marker: it is `/`, the home
/// folder, the current folder or one of its ancestors.
fn protected_reason(dir: &Path) -> Option<&'static str> {
    let canon = std::fs::canonicalize(dir).ok()?;
    if canon.parent().is_none() {
        return Some("the root folder");
    }
    if let Some(home) = std::env::var_os("HOME").and_then(|h| std::fs::canonicalize(h).ok())
        && canon == home
    {
        return Some("the home folder");
    }
    if let Ok(cwd) = std::env::current_dir().and_then(std::fs::canonicalize) {
        if canon == cwd {
            return Some("the current folder");
        }
        if cwd.starts_with(&canon) {
            return Some("an ancestor of the current folder");
        }
    }
    None
}

/// Prepares the folder of a new run and writes its marker. An existing non-empty folder is
/// refused, unless `force` and it is a sacsim run folder (it holds [`MARKER`]) other than `/`,
/// the home folder, the current folder or an ancestor of it; such a folder is then emptied.
/// Every refusal leaves the folder untouched.
pub fn create(dir: &Path, force: bool) -> Result<()> {
    create_marked_by(dir, force, write_marker)
}

/// [`create`] with the marker written by `mark` (a test makes it fail).
fn create_marked_by(dir: &Path, force: bool, mark: impl Fn(&Path) -> Result<()>) -> Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            bail!("--out {}: exists and is not a folder", dir.display());
        }
        let empty = std::fs::read_dir(dir)
            .with_context(|| format!("--out {}: cannot read the folder", dir.display()))?
            .next()
            .is_none();
        if !empty {
            if !force {
                bail!(
                    "--out {}: the folder exists and is not empty; nothing was touched (use --resume {0} to continue it, or --force to start afresh)",
                    dir.display()
                );
            }
            if let Some(what) = protected_reason(dir) {
                bail!(
                    "--out {}: is {what}; --force never replaces it, nothing was touched",
                    dir.display()
                );
            }
            if !is_run_dir(dir) {
                bail!(
                    "--out {}: not a sacsim run folder (no {MARKER} written by sacsim); --force only replaces run folders, nothing was touched",
                    dir.display()
                );
            }
            std::fs::remove_dir_all(dir)
                .with_context(|| format!("--force: cannot clear {}", dir.display()))?;
        }
    }
    // The marker first: a folder sacsim made is marked before anything else is in it, so a
    // failed write leaves it empty or marked, and --out or --force can take it again.
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the run folder", dir.display()))?;
    mark(dir).with_context(|| format!("--out {}: the folder is not writable", dir.display()))?;
    std::fs::create_dir_all(dir.join("plots"))
        .with_context(|| format!("--out {}: cannot create plots/", dir.display()))?;
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Reads a run folder's config.
pub fn read_config(dir: &Path) -> Result<RunConfig> {
    if !dir.is_dir() {
        bail!("{}: no such run folder", dir.display());
    }
    let path = dir.join(CONFIG);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: not a sacsim run folder (cannot read {CONFIG})",
            dir.display()
        )
    })?;
    let mut config = RunConfig::from_toml(&text, &path.display().to_string())
        .with_context(|| format!("{}: invalid config", path.display()))?;
    // A folder of a format before 4 (or of the first release, without a marker: format 1) may
    // leave env parameters to defaults that have changed since.
    let format = std::fs::read(dir.join(MARKER))
        .ok()
        .and_then(|b| serde_json::from_slice::<Marker>(&b).ok())
        .map_or(1, |m| m.format);
    config.env.complete_old_run(format);
    Ok(config)
}

/// The header of [`METRICS`].
pub const METRICS_HEADER: &str = "step,wall_time,episodes,updates,episode_return,episode_length,eval_return,critic_loss,actor_loss,alpha_loss,value_loss,alpha,entropy,q_mean,env_steps_per_sec,updates_per_sec";

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// A row of [`METRICS`].
pub fn metrics_line(r: &LogRow) -> String {
    [
        r.step.to_string(),
        format!("{:.3}", r.wall_time),
        r.episodes.to_string(),
        r.updates.to_string(),
        num(r.episode_return),
        num(r.episode_length),
        num(r.eval_return),
        num(r.critic_loss),
        num(r.actor_loss),
        num(r.alpha_loss),
        num(r.value_loss),
        num(r.alpha),
        num(r.entropy),
        num(r.q_mean),
        format!("{:.1}", r.env_steps_per_sec),
        format!("{:.1}", r.updates_per_sec),
    ]
    .join(",")
}

/// The header of [`EVALS`].
pub const EVALS_HEADER: &str = "step,mean_return,std_return,min_return,max_return,episodes";

/// A row of [`EVALS`].
pub fn eval_line(r: &EvalResult) -> String {
    let min = r.returns.iter().copied().fold(f64::INFINITY, f64::min);
    let max = r.returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!(
        "{},{},{},{},{},{}",
        r.step,
        r.mean(),
        r.std(),
        min,
        max,
        r.returns.len()
    )
}

/// An append-only CSV file with a header.
#[derive(Debug)]
pub struct Csv {
    file: std::fs::File,
}

impl Csv {
    /// Opens `path` for appending; creates it with `header` if absent. With `keep_until`, drops
    /// rows whose first column (the step) is above it: rows written after the checkpoint a
    /// resumed run continues from.
    pub fn open(path: &Path, header: &str, keep_until: Option<u64>) -> Result<Csv> {
        if let Some(limit) = keep_until
            && let Ok(text) = std::fs::read_to_string(path)
        {
            {
                let kept: Vec<&str> = text
                    .lines()
                    .enumerate()
                    .filter(|(i, l)| {
                        *i == 0
                            || l.split(',')
                                .next()
                                .and_then(|s| s.parse::<u64>().ok())
                                .is_some_and(|s| s <= limit)
                    })
                    .map(|(_, l)| l)
                    .collect();
                write_atomic(path, (kept.join("\n") + "\n").as_bytes())?;
            }
        }
        let exists = path.is_file();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        if !exists {
            writeln!(file, "{header}")
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(Csv { file })
    }

    /// Appends a row and flushes it.
    pub fn row(&mut self, line: &str) -> Result<()> {
        writeln!(self.file, "{line}")
            .and_then(|_| self.file.flush())
            .with_context(|| "cannot append a row".to_string())
    }
}

/// A CSV of numbers: header names, and rows with empty cells as `None`.
pub type Table = (Vec<String>, Vec<Vec<Option<f64>>>);

/// Reads a CSV written by [`Csv`].
pub fn read_csv(path: &Path) -> Result<Table> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|c| c.parse::<f64>().ok()).collect())
        .collect();
    Ok((header, rows))
}

/// Per-dimension histograms of the actions taken early and late in training.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ActionHistograms {
    /// Lower bounds of the actions.
    pub low: Vec<f64>,
    /// Upper bounds.
    pub high: Vec<f64>,
    /// Bins per dimension.
    pub bins: usize,
    /// Environment steps counted as "early": the first tenth of training.
    pub early_until: u64,
    /// Steps counted as "late": the last tenth.
    pub late_from: u64,
    /// Counts per dimension, early.
    pub early: Vec<Vec<u64>>,
    /// Counts per dimension, late.
    pub late: Vec<Vec<u64>>,
}

impl ActionHistograms {
    /// Empty histograms for a run of `total_steps`.
    pub fn new(low: &[f64], high: &[f64], total_steps: u64) -> Self {
        let bins = 40;
        let dims = low.len();
        ActionHistograms {
            low: low.to_vec(),
            high: high.to_vec(),
            bins,
            early_until: total_steps / 10,
            late_from: total_steps - total_steps / 10,
            early: vec![vec![0; bins]; dims],
            late: vec![vec![0; bins]; dims],
        }
    }

    /// Counts the actions of step `step`.
    pub fn record(&mut self, step: u64, actions: &[f64]) {
        let dims = self.low.len();
        let target = if step < self.early_until {
            &mut self.early
        } else if step >= self.late_from {
            &mut self.late
        } else {
            return;
        };
        for (k, a) in actions.iter().enumerate() {
            let j = k % dims;
            let frac = (a - self.low[j]) / (self.high[j] - self.low[j]);
            let b = ((frac * self.bins as f64) as isize).clamp(0, self.bins as isize - 1) as usize;
            target[j][b] += 1;
        }
    }

    /// Reads saved histograms: `Ok(None)` when there is no file, an error naming the file and
    /// the field when it is not histograms of a consistent shape (it is never used half-read).
    pub fn load(path: &Path) -> Result<Option<Self>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => bail!("{}: cannot read: {e}", path.display()),
        };
        let h: Self = serde_json::from_str(&text)
            .with_context(|| format!("{}: not action histograms", path.display()))?;
        h.check()
            .map_err(|m| SacError::RunFolder(format!("{}: {m}", path.display())))?;
        Ok(Some(h))
    }

    /// Whether the fields agree: at least one bin, as many bounds, early and late rows as
    /// dimensions, `bins` counts in every row, finite bounds with low below high.
    fn check(&self) -> std::result::Result<(), String> {
        let dims = self.low.len();
        if self.bins == 0 || self.bins > 100_000 {
            return Err(format!("\"bins\" is {}: expected 1 to 100000", self.bins));
        }
        for (name, len) in [
            ("high", self.high.len()),
            ("early", self.early.len()),
            ("late", self.late.len()),
        ] {
            if len != dims {
                return Err(format!(
                    "\"{name}\" has {len} entries, \"low\" has {dims}: expected one per action dimension"
                ));
            }
        }
        if let Some(row) = self
            .early
            .iter()
            .chain(&self.late)
            .find(|r| r.len() != self.bins)
        {
            return Err(format!(
                "a histogram row has {} counts: expected \"bins\" = {}",
                row.len(),
                self.bins
            ));
        }
        if let Some(j) = (0..dims).find(|&j| {
            !(self.low[j].is_finite() && self.high[j].is_finite() && self.low[j] < self.high[j])
        }) {
            return Err(format!(
                "dimension {j} has low {} and high {}: expected finite bounds with low < high",
                self.low[j], self.high[j]
            ));
        }
        Ok(())
    }

    /// Writes them.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = serde_json::to_vec_pretty(self).with_context(|| path.display().to_string())?;
        write_atomic(path, &bytes)
    }
}

/// The folder of a run's env record and of copies of the files its env was built from.
pub const ENV_DIR: &str = "env";
/// The record inside [`ENV_DIR`].
pub const ENV_RECORD: &str = "record.json";

/// `env/record.json`: the env's record and, per recorded file, the name of its copy.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct SavedEnvFile {
    record: sacsim_envs::EnvRecord,
    /// File names inside `env/`, one per `record.files` entry.
    copies: Vec<String>,
}

/// A run's saved env: its record and the files it was built from, read back and checked.
#[derive(Debug, Clone)]
pub struct SavedEnv {
    /// The record of the env the run started on.
    pub record: sacsim_envs::EnvRecord,
    /// The copies, with the paths they were read from when the run started.
    pub files: Vec<sacsim_envs::SourceFile>,
}

impl SavedEnv {
    /// The env rebuilt from the copies, with `params` bound, if it is an env spec file's (a
    /// native env is defined by the code of the build that runs it: `None`).
    pub fn spec(&self, params: &sacsim_envs::EnvParams) -> Result<Option<sacsim_envs::EnvSpec>> {
        let (Some(spec), Some(robot)) = (
            self.files.iter().find(|f| f.role == "spec"),
            self.files.iter().find(|f| f.role == "robot"),
        ) else {
            return Ok(None);
        };
        let built = sacsim_envs::load_spec_text(&spec.text, Path::new(&spec.path), robot, params)?;
        Ok(Some(built))
    }
}

/// Writes the record of `spec` and copies of its files into `dir/env/` (replacing any there).
pub fn write_env_record(dir: &Path, spec: &sacsim_envs::EnvSpec) -> Result<()> {
    let env_dir = dir.join(ENV_DIR);
    std::fs::create_dir_all(&env_dir)
        .with_context(|| format!("cannot create {}", env_dir.display()))?;
    let record = sacsim_envs::EnvRecord::of(spec);
    let mut copies = Vec::new();
    for f in &spec.sources {
        let base = Path::new(f.path.split(" (").next().unwrap_or(&f.path))
            .file_name()
            .map_or("file".to_string(), |n| n.to_string_lossy().into_owned());
        let name = format!("{}-{base}", f.role);
        write_atomic(&env_dir.join(&name), f.text.as_bytes())?;
        copies.push(name);
    }
    let bytes = serde_json::to_vec_pretty(&SavedEnvFile { record, copies })
        .with_context(|| ENV_RECORD.to_string())?;
    write_atomic(&env_dir.join(ENV_RECORD), &bytes)
}

/// The run's saved env, `None` for a run from before records were kept; an error names the
/// file when the record or a copy is unreadable or no longer matches its hash.
pub fn read_env_record(dir: &Path) -> Result<Option<SavedEnv>> {
    let env_dir = dir.join(ENV_DIR);
    let path = env_dir.join(ENV_RECORD);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => bail!("{}: cannot read: {e}", path.display()),
    };
    let saved: SavedEnvFile = serde_json::from_str(&text)
        .with_context(|| format!("{}: not an env record", path.display()))?;
    if saved.copies.len() != saved.record.files.len() {
        bail!(
            "{}: {} copies for {} files",
            path.display(),
            saved.copies.len(),
            saved.record.files.len()
        );
    }
    let mut files = Vec::new();
    for (f, name) in saved.record.files.iter().zip(&saved.copies) {
        let copy = env_dir.join(name);
        let text = std::fs::read_to_string(&copy)
            .with_context(|| format!("{}: cannot read the copy", copy.display()))?;
        if sacsim_envs::fnv1a64(text.as_bytes()) != f.fnv1a64 {
            bail!(
                "{}: the copy no longer matches its record (fnv1a {}): it was edited",
                copy.display(),
                f.fnv1a64
            );
        }
        files.push(sacsim_envs::SourceFile::new(&f.role, f.path.clone(), text));
    }
    Ok(Some(SavedEnv {
        record: saved.record,
        files,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A marker that cannot be written leaves the new folder empty, so `--out` (or `--force`,
    /// which needs the marker) can take it again: nothing is created before the marker.
    #[test]
    fn a_failed_marker_write_leaves_the_folder_empty() {
        let dir = std::env::temp_dir().join(format!("sacsim-create-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let refused = |_: &Path| -> Result<()> { Err(SacError::RunFolder("disk full".into())) };
        let e = create_marked_by(&dir, false, refused)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not writable") && e.contains("disk full"), "{e}");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert!(left.is_empty(), "left behind: {left:?}");
        create(&dir, false).unwrap();
        assert!(is_run_dir(&dir) && dir.join("plots").is_dir());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

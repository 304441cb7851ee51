//! The command line: every subcommand's arguments, with their defaults and help.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use sacsim_envs::EnvConfig;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// sacsim: a deterministic robotics simulator with a Soft Actor-Critic trainer built in.
///
/// Train an agent with `sacsim train` (the default Pendulum preset trains to a good policy in
/// well under a minute), then `sacsim eval RUN_DIR` and `sacsim replay RUN_DIR`.
#[derive(Debug, Parser)]
#[command(name = "sacsim", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train a SAC agent; each run gets its own folder with config, metrics, checkpoints, plots.
    Train(TrainArgs),
    /// Evaluate a trained run with the deterministic policy.
    Eval(EvalArgs),
    /// Export a trained run's deterministic policy as an ONNX model.
    Export(ExportArgs),
    /// Record episodes of a trained policy to a Rerun recording (.rrd) or viewer.
    Replay(ReplayArgs),
    /// Replay recorded cases (the golden JSON format) and print what sacsim's env produced.
    Rollout(RolloutArgs),
    /// Benchmarks: environment stepping, SAC updates, learning speed.
    Bench(BenchArgs),
    /// Load a robot file (URDF or MJCF, chosen by content), print its links and joints,
    /// optionally simulate it under gravity. `sacsim urdf` is the same command.
    #[command(alias = "urdf")]
    Robot(UrdfArgs),
    /// List every registered environment and every env spec file in assets/envs/.
    Envs(EnvsArgs),
}

#[derive(Debug, Args)]
pub struct EnvsArgs {
    /// Also list the env spec files (*.toml) in this folder.
    #[arg(long, value_name = "DIR", default_value = "assets/envs")]
    pub dir: PathBuf,
    /// One JSON object per env, one per line.
    #[arg(long)]
    pub json: bool,
}

/// SAC variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantName {
    /// Twin-Q SAC with automatic temperature.
    Sac,
    /// SAC with a state-value network (the original formulation).
    #[value(name = "sac-v")]
    SacV,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Environment to train on, by id (`sacsim envs` lists them) [default: pendulum, or the
    /// env named in --config].
    #[arg(long, value_name = "ID")]
    pub env: Option<String>,
    /// Train on the env spec file FILE.toml instead (a reach task for any URDF arm).
    #[arg(long, value_name = "FILE.toml", conflicts_with = "env")]
    pub env_file: Option<PathBuf>,
    /// TOML file of config values over the environment's preset.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Seed of every random source [default: the preset's, 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Environment steps to train for [default: the preset's: pendulum 20000, reacher 200000].
    #[arg(long)]
    pub steps: Option<u64>,
    /// Environment copies stepped together [default: 1].
    #[arg(long)]
    pub num_envs: Option<usize>,
    /// Threads for environment stepping and updates (results do not depend on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Run folder [default: runs/<env>-<variant>-s<seed>-<time>]. An existing run folder is
    /// refused unless --resume or --force.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Algorithm variant [default: sac].
    #[arg(long, value_enum)]
    pub variant: Option<VariantName>,
    /// Override any config key, e.g. --set batch_size=512 --set hidden=64,64, or an env
    /// parameter with env.KEY=VALUE, e.g. --set env.substeps=12 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Continue the run in RUN_DIR from its newest checkpoint (--steps may extend it).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["out", "config", "env", "env_file", "seed", "variant", "set", "num_envs"])]
    pub resume: Option<PathBuf>,
    /// Start afresh in an existing sacsim run folder given by --out, deleting what it held.
    #[arg(long)]
    pub force: bool,
    /// With --resume: continue although the env's parameters, spec file or robot file changed
    /// since the run started (refused otherwise, saying what changed).
    #[arg(long, requires = "resume")]
    pub allow_env_change: bool,
    /// Print neither a progress bar nor log lines (errors and the final summary only).
    #[arg(long)]
    pub quiet: bool,
    /// Also stream training metrics to this Rerun recording file.
    #[arg(long, value_name = "FILE.rrd")]
    pub rerun: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Episodes to run.
    #[arg(long, default_value_t = 10)]
    pub episodes: usize,
    /// Evaluate on the env as the current files define it, instead of the copy saved with the
    /// run (the default for env spec files).
    #[arg(long)]
    pub current_env: bool,
    /// Evaluate the checkpoint saved at this step [default: the newest].
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// Seed of the evaluation episodes' start states.
    #[arg(long, default_value_t = 1_000_003)]
    pub seed: u64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Export the checkpoint saved at this step [default: the newest].
    #[arg(long, alias = "checkpoint", value_name = "N")]
    pub step: Option<u64>,
    /// The ONNX file to write (input `obs`, output `action`, both float32 with a dynamic batch).
    #[arg(long, value_name = "OUT.onnx")]
    pub onnx: PathBuf,
    /// Take the observation's names from the env as the current files define it, instead of
    /// the copy saved with the run.
    #[arg(long)]
    pub current_env: bool,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The run folder.
    pub run_dir: PathBuf,
    /// Episodes to record, one after another on the `step` timeline.
    #[arg(long, default_value_t = 3)]
    pub episodes: usize,
    /// Recording file [default: RUN_DIR/replay.rrd].
    #[arg(long, value_name = "FILE.rrd")]
    pub out: Option<PathBuf>,
    /// Spawn a Rerun viewer (the `rerun` executable on PATH) and stream to it instead.
    #[arg(long, conflicts_with_all = ["out", "connect"])]
    pub spawn: bool,
    /// Stream to a running viewer at this gRPC address, e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "ADDR", conflicts_with = "out")]
    pub connect: Option<String>,
    /// Replay on the env as the current files define it, instead of the copy saved with the run.
    #[arg(long)]
    pub current_env: bool,
    /// Use the checkpoint saved at this step [default: the newest].
    #[arg(long)]
    pub checkpoint: Option<u64>,
    /// Seed of the episodes' start states.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct RolloutArgs {
    /// Environment of the cases: pendulum, reacher or pusher (the envs that declare recorded
    /// cases).
    #[arg(long, value_name = "ID")]
    pub env: String,
    /// Cases in the golden JSON format (initial states and actions; expected values are ignored).
    #[arg(long, value_name = "FILE")]
    pub cases: PathBuf,
    /// The physics engine, `rapier` or `chain` (MuJoCo-exact dynamics for contact-free,
    /// torque-driven trees; the Pusher's on MuJoCo's Euler, its arm passing through the object)
    /// [default: rapier].
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(sacsim_envs::EngineKind::NAMES))]
    pub engine: Option<String>,
    /// Substeps [default: the env's own; the Reacher's per 0.02 s step: 6 solver substeps on
    /// rapier, 2 RK4 steps on chain; the Pusher's per 0.01 s physics step: 4 on rapier, 1 Euler
    /// step on chain].
    #[arg(long)]
    pub substeps: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BenchWhat {
    /// Environment steps per second: single env and vectorised.
    Envs,
    /// Milliseconds per SAC gradient update, and GEMM GFLOP/s.
    Sac,
    /// Learning curves and wall-clock time to threshold over several seeds.
    Learn,
    /// Every env with recorded MuJoCo cases (the Reacher's and the Pusher's 24; `--env` picks
    /// one): per-case error of the tracked point and of the return, worst figures of the easy
    /// and the hard cases (clear/limit, clear/pushing), cost per env step.
    Fidelity,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum)]
    pub what: BenchWhat,
    /// Timed repeats per figure (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// One JSON object per line.
    #[arg(long)]
    pub json: bool,
    /// `envs`, `learn`: environment id [default: `envs` every registered env, `learn`
    /// pendulum].
    #[arg(long, value_name = "ID")]
    pub env: Option<String>,
    /// `envs`, `learn`: an env spec file instead of a registered id.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "env")]
    pub env_file: Option<PathBuf>,
    /// `learn`: seeds, e.g. 0-9 or 0,3,5.
    #[arg(long, default_value = "0-9")]
    pub seeds: String,
    /// `learn`: threads per training run.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// `learn`: config overrides as for `train --set`; `fidelity`: the env's parameters
    /// (`env.KEY=VALUE`, e.g. `env.contacts=rigid` for the Pusher).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// `learn`: evaluation threshold on the mean return [default: the env's reward threshold,
    /// -200 for pendulum, -3.75 for reacher]; tasks with a success criterion are judged on the
    /// success rate instead (see --success-rate).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// `learn`: success rate the final policy must reach over 100 episodes, for tasks with
    /// `is_success`.
    #[arg(long, default_value_t = 0.9)]
    pub success_rate: f64,
    /// `learn`: episodes of the final evaluation.
    #[arg(long, default_value_t = 100)]
    pub final_episodes: usize,
    /// `learn`: keep each seed's final policy as a run folder DIR/seed-N (config, env record and
    /// the final checkpoint), for `sacsim eval`, `replay` and `export`. DIR/seed-N must not exist.
    #[arg(long, value_name = "DIR")]
    pub save_runs: Option<PathBuf>,
    /// `envs`: substeps of every env that takes them [default: each env's own]; `fidelity`: the
    /// one setting to measure [default: the env's sweep; the Reacher's 2, 4, 6, 8, 12, 16 on
    /// rapier, 1, 2, 4 on chain; the Pusher's 1, 2, 4, 8, 16 on rapier, 1, 2, 4 on chain].
    #[arg(long)]
    pub substeps: Option<usize>,
    /// `fidelity`: replace the elbow soft limit's solref of reacher.urdf by TIMECONST,DAMPRATIO
    /// (solimp stays MuJoCo's default), to calibrate it.
    #[arg(long, value_name = "TIMECONST,DAMPRATIO", value_parser = parse_solref)]
    pub solref: Option<[f64; 2]>,
    /// `fidelity`: the Reacher's or the Pusher's physics engine, `rapier` or `chain` [default:
    /// rapier; the Pusher's chain is a contact-free reference on MuJoCo's Euler]; in `envs` and
    /// `learn` use `--set env.engine=chain` (the Reacher only).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(sacsim_envs::EngineKind::NAMES))]
    pub engine: Option<String>,
    /// `fidelity`: a JSON file of recorded cases [default: the 24 built-in MuJoCo cases].
    #[arg(long, value_name = "FILE")]
    pub cases: Option<std::path::PathBuf>,
}

#[derive(Debug, Args)]
pub struct UrdfArgs {
    /// The robot file: URDF, or MJCF (a `<mujoco>` root, read through rapier3d-mjcf).
    pub file: PathBuf,
    /// Let the robot move under gravity with zero torques from q = 0 (or --q0) for this many
    /// seconds, printing joint positions every 0.1 s.
    #[arg(long, value_name = "SECONDS")]
    pub simulate: Option<f64>,
    /// Physics timestep of --simulate, in seconds.
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Solver substeps per timestep.
    #[arg(long, default_value_t = 4)]
    pub substeps: usize,
    /// The joint configuration --simulate starts from, one value per degree of freedom in the
    /// order of the joints (rad or m) [default: all 0].
    #[arg(
        long,
        value_name = "A,B,...",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub q0: Option<Vec<f64>>,
    /// Print JSON: {"format", "links", "joints", "dof" (MuJoCo's nv: one per joint coordinate),
    /// "mass", "warnings", "trajectory"}.
    #[arg(long)]
    pub json: bool,
}

/// Parses `0-9`, `0,3,5` or `2`.
pub fn parse_seeds(s: &str) -> anyhow::Result<Vec<u64>> {
    let mut out = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        if let Some((a, b)) = part.split_once('-') {
            let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
            anyhow::ensure!(a <= b, "--seeds {s}: range {a}-{b} is empty");
            out.extend(a..=b);
        } else {
            out.push(
                part.parse()
                    .map_err(|_| anyhow::anyhow!("--seeds {s}: '{part}' is not a seed"))?,
            );
        }
    }
    Ok(out)
}

/// `TIMECONST,DAMPRATIO`, both > 0.
fn parse_solref(s: &str) -> Result<[f64; 2], String> {
    let parts: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match parts.as_deref() {
        Ok([tc, dr]) if *tc > 0.0 && *dr > 0.0 && tc.is_finite() && dr.is_finite() => {
            Ok([*tc, *dr])
        }
        _ => Err(format!(
            "'{s}': expected two numbers TIMECONST,DAMPRATIO, both > 0, such as 0.02,1"
        )),
    }
}

/// An env spec file given on the command line, made absolute so the run folder works from any
/// directory.
pub fn env_file_config(path: &Path, flag: &str) -> Result<EnvConfig> {
    let abs = std::fs::canonicalize(path)
        .with_context(|| format!("{flag} {}: cannot read the file", path.display()))?;
    let spec = sacsim_envs::load_spec_file(&abs, &Default::default())
        .with_context(|| format!("{flag} {}", path.display()))?;
    Ok(EnvConfig {
        id: spec.id,
        file: Some(abs),
        params: Default::default(),
    })
}

/// `KEY=VALUE` pairs.
pub type Pairs = Vec<(String, String)>;

/// Splits `--set` values into env parameters (`env.KEY=VALUE`) and algorithm keys.
pub fn split_sets(sets: &[String]) -> Result<(Pairs, Pairs)> {
    let mut env = Vec::new();
    let mut sac = Vec::new();
    for kv in sets {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--set {kv}: expected KEY=VALUE"))?;
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        match k.strip_prefix("env.") {
            Some(p) => env.push((p.to_string(), v)),
            None => sac.push((k, v)),
        }
    }
    Ok((env, sac))
}

/// A command-line value as TOML: an integer, a float, a boolean, or else a string.
pub fn toml_value(text: &str) -> toml::Value {
    if let Ok(i) = text.parse::<i64>() {
        toml::Value::Integer(i)
    } else if let Ok(f) = text.parse::<f64>() {
        toml::Value::Float(f)
    } else if let Ok(b) = text.parse::<bool>() {
        toml::Value::Boolean(b)
    } else {
        toml::Value::String(text.to_string())
    }
}

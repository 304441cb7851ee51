//! `sacsim rollout`: replay recorded cases on sacsim's environments.

use anyhow::{Context, Result};
use sacsim_envs::golden::{self, PendulumFile, ReacherFile};
use sacsim_envs::{EngineKind, ReacherOptions};

use crate::cli::RolloutArgs;

pub fn run(args: RolloutArgs) -> Result<i32> {
    let path = &args.cases;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--cases {}: cannot read the file", path.display()))?;
    let version = env!("CARGO_PKG_VERSION");
    let id = sacsim_envs::lookup(&args.env)
        .with_context(|| format!("--env {}", args.env))?
        .id;
    let out = match id.as_str() {
        "pendulum" => {
            let file: PendulumFile = serde_json::from_str(&text).with_context(|| {
                format!("--cases {}: not a Pendulum cases file", path.display())
            })?;
            let cases = file
                .cases
                .iter()
                .enumerate()
                .map(|(i, c)| golden::rollout_pendulum(c).with_context(|| format!("case {i}")))
                .collect::<Result<Vec<_>>>()?;
            serde_json::to_string_pretty(&PendulumFile {
                source: format!("sacsim {version} Pendulum"),
                note: format!("replay of {}", path.display()),
                cases,
            })?
        }
        "reacher" => {
            let file: ReacherFile = serde_json::from_str(&text)
                .with_context(|| format!("--cases {}: not a Reacher cases file", path.display()))?;
            let engine = EngineKind::parse(
                args.engine
                    .as_deref()
                    .unwrap_or(EngineKind::default().as_str()),
            )
            .expect("clap checks the engine");
            let mut options = ReacherOptions::on(engine);
            options.substeps = args.substeps.unwrap_or(options.substeps);
            let substeps = options.substeps;
            let cases = file
                .cases
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    golden::rollout_reacher(c, options).with_context(|| format!("case {i}"))
                })
                .collect::<Result<Vec<_>>>()?;
            serde_json::to_string_pretty(&ReacherFile {
                source: format!(
                    "sacsim {version} Reacher ({}, {substeps} substeps per 0.02 s)",
                    engine.as_str()
                ),
                note: format!("replay of {}", path.display()),
                cases,
            })?
        }
        other => anyhow::bail!("--env {other}: recorded cases exist for pendulum and reacher only"),
    };
    println!("{out}");
    Ok(0)
}

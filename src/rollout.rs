//! `sacsim rollout`: replay recorded cases on the environment that declares them.

use anyhow::{Context, Result};

use crate::cli::RolloutArgs;

pub fn run(args: RolloutArgs) -> Result<i32> {
    let path = &args.cases;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("--cases {}: cannot read the file", path.display()))?;
    let registration =
        sacsim_envs::lookup(&args.env).with_context(|| format!("--env {}", args.env))?;
    let Some(reference) = registration.reference else {
        let with: Vec<String> = sacsim_envs::registrations()
            .into_iter()
            .filter(|r| r.reference.is_some())
            .map(|r| r.id)
            .collect();
        anyhow::bail!(
            "--env {}: it declares no recorded cases (these do: {})",
            registration.id,
            with.join(", ")
        );
    };
    // The physics options are the env's own parameters, passed through.
    let mut params = sacsim_envs::EnvParams::new();
    if let Some(e) = &args.engine {
        params.insert("engine".into(), toml::Value::String(e.clone()));
    }
    if let Some(n) = args.substeps {
        params.insert("substeps".into(), toml::Value::Integer(n as i64));
    }
    let note = format!("replay of {}", path.display());
    let (out, _) = (reference.rollout)(&text, &params, &note)
        .with_context(|| format!("--env {} --cases {}", registration.id, path.display()))?;
    println!("{out}");
    Ok(0)
}

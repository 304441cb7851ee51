//! `sacsim envs`: every registered environment and every env spec file in a folder.

use anyhow::Result;
use serde_json::json;

use crate::cli::EnvsArgs;

/// One row of the listing.
struct Row {
    id: String,
    obs_dim: Option<usize>,
    act_dim: Option<usize>,
    max_episode_steps: Option<usize>,
    threshold: String,
    source: String,
    summary: String,
    error: Option<String>,
}

fn row_of(spec: &sacsim_envs::EnvSpec) -> Row {
    let threshold = match (spec.success_threshold, spec.reward_threshold) {
        (Some(d), _) => format!("success < {d} m"),
        (None, Some(r)) => format!("return >= {r}"),
        (None, None) => "-".into(),
    };
    Row {
        id: spec.id.clone(),
        obs_dim: Some(spec.obs_dim),
        act_dim: Some(spec.act_dim),
        max_episode_steps: Some(spec.max_episode_steps),
        threshold,
        source: spec.source.clone(),
        summary: spec.summary.clone(),
        error: None,
    }
}

/// The spec with its `[sac]` preset checked for both variants (a bad key or value there would
/// otherwise show only at train time).
fn checked(spec: Result<sacsim_envs::EnvSpec, sacsim_envs::EnvError>) -> Result<Row, String> {
    let spec = spec.map_err(|e| e.to_string())?;
    for variant in [sacsim_sac::Variant::Sac, sacsim_sac::Variant::SacV] {
        let preset =
            sacsim_sac::SacConfig::preset_for(&spec, variant).map_err(|e| e.to_string())?;
        preset
            .validate()
            .map_err(|e| format!("{} [sac] ({} preset): {e}", spec.source, variant.name()))?;
    }
    Ok(row_of(&spec))
}

pub fn run(args: EnvsArgs) -> Result<i32> {
    let mut rows = Vec::new();
    for reg in sacsim_envs::registrations() {
        rows.push(match checked(reg.default_spec()) {
            Ok(row) => row,
            Err(e) => Row {
                id: reg.id.clone(),
                obs_dim: None,
                act_dim: None,
                max_episode_steps: None,
                threshold: "-".into(),
                source: "registry".into(),
                summary: String::new(),
                error: Some(e),
            },
        });
    }
    // Spec files in the folder that are not the compiled-in copies.
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&args.dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    for path in files {
        let embedded = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| sacsim_envs::embedded_asset(&format!("assets/envs/{n}")));
        let same = embedded.is_some_and(|t| std::fs::read_to_string(&path).is_ok_and(|d| d == t));
        if same {
            continue;
        }
        rows.push(
            match checked(sacsim_envs::load_spec_file(&path, &Default::default())) {
                Ok(row) => row,
                Err(e) => Row {
                    id: path
                        .file_stem()
                        .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
                    obs_dim: None,
                    act_dim: None,
                    max_episode_steps: None,
                    threshold: "-".into(),
                    source: path.display().to_string(),
                    summary: String::new(),
                    error: Some(e),
                },
            },
        );
    }
    if args.json {
        for r in &rows {
            println!(
                "{}",
                json!({"id": r.id, "obs_dim": r.obs_dim, "act_dim": r.act_dim,
                    "max_episode_steps": r.max_episode_steps, "threshold": r.threshold,
                    "source": r.source, "summary": r.summary, "error": r.error})
            );
        }
    } else {
        println!(
            "{:<14} {:>4} {:>4} {:>6}  {:<18} source",
            "id", "obs", "act", "steps", "solved when"
        );
        let n = |v: Option<usize>| v.map_or("?".to_string(), |v| v.to_string());
        for r in &rows {
            println!(
                "{:<14} {:>4} {:>4} {:>6}  {:<18} {}",
                r.id,
                n(r.obs_dim),
                n(r.act_dim),
                n(r.max_episode_steps),
                r.threshold,
                r.source
            );
            if let Some(e) = &r.error {
                println!("  error: {e}");
            }
        }
        println!("train one with: sacsim train --env ID, or sacsim train --env-file FILE.toml");
    }
    Ok(0)
}

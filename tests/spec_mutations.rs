//! Bad numbers never panic or hang: every numeric key of an env spec file set to 0, negative,
//! 1e-50, 1e39, 1e308, NaN, infinity, 2^63-1 and wrong array lengths, and keys dropped,
//! duplicated and renamed, each mutant through `sacsim envs`; every mutant `envs` accepts then
//! trains 200 steps and evaluates. Each command runs under a timeout. A refusal must name the
//! mutant file and the key (or, for TOML errors, the line); nothing may panic.

mod util;

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use util::{TempDir, repo, sacsim};

/// A command's exit status, stdout and stderr, or `None` if it ran past `limit` (then killed).
fn run_limited(dir: &Path, args: &[&str], limit: Duration) -> Option<(bool, String, String)> {
    let out_path = dir.join(".stdout");
    let err_path = dir.join(".stderr");
    let mut child = sacsim()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("sacsim starts");
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Some((
        status.success(),
        std::fs::read_to_string(&out_path).unwrap_or_default(),
        std::fs::read_to_string(&err_path).unwrap_or_default(),
    ))
}

/// The base spec (the planar arm, torque control) with its URDF next to it, as `key = value`
/// lines so that each can be replaced, dropped, doubled or renamed.
fn base_lines(urdf: &Path) -> Vec<(String, String)> {
    [
        ("id", "\"mutant\"".to_string()),
        ("kind", "\"reach\"".to_string()),
        ("urdf", format!("{:?}", urdf.display().to_string())),
        ("end_effector", "\"tip\"".to_string()),
        ("control", "\"torque\"".to_string()),
        ("gravity", "true".to_string()),
        ("dt", "0.02".to_string()),
        ("substeps", "4".to_string()),
        ("action_repeat", "1".to_string()),
        ("max_episode_steps", "50".to_string()),
        ("success_threshold", "0.05".to_string()),
        ("reward_threshold", "-3.0".to_string()),
        ("ctrl_weight", "0.05".to_string()),
        ("start_noise", "0.1".to_string()),
        ("home", "[0.1, -0.2, 0.3]".to_string()),
        ("ee_offset", "[0.0, 0.0, 0.01]".to_string()),
        ("sac_v_reward_scale", "20.0".to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The numeric keys and the bad values tried on each.
const SCALARS: &[&str] = &[
    "dt",
    "substeps",
    "action_repeat",
    "max_episode_steps",
    "success_threshold",
    "reward_threshold",
    "ctrl_weight",
    "start_noise",
    "sac_v_reward_scale",
];
const SCALAR_VALUES: &[&str] = &[
    "0",
    "-1",
    "-0.5",
    "1e-50",
    "1e39",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "9223372036854775807",
    "1000001",
    "\"3\"",
    "[1, 2]",
];
const ARRAYS: &[&str] = &["home", "ee_offset"];
const ARRAY_VALUES: &[&str] = &[
    "[]",
    "[0.1]",
    "[0.1, 0.2, 0.3, 0.4]",
    "[1e39, 0, 0]",
    "[1e308, 0, 0]",
    "[nan, 0, 0]",
    "[-inf, 0, 0]",
    "[0, 0, 9223372036854775807]",
    "0.5",
    "\"x\"",
];

struct Mutant {
    name: String,
    /// The key the refusal must name (`None`: a TOML error, which names the line).
    key: Option<String>,
    text: String,
}

fn render(lines: &[(String, String)]) -> String {
    lines
        .iter()
        .map(|(k, v)| format!("{k} = {v}\n"))
        .collect::<String>()
        + "[sac]\ntotal_steps = 200\n"
}

fn mutants(urdf: &Path) -> Vec<Mutant> {
    let base = base_lines(urdf);
    let mut out = Vec::new();
    let mut set = |key: &str, value: &str| {
        let mut lines = base.clone();
        match lines.iter_mut().find(|(k, _)| k == key) {
            Some(l) => l.1 = value.to_string(),
            None => lines.push((key.to_string(), value.to_string())),
        }
        out.push(Mutant {
            name: format!("{key} = {value}"),
            key: Some(key.to_string()),
            text: render(&lines),
        });
    };
    for key in SCALARS {
        for v in SCALAR_VALUES {
            set(key, v);
        }
    }
    for key in ARRAYS {
        for v in ARRAY_VALUES {
            set(key, v);
        }
    }
    for (k, v) in [
        ("goal_box_min", "[1e39, 0, 0]"),
        ("goal_box_min", "[0, 0]"),
        ("substeps", "1000000000000"),
    ] {
        set(k, v);
    }
    for (i, (key, _)) in base.iter().enumerate() {
        let mut dropped = base.clone();
        dropped.remove(i);
        out.push(Mutant {
            name: format!("{key} dropped"),
            key: Some(key.clone()),
            text: render(&dropped),
        });
        let mut doubled = base.clone();
        doubled.insert(i, base[i].clone());
        out.push(Mutant {
            name: format!("{key} twice"),
            key: None,
            text: render(&doubled),
        });
        let mut renamed = base.clone();
        renamed[i].0 = format!("{key}_x");
        out.push(Mutant {
            name: format!("{key} renamed"),
            key: Some(format!("{key}_x")),
            text: render(&renamed),
        });
    }
    out
}

/// Keys whose absence is fine: they have defaults.
fn optional(key: &str) -> bool {
    !matches!(key, "id" | "urdf" | "end_effector")
}

/// Runs every mutant through `envs`, and the accepted ones through a 200-step train and an
/// eval: returns the problems found and how many were refused and trained.
fn check(tmp: &TempDir, all: &[Mutant]) -> (Vec<String>, usize, usize) {
    let envs_dir = tmp.path().join("envs");
    let limit = Duration::from_secs(60);
    let mut problems = Vec::new();
    let (mut refused, mut trained) = (0, 0);
    for (n, m) in all.iter().enumerate() {
        let _ = std::fs::remove_dir_all(&envs_dir);
        std::fs::create_dir_all(&envs_dir).unwrap();
        let file = envs_dir.join("mutant.toml");
        std::fs::write(&file, &m.text).unwrap();
        let file_name = file.display().to_string();
        let Some((_, stdout, stderr)) = run_limited(
            tmp.path(),
            &["envs", "--dir", envs_dir.to_str().unwrap(), "--json"],
            limit,
        ) else {
            problems.push(format!("{}: `sacsim envs` ran past {limit:?}", m.name));
            continue;
        };
        if stderr.contains("panicked") {
            problems.push(format!("{}: `sacsim envs` panicked: {stderr}", m.name));
            continue;
        }
        let row: serde_json::Value = stdout
            .lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .find(|r| r["source"].as_str() == Some(file_name.as_str()) || r["id"] == "mutant")
            .unwrap_or_else(|| panic!("{}: no row for the mutant in {stdout}", m.name));
        if let Some(error) = row["error"].as_str() {
            refused += 1;
            let names_key = match &m.key {
                Some(k) => error.contains(k.as_str()),
                None => error.contains("line "),
            };
            if !error.contains(&file_name) || !names_key {
                problems.push(format!(
                    "{}: the refusal does not name the file and {}: {error}",
                    m.name,
                    m.key.as_deref().unwrap_or("the line")
                ));
            }
            continue;
        }
        if m.key.as_deref().is_some_and(|k| !optional(k)) && m.name.ends_with("dropped") {
            problems.push(format!("{}: accepted without a required key", m.name));
        }
        // Accepted: it trains 200 steps and evaluates, within the limit, without a panic.
        trained += 1;
        let out = format!("run{n}");
        let train = [
            "train",
            "--env-file",
            file.to_str().unwrap(),
            "--out",
            out.as_str(),
            "--steps",
            "200",
            "--threads",
            "1",
            "--quiet",
            "--set",
            "learning_starts=100",
            "--set",
            "batch_size=16",
            "--set",
            "hidden=8,8",
            "--set",
            "eval_interval=200",
            "--set",
            "eval_episodes=1",
            "--set",
            "log_interval=100",
            "--set",
            "checkpoint_interval=0",
        ];
        match run_limited(tmp.path(), &train, limit) {
            None => problems.push(format!("{}: train ran past {limit:?}", m.name)),
            Some((_, _, e)) if e.contains("panicked") => {
                problems.push(format!("{}: train panicked: {e}", m.name))
            }
            // A value inside its range can still make the integration diverge: that is a
            // refusal too, and it must name the file.
            Some((false, _, e)) if e.contains(&file_name) && e.contains("diverged") => {}
            Some((false, _, e)) => problems.push(format!("{}: train failed: {e}", m.name)),
            Some((true, _, _)) => {
                match run_limited(tmp.path(), &["eval", &out, "--episodes", "1"], limit) {
                    None => problems.push(format!("{}: eval ran past {limit:?}", m.name)),
                    Some((ok, _, e)) if !ok || e.contains("panicked") => {
                        problems.push(format!("{}: eval failed: {e}", m.name))
                    }
                    _ => {}
                }
            }
        }
        let _ = std::fs::remove_dir_all(tmp.path().join(&out));
    }
    (problems, refused, trained)
}

fn assert_clean(problems: &[String], all: &[Mutant]) {
    assert!(
        problems.is_empty(),
        "{} of {} mutants:\n{}",
        problems.len(),
        all.len(),
        problems.join("\n")
    );
}

#[test]
fn no_mutated_spec_file_panics_or_hangs_and_every_refusal_names_file_and_key() {
    let tmp = TempDir::new("spec-mutations");
    let all = mutants(&repo().join("assets/urdf/planar3.urdf"));
    let (problems, refused, trained) = check(&tmp, &all);
    assert_clean(&problems, &all);
    // The test means something only if it both refuses and trains.
    assert!(
        refused > 100 && trained > 10,
        "refused {refused}, trained {trained}"
    );
}

/// The servoed arm: its gains, per joint or one for all, through the same checks.
#[test]
fn no_mutated_servo_gain_panics_or_hangs() {
    let tmp = TempDir::new("spec-mutations-servo");
    let urdf: PathBuf = repo().join("assets/urdf/arm7.urdf");
    let base: Vec<(String, String)> = [
        ("id", "\"mutant\"".to_string()),
        ("urdf", format!("{:?}", urdf.display().to_string())),
        ("end_effector", "\"tool\"".to_string()),
        ("control", "\"position\"".to_string()),
        (
            "stiffness",
            "[2000, 2000, 1000, 1000, 400, 200, 100]".to_string(),
        ),
        ("damping", "[200, 200, 80, 80, 20, 10, 5]".to_string()),
        ("dt", "0.02".to_string()),
        ("substeps", "2".to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let extra = [
        "1e12",
        "[1e12, 1, 1, 1, 1, 1, 1]",
        "1e-12",
        "[1, 2, 3, 4, 5, 6, 7, 8]",
    ];
    let mut all = Vec::new();
    for key in ["stiffness", "damping"] {
        for v in SCALAR_VALUES.iter().chain(ARRAY_VALUES).chain(&extra) {
            let mut lines = base.clone();
            lines.iter_mut().find(|(k, _)| k == key).unwrap().1 = v.to_string();
            all.push(Mutant {
                name: format!("{key} = {v}"),
                key: Some(key.to_string()),
                text: render(&lines),
            });
        }
    }
    let (problems, refused, trained) = check(&tmp, &all);
    assert_clean(&problems, &all);
    assert!(
        refused > 20 && trained > 5,
        "refused {refused}, trained {trained}"
    );
}

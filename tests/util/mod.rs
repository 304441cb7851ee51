//! Helpers for driving the real `sacsim` binary.
#![allow(dead_code)]

pub mod wheel;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn sacsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sacsim"))
}

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn run(dir: &Path, args: &[&str]) -> Output {
    sacsim()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("sacsim runs")
}

/// Runs and expects success; returns stdout.
pub fn ok(dir: &Path, args: &[&str]) -> String {
    let out = run(dir, args);
    assert!(
        out.status.success(),
        "sacsim {args:?} failed ({:?}):\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// Runs and expects failure with a one-line error; returns stderr.
pub fn fails(dir: &Path, args: &[&str]) -> String {
    let out = run(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "sacsim {args:?} should fail; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(
        !stderr.contains("panicked"),
        "sacsim {args:?} panicked: {stderr}"
    );
    stderr
}

/// A scratch folder, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("sacsim-cli-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Settings that make a Pendulum run finish in a few seconds.
pub const TINY: &[&str] = &[
    "--steps",
    "600",
    "--set",
    "learning_starts=200",
    "--set",
    "hidden=32,32",
    "--set",
    "batch_size=64",
    "--set",
    "eval_interval=300",
    "--set",
    "eval_episodes=3",
    "--set",
    "log_interval=100",
    "--set",
    "checkpoint_interval=300",
    "--quiet",
];

/// `train --out OUT` with [`TINY`] settings, `extra` taking precedence (a `--steps` in
/// `extra` replaces TINY's).
pub fn tiny_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["train", "--out", out];
    let mut tiny: Vec<&str> = TINY.to_vec();
    if extra.contains(&"--steps") {
        let i = tiny.iter().position(|a| *a == "--steps").unwrap();
        tiny.drain(i..i + 2);
    }
    args.extend(tiny);
    args.extend_from_slice(extra);
    args
}

pub fn train_tiny(dir: &Path, out: &str, extra: &[&str]) -> String {
    ok(dir, &tiny_args(out, extra))
}

/// Every file below `dir` with its size and content, to check that nothing changed.
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Decodes a PNG fully and returns its size.
pub fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // Something was drawn: not a single flat colour.
    assert!(
        buf.iter().any(|&b| b != buf[0]),
        "{} is blank",
        path.display()
    );
    (info.width, info.height)
}

/// The version of the Rerun SDK the binary links, and so of the CLI that checks its files.
pub const RERUN_VERSION: &str = "0.36.3";

/// Whether `rerun --version` of `path` reports [`RERUN_VERSION`].
fn rerun_version_ok(path: &Path) -> Result<(), String> {
    let out = Command::new(path)
        .arg("--version")
        .output()
        .map_err(|e| format!("{}: cannot run: {e}", path.display()))?;
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    if out.status.success() && text.split_whitespace().any(|w| w == RERUN_VERSION) {
        Ok(())
    } else {
        Err(format!(
            "{} reports {:?}: expected version {RERUN_VERSION}",
            path.display(),
            text.trim()
        ))
    }
}

/// The Rerun CLI at [`RERUN_VERSION`]: from `PATH` if it is that version, else installed once
/// (`pip install rerun-sdk==0.36.3`) into a virtual environment under the target folder. Never
/// skips: if it cannot be had, the test fails saying why and how to install it.
pub fn rerun_cli() -> PathBuf {
    static CLI: std::sync::OnceLock<Result<PathBuf, String>> = std::sync::OnceLock::new();
    CLI.get_or_init(find_or_install_rerun)
        .clone()
        .unwrap_or_else(|e| {
            panic!(
                "the .rrd checks need the Rerun CLI {RERUN_VERSION}: {e}\n\
                 install it with: python3 -m pip install rerun-sdk=={RERUN_VERSION}"
            )
        })
}

fn find_or_install_rerun() -> Result<PathBuf, String> {
    let mut why = Vec::new();
    if let Some(paths) = std::env::var_os("PATH") {
        for p in std::env::split_paths(&paths).map(|p| p.join("rerun")) {
            if p.is_file() {
                match rerun_version_ok(&p) {
                    Ok(()) => return Ok(p),
                    Err(e) => why.push(e),
                }
            }
        }
    }
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("rerun-{RERUN_VERSION}"));
    let cli = venv.join("bin/rerun");
    if cli.is_file() && rerun_version_ok(&cli).is_ok() {
        return Ok(cli);
    }
    eprintln!(
        "rerun {RERUN_VERSION} not on PATH ({}): installing rerun-sdk=={RERUN_VERSION} into {}",
        if why.is_empty() {
            "not found".to_string()
        } else {
            why.join("; ")
        },
        venv.display()
    );
    let step = |cmd: &mut Command, what: &str| -> Result<(), String> {
        let out = cmd
            .output()
            .map_err(|e| format!("{what}: cannot run: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "{what} failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        }
    };
    step(
        Command::new("python3").arg("-m").arg("venv").arg(&venv),
        "python3 -m venv",
    )?;
    step(
        Command::new(venv.join("bin/python"))
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .arg(format!("rerun-sdk=={RERUN_VERSION}")),
        "pip install rerun-sdk",
    )?;
    rerun_version_ok(&cli)?;
    Ok(cli)
}

/// `rerun rrd verify FILE`: asserts success and that one file was verified (the CLI exits 0 on a
/// file that is not an RRD at all, so the text is checked too).
pub fn rrd_verify(rerun: &Path, file: &Path) {
    let out = Command::new(rerun)
        .args(["rrd", "verify"])
        .arg(file)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && text.contains("1 file verified"),
        "{}: {text}",
        file.display()
    );
}

/// `rerun rrd print FILE`: the listing of the recording's chunks and entities.
pub fn rrd_print(rerun: &Path, file: &Path) -> String {
    let out = Command::new(rerun)
        .args(["rrd", "print"])
        .arg(file)
        .output()
        .unwrap();
    assert!(out.status.success(), "rerun rrd print {}", file.display());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

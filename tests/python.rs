//! The Python package's pytest suite (`crates/python/tests`), run from `cargo test`: the package
//! is built as an abi3 wheel with `maturin build --release` and installed with pip into a
//! virtual environment under the target folder, with pytest, gymnasium, numpy, onnx,
//! onnxruntime, mypy, optuna, psycopg2, pandas and matplotlib from PyPI, and the tests get this
//! build's `sacsim` binary. The `sacsim.tune` tests start their own PostgreSQL server (Debian's
//! `postgresql` package; `.ci/run` installs it). The same wheel
//! is installed into a fresh virtual environment with no Rust toolchain on its `PATH`, where it
//! makes an env, steps it, trains and loads the policy.

mod util;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use util::repo;

/// What the suite needs from PyPI.
const PYTHON_DEPS: &[&str] = &[
    "maturin>=1.5,<2",
    "pytest",
    "gymnasium==1.4.0",
    "numpy",
    "hypothesis",
    "onnx==1.23.2",
    "onnxruntime==1.32.0",
    "mypy==2.4.1",
    "optuna==5.1.0",
    "psycopg2-binary==2.9.13",
    "pandas==3.1.2",
    "matplotlib==3.11.2",
    "mujoco==4.1.0",
];

fn step(cmd: &mut Command, what: &str) {
    let out = cmd.output().unwrap_or_else(|e| {
        panic!("{what}: cannot run: {e} (Python 3 with venv and pip is needed)")
    });
    assert!(
        out.status.success(),
        "{what} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn pip(python: &Path) -> Command {
    let mut c = Command::new(python);
    c.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
    ]);
    c
}

/// A virtual environment at `dir` (created if missing); returns its interpreter.
fn venv(dir: &Path) -> PathBuf {
    let python = dir.join("bin/python");
    if !python.is_file() {
        step(
            Command::new("python3").arg("-m").arg("venv").arg(dir),
            "python3 -m venv",
        );
    }
    python
}

/// The wheel `maturin build --release` makes of this checkout (built once per test run).
fn wheel() -> &'static Path {
    static WHEEL: OnceLock<PathBuf> = OnceLock::new();
    WHEEL.get_or_init(|| {
        let tools = venv(&PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("python-venv"));
        step(
            pip(&tools).arg("maturin>=1.5,<2"),
            "pip install maturin (install it with: python3 -m pip install 'maturin>=1.5,<2')",
        );
        let out = repo().join("target/python/wheels");
        let _ = std::fs::remove_dir_all(&out);
        // A target folder of its own: this test runs inside a cargo that holds the workspace's.
        step(
            Command::new(tools.parent().expect("venv bin").join("maturin"))
                .args(["build", "--release", "--quiet", "-m"])
                .arg(repo().join("crates/python/Cargo.toml"))
                .arg("--out")
                .arg(&out)
                .env("CARGO_TARGET_DIR", repo().join("target/python")),
            "maturin build --release",
        );
        let wheels: Vec<PathBuf> = std::fs::read_dir(&out)
            .expect("maturin's output folder")
            .map(|e| e.expect("a folder entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "whl"))
            .collect();
        assert_eq!(
            wheels.len(),
            1,
            "one wheel in {}: {wheels:?}",
            out.display()
        );
        let name = wheels[0].file_name().unwrap().to_string_lossy().to_string();
        assert!(
            name.contains("-cp39-abi3-"),
            "{name}: expected an abi3 wheel for CPython 3.9 and later"
        );
        wheels[0].clone()
    })
}

/// The virtual environment with the package's wheel and the suite's dependencies.
fn venv_with_package() -> PathBuf {
    let python = venv(&PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("python-venv"));
    step(
        pip(&python).args(PYTHON_DEPS),
        &format!(
            "pip install {} (install them with: python3 -m pip install {})",
            PYTHON_DEPS.join(" "),
            PYTHON_DEPS
                .iter()
                .map(|d| format!("'{d}'"))
                .collect::<Vec<_>>()
                .join(" ")
        ),
    );
    step(
        pip(&python)
            .args(["--force-reinstall", "--no-deps"])
            .arg(wheel()),
        "pip install the wheel",
    );
    python
}

/// What a user without Rust runs after `pip install sacsim-*.whl`.
const WITHOUT_RUST: &str = r#"
import shutil, sys, tempfile
import numpy as np
import sacsim
assert shutil.which("cargo") is None and shutil.which("rustc") is None, "Rust is on the PATH"
env = sacsim.make("reacher")
obs, _ = env.reset(seed=0)
for _ in range(20):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
assert obs.shape == (10,) and np.isfinite(obs).all() and "reward_dist" in info
venv = sacsim.make_vec("reach-planar3", 8, threads=2)
batch, _ = venv.reset(seed=1)
batch, *_ = venv.step(np.zeros((8, 3)))
assert batch.shape == (8, 18)
with tempfile.TemporaryDirectory() as d:
    run_dir, final = sacsim.train(env="pendulum", steps=500, out=d + "/run", config={"learning_starts": 200})
    policy = sacsim.Policy.load(run_dir)
    assert policy.step == 500 and policy.env_id == "pendulum"
    action = policy(sacsim.make("pendulum").reset(seed=0)[0])
    assert action.shape == (1,) and abs(action[0]) <= 2.0
    policy.export_onnx(d + "/p.onnx")
    try:
        sacsim.Policy.load_onnx(d + "/p.onnx")
        raise SystemExit("onnxruntime is not installed here: load_onnx must say so")
    except ImportError as e:
        assert "pip install onnxruntime" in str(e), e
print("ok", sacsim.__file__, final["mean_return"])
"#;

#[test]
fn the_wheel_installs_and_works_without_rust() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("wheel-venv");
    let _ = std::fs::remove_dir_all(&dir);
    let python = venv(&dir);
    // The interpreter's own folders and the system's: no ~/.cargo/bin, no rustup.
    let path = format!("{}:/usr/local/bin:/usr/bin:/bin", dir.join("bin").display());
    for tool in ["cargo", "rustc"] {
        for folder in path.split(':') {
            assert!(
                !Path::new(folder).join(tool).exists(),
                "{folder}/{tool} exists: this test needs a PATH without a Rust toolchain"
            );
        }
    }
    let without_rust = |c: &mut Command| {
        c.env("PATH", &path);
        for (k, _) in std::env::vars_os() {
            let k = k.to_string_lossy().to_string();
            if k.starts_with("CARGO") || k.starts_with("RUST") {
                c.env_remove(k);
            }
        }
    };
    let mut install = pip(&python);
    install.arg(wheel());
    without_rust(&mut install);
    step(&mut install, "pip install the wheel without Rust");
    let mut run = Command::new(&python);
    run.args(["-c", WITHOUT_RUST]).current_dir(&dir);
    without_rust(&mut run);
    let out = run.output().expect("the venv's python runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the wheel without Rust:\n{text}");
    assert!(
        text.contains(&format!("ok {}", dir.display())),
        "sacsim imported from the fresh venv: {text}"
    );
    // The console script the wheel installs (its help needs no optuna).
    let mut tune = Command::new(dir.join("bin/sacsim-tune"));
    tune.arg("--help");
    without_rust(&mut tune);
    let out = tune.output().expect("sacsim-tune runs");
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && help.contains("--study-name") && help.contains("--storage"),
        "sacsim-tune --help: {help}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn python_package_pytest_suite() {
    let python = venv_with_package();
    let bin = Path::new(env!("CARGO_BIN_EXE_sacsim"));
    let out = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(repo().join("crates/python/tests"))
        .env("SACSIM_BIN", bin)
        .current_dir(repo())
        .output()
        .expect("pytest runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("{text}");
    assert!(out.status.success(), "pytest failed:\n{text}");
    assert!(text.contains(" passed"), "{text}");
}

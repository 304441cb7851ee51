//! The Python package's pytest suite (`crates/python/tests`), run from `cargo test`: the package
//! is built and installed with pip into a virtual environment under the target folder, with
//! pytest, gymnasium and numpy from PyPI, and the tests get this build's `sacsim` binary.

mod util;

use std::path::{Path, PathBuf};
use std::process::Command;

use util::repo;

/// What the suite needs from PyPI.
const PYTHON_DEPS: &[&str] = &[
    "maturin>=1.5,<2",
    "pytest",
    "gymnasium==1.4.0",
    "numpy",
    "hypothesis",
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

/// `PATH` with `dir` first (the build backend runs the venv's `maturin`).
fn path_with(dir: &Path) -> std::ffi::OsString {
    let mut paths = vec![dir.to_path_buf()];
    if let Some(p) = std::env::var_os("PATH") {
        paths.extend(std::env::split_paths(&p));
    }
    std::env::join_paths(paths).expect("PATH entries join")
}

/// The virtual environment with the package built from this checkout.
fn venv_with_package() -> PathBuf {
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let python = venv.join("bin/python");
    if !python.is_file() {
        step(
            Command::new("python3").arg("-m").arg("venv").arg(&venv),
            "python3 -m venv",
        );
    }
    let pip = || {
        let mut c = Command::new(&python);
        c.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ]);
        c
    };
    step(
        pip().args(PYTHON_DEPS),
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
    // A target folder of its own: this test runs inside a cargo that holds the workspace's.
    let target = repo().join("target/python");
    step(
        pip()
            .args(["--no-build-isolation", "--force-reinstall", "--no-deps"])
            .arg(repo().join("crates/python"))
            .env("CARGO_TARGET_DIR", &target)
            .env("PATH", path_with(&venv.join("bin"))),
        "pip install ./crates/python",
    );
    python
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

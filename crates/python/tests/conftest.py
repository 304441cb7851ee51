"""Shared helpers of the Python package's tests (run by `cargo test --release --test python`,
which builds the package into a virtual environment and sets SACSIM_BIN)."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


def sacsim_bin() -> str:
    path = os.environ.get("SACSIM_BIN")
    if not path or not os.path.isfile(path):
        raise RuntimeError(
            "SACSIM_BIN is not the sacsim binary: run these tests with "
            "`cargo test --release --test python`, or build with `cargo build --release` and set "
            "SACSIM_BIN=target/release/sacsim"
        )
    return path


def cli(*args, cwd=None) -> str:
    out = subprocess.run([sacsim_bin(), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    assert out.returncode == 0, f"sacsim {args} failed:\n{out.stdout}\n{out.stderr}"
    return out.stdout


@pytest.fixture
def repo() -> pathlib.Path:
    return REPO

"""The package is typed: `py.typed` and the extension's stubs let `mypy --strict` check a user's
script (and the package itself), and catch misuse through real types."""

import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent / "typed_scripts"


def mypy(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", *args],
        capture_output=True,
        text=True,
    )


def test_a_user_script_type_checks_and_runs(tmp_path):
    out = mypy(str(HERE / "user_script.py"))
    assert out.returncode == 0, out.stdout + out.stderr
    run = subprocess.run([sys.executable, str(HERE / "user_script.py"), str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_the_package_type_checks_strictly():
    out = mypy("-p", "sacsim")
    assert out.returncode == 0, out.stdout + out.stderr


def test_misuse_is_caught_with_the_stubs_types():
    out = mypy(str(HERE / "wrong_script.py"))
    assert out.returncode == 1, out.stdout
    text = out.stdout
    assert 'Incompatible types in assignment (expression has type "int", variable has type "str")' in text
    assert 'expression has type "list[str]", variable has type "int"' in text
    assert 'Argument "steps" to "train" has incompatible type "str"' in text
    assert 'Argument "num_envs" to "make_vec" has incompatible type "str"' in text
    assert text.count("error:") == 4, text

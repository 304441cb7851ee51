"""One run driver: a run resumed from the command line and the same run resumed from Python
write byte-identical run folders (checkpoints, config, env record, actions.json, evals, and
the metrics rows but for their wall-clock columns); and a resume on changed physics is
refused from Python as from the command line."""

import pathlib
import shutil

import pytest

import sacsim
from conftest import cli

TINY = {
    "learning_starts": 200,
    "hidden": [32, 32],
    "batch_size": 64,
    "eval_interval": 300,
    "eval_episodes": 3,
    "log_interval": 100,
    "checkpoint_interval": 300,
}
# Wall-clock columns of metrics.csv: the only bytes two identical runs may differ in.
TIMING = {"wall_time", "env_steps_per_sec", "updates_per_sec"}


def folder(root: pathlib.Path) -> dict:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if p.is_dir() or rel.parts[0] == "plots":
            continue  # plots are the command line's own addition
        data = p.read_bytes()
        if rel.name == "metrics.csv":
            lines = data.decode().splitlines()
            header = lines[0].split(",")
            keep = [i for i, h in enumerate(header) if h not in TIMING]
            data = "\n".join(
                ",".join(row.split(",")[i] for i in keep) for row in lines
            ).encode()
        out[str(rel)] = data
    return out


def test_a_run_resumed_from_python_is_the_run_resumed_from_the_cli(tmp_path):
    sacsim.train(env="pendulum", steps=600, out=tmp_path / "cli", config=TINY)
    shutil.copytree(tmp_path / "cli", tmp_path / "py")
    cli("train", "--resume", tmp_path / "cli", "--steps", "1200", "--quiet")
    sacsim.train(out=tmp_path / "py", resume=True, steps=1200)
    a, b = folder(tmp_path / "cli"), folder(tmp_path / "py")
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name] == b[name], f"{name} differs"
    assert "actions.json" in a and "env/record.json" in a
    assert any(n.startswith("checkpoints/step-000001200") for n in a)


def test_a_resume_on_changed_physics_is_refused_from_python(tmp_path, repo):
    urdf = tmp_path / "planar3.urdf"
    shutil.copy(repo / "assets/urdf/planar3.urdf", urdf)
    spec = tmp_path / "arm.toml"
    text = (repo / "assets/envs/reach-planar3.toml").read_text()
    text = text.replace("../urdf/planar3.urdf", "planar3.urdf").replace(
        'id = "reach-planar3"', 'id = "arm"'
    )
    spec.write_text(text)
    small = {**TINY, "hidden": [8, 8], "batch_size": 16, "learning_starts": 100}
    sacsim.train(env_file=spec, steps=300, out=tmp_path / "run", config=small)
    spec.write_text(text.replace("substeps = 4", "substeps = 8"))
    with pytest.raises(ValueError, match="substeps is 8, was 4"):
        sacsim.train(out=tmp_path / "run", resume=True, steps=600)
    with pytest.warns(UserWarning, match="continuing on a changed env"):
        sacsim.train(out=tmp_path / "run", resume=True, steps=600, allow_env_change=True)

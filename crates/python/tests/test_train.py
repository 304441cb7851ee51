"""sacsim.train is the CLI's trainer: the same weights byte for byte, the same run folder
(resumable by the CLI and back), policies that act as `sacsim eval` does, errors as exceptions."""

import json
import os
import pathlib
import signal

import numpy as np
import pytest

import sacsim
from conftest import cli

TINY = {
    "hidden": [32, 32],
    "batch_size": 64,
    "learning_starts": 200,
    "eval_interval": 300,
    "eval_episodes": 3,
    "log_interval": 100,
    "checkpoint_interval": 300,
}
TINY_SETS = [f"--set={k}={','.join(map(str, v)) if isinstance(v, list) else v}" for k, v in TINY.items()]


def model(run) -> bytes:
    return (pathlib.Path(run) / "checkpoints/step-000000600/model.safetensors").read_bytes()


def test_train_gives_the_cli_weights_and_run_folder(tmp_path):
    rows = []
    run, final = sacsim.train(
        env="pendulum", config=TINY, out=tmp_path / "py", steps=600, seed=3, callback=rows.append
    )
    cli("train", "--env", "pendulum", "--steps", 600, "--seed", 3, "--out", tmp_path / "cli", "--quiet", "--threads", 1, *TINY_SETS)
    assert model(run) == model(tmp_path / "cli"), "the same weights, byte for byte"
    assert (tmp_path / "py/config.toml").read_text() == (tmp_path / "cli/config.toml").read_text()
    assert [r["step"] for r in rows] == [100, 200, 300, 400, 500, 600]
    assert {"critic_loss", "alpha", "episode_return"} <= set(rows[-1])
    assert final["step"] == 600 and len(final["returns"]) == 3 and final["success_rate"] is None
    assert (tmp_path / "py/metrics.csv").read_text().splitlines()[1:] != []
    # The policy on its own acts as `sacsim eval` does: the same mean return on the same episodes.
    policy = sacsim.Policy.load(run)
    assert policy.step == 600 and policy.env_id == "pendulum"
    assert policy.weights["actor.fc1.weight"].shape == (32, 3)
    n, seed = 4, 1_000_003
    venv = sacsim.make_vec("pendulum", n, threads=2)
    obs, _ = venv.reset(seed=seed)
    returns, done = np.zeros(n), np.zeros(n, dtype=bool)
    while not done.all():
        obs, r, te, tr, _ = venv.step(policy(obs))
        returns += np.where(done, 0.0, r)
        done |= te | tr
    evaluated = json.loads(cli("eval", run, "--episodes", n, "--json"))
    assert evaluated["mean_return"] == returns.mean()
    one = policy(obs[0])
    assert one.shape == (1,) and one.tobytes() == policy(obs[:1])[0].tobytes()


def test_runs_resume_across_python_and_the_cli(tmp_path):
    cli("train", "--env", "pendulum", "--steps", 600, "--out", tmp_path / "straight", "--quiet", "--threads", 1, *TINY_SETS)
    # Python trains 300 steps, the CLI resumes to 600.
    sacsim.train(env="pendulum", config=TINY, out=tmp_path / "a", steps=300)
    cli("train", "--resume", tmp_path / "a", "--steps", 600, "--quiet", "--threads", 1)
    assert model(tmp_path / "a") == model(tmp_path / "straight")
    # The CLI trains 300 steps, Python resumes to 600.
    cli("train", "--env", "pendulum", "--steps", 300, "--out", tmp_path / "b", "--quiet", "--threads", 1, *TINY_SETS)
    sacsim.train(out=tmp_path / "b", resume=True, steps=600)
    assert model(tmp_path / "b") == model(tmp_path / "straight")


def test_ctrl_c_stops_with_a_checkpoint(tmp_path):
    def interrupt(row):
        if row["step"] == 400:
            os.kill(os.getpid(), signal.SIGINT)

    # Python turns SIGINT into KeyboardInterrupt only if SIGINT was not ignored when it started
    # (a background job's is): install that handler for this test. The signal goes to the
    # process, as Ctrl-C's does, so any thread may take it and Python sees it a moment later:
    # the run is long enough (200,000 steps) that it cannot end first.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            sacsim.train(env="pendulum", config={**TINY, "checkpoint_interval": 100_000}, out=tmp_path / "r", steps=200_000, callback=interrupt)
    finally:
        signal.signal(signal.SIGINT, previous)
    cks = sorted((tmp_path / "r/checkpoints").glob("step-*"))
    assert cks, "a checkpoint was saved"
    assert 400 <= int(cks[-1].name.split("-")[1]) < 100_000
    run, final = sacsim.train(out=tmp_path / "r", resume=True, steps=1_000)
    assert final["step"] == 1_000


def test_training_errors_are_exceptions(tmp_path):
    with pytest.raises(ValueError, match="batch_size"):
        sacsim.train(env="pendulum", config={"batch_size": 0}, out=tmp_path / "x")
    with pytest.raises(ValueError, match="no_such_key"):
        sacsim.train(env="pendulum", config={"no_such_key": 1}, out=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(sacsim.DivergedError, match="not finite"):
        sacsim.train(
            env="pendulum",
            config={**TINY, "critic_lr": 1e30, "actor_lr": 1e30, "alpha_lr": 1e30},
            out=tmp_path / "d",
            steps=2_000,
        )
    assert issubclass(sacsim.DivergedError, RuntimeError)
    with pytest.raises(FileNotFoundError, match="nowhere"):
        sacsim.train(out=tmp_path / "nowhere", resume=True)

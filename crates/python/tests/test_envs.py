"""Every registered env and an env spec file are real Gymnasium environments."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sacsim


def test_every_registered_env_passes_check_env():
    ids = sacsim.env_ids()
    assert {"pendulum", "reacher", "reach-arm7", "reach-planar3"} <= set(ids)
    for env_id in ids:
        env = sacsim.make(env_id)
        # check_env's own advice (unbounded observations, a [-2, 2] action box) is what it says
        # of Gymnasium's Pendulum-v1 and Reacher-v5 as well; every check itself must pass.
        check_env(env, skip_render_check=True)


def test_an_env_file_passes_check_env(repo):
    env = sacsim.make_from_file(repo / "assets/envs/reach-planar3.toml", substeps=2)
    check_env(env, skip_render_check=True)
    assert env.spec_info["source"].endswith("reach-planar3.toml")


def test_the_passive_checker_raises_no_warning():
    for env_id in sacsim.env_ids():
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env = gymnasium.make(f"sacsim/{env_id}-v0")
            env.reset(seed=0)
            for _ in range(3):
                env.step(env.action_space.sample())


def test_step_returns_gymnasium_values_with_reward_terms_and_success():
    env = sacsim.make("reach-arm7")
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float64 and obs.shape == (30,) and info == {}
    obs, reward, terminated, truncated, info = env.step(np.zeros(7))
    assert isinstance(reward, float) and terminated is False and truncated is False
    assert set(info) == {"reward_dist", "reward_ctrl", "is_success"}
    assert reward == pytest.approx(info["reward_dist"] + info["reward_ctrl"])
    # The goal minus the end effector closes the observation; reward_dist is minus its norm.
    assert info["reward_dist"] == pytest.approx(-np.linalg.norm(obs[-3:]))
    # Reacher has no success criterion.
    env = sacsim.make("reacher")
    env.reset(seed=0)
    assert "is_success" not in env.step(np.zeros(2))[4]
    # Truncation at the time limit.
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[3] for _ in range(50)]
    assert ends == [False] * 49 + [True]


def test_bad_input_becomes_python_exceptions_with_the_cli_messages(tmp_path):
    with pytest.raises(ValueError, match="cartpole"):
        sacsim.make("cartpole")
    with pytest.raises(ValueError, match="substeps"):
        sacsim.make("reacher", substeps=0)
    with pytest.raises(ValueError, match="speed"):
        sacsim.make("reacher", speed=3)
    with pytest.raises(FileNotFoundError, match="nowhere.toml"):
        sacsim.make_from_file(tmp_path / "nowhere.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('id = "b"\nurdf = "missing.urdf"\nend_effector = "tip"\n')
    with pytest.raises(FileNotFoundError, match="missing.urdf"):
        sacsim.make_from_file(bad)
    env = sacsim.make("reacher")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="3 values"):
        env.step(np.zeros(3))
    with pytest.raises(FileNotFoundError):
        sacsim.Policy.load(tmp_path / "no-run")

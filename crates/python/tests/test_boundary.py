"""The Python boundary: envs work from any thread and are collected anywhere, a vector env
refuses actions of the wrong shape, and bad input never reaches Python as a Rust panic."""

import gc
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import sacsim


def test_envs_step_from_a_thread_pool_as_they_do_on_the_main_thread():
    def episode(seed):
        env = sacsim.make("pendulum")
        obs, _ = env.reset(seed=seed)
        total = 0.0
        for _ in range(50):
            obs, r, *_ = env.step(np.array([0.5]))
            total += r
        return obs.tolist(), total

    here = [episode(s) for s in range(6)]
    with ThreadPoolExecutor(max_workers=3) as pool:
        there = list(pool.map(episode, range(6)))
    assert here == there


def test_an_env_made_on_one_thread_is_used_and_collected_on_another():
    env = sacsim.make("pendulum")
    venv = sacsim.make_vec("reacher", 4, threads=2)
    errors = []

    def use_and_drop():
        nonlocal env, venv
        try:
            env.reset(seed=0)
            env.step(np.array([0.1]))
            venv.reset(seed=0)
            venv.step(np.zeros((4, 2)))
            env = None
            venv = None
            gc.collect()
        except BaseException as e:  # noqa: BLE001 - a PanicException is a BaseException
            errors.append(e)

    t = threading.Thread(target=use_and_drop)
    t.start()
    t.join()
    assert errors == []
    assert env is None and venv is None


@pytest.mark.parametrize("shape", [(2, 3), (6,), (3, 2, 1), (3, 3)])
def test_a_vector_env_refuses_actions_of_the_wrong_shape(shape):
    venv = sacsim.make_vec("reacher", 3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(3, 2\)"):
        venv.step(np.ones(shape))
    obs, *_ = venv.step(np.ones((3, 2)))
    assert obs.shape == (3, 10)


def test_bad_numbers_are_value_errors_never_panics():
    env = sacsim.make("reacher")
    env.reset(seed=0)
    for bad in [np.array([np.nan, 0.0]), np.array([np.inf, 0.0]), np.array([0.0])]:
        with pytest.raises(ValueError):
            env.step(bad)
    # Huge but finite actions are clipped to the action space, as MuJoCo clips controls.
    env.step(np.array([1e300, -1e300]))
    with pytest.raises(ValueError, match="threads"):
        sacsim.make_vec("pendulum", 2, threads=100_000)
    with pytest.raises(ValueError, match="threads"):
        sacsim.train(env="pendulum", steps=10, threads=100_000)
    with pytest.raises(ValueError, match="buffer_size"):
        sacsim.train(env="pendulum", steps=10, config={"buffer_size": 4611686018427387904})
    with pytest.raises(ValueError, match="substeps"):
        sacsim.make("reacher", substeps=1_000_000_000_000)


def test_internal_error_is_an_exception_subclass():
    assert issubclass(sacsim.InternalError, RuntimeError)
    assert issubclass(sacsim.InternalError, Exception)

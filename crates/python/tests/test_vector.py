"""The vector env is the Rust VecEnv: bit-identical to single copies seeded the same way and
for every thread count, with Gymnasium 1.x's same-step autoreset."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import sacsim
from sacsim import _sacsim


def actions(t, n, ad, scale):
    k = np.arange(n * ad).reshape(n, ad)
    return np.sin((t * 31 + k * 17) * 0.173) * scale


@pytest.mark.parametrize("env_id,steps,scale", [("pendulum", 230, 2.0), ("reacher", 120, 1.2), ("reach-arm7", 70, 1.0)])
def test_copies_match_single_envs_and_autoreset_is_same_step(env_id, steps, scale):
    n, seed = 5, 11
    venv = sacsim.make_vec(env_id, n, threads=2)
    assert isinstance(venv, VectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    singles = [sacsim.make(env_id) for _ in range(n)]
    obs, _ = venv.reset(seed=seed)
    want = np.stack([e.reset(seed=_sacsim.derive_seed(seed, i))[0] for i, e in enumerate(singles)])
    assert obs.tobytes() == want.tobytes()
    ad = venv.single_action_space.shape[0]
    ended_steps = 0
    for t in range(steps):
        a = actions(t, n, ad, scale)
        obs, rewards, term, trunc, infos = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, info = e.step(a[i])
            assert r == rewards[i] and te == term[i] and tr == trunc[i]
            if te or tr:
                # The true last observation, then the next episode's first in its row.
                ended_steps += 1
                assert infos["_final_obs"][i]
                assert infos["final_obs"][i].tobytes() == o.tobytes(), f"step {t} copy {i}"
                first_term = "_" + next(iter(info))
                assert infos["_final_info"][i] and not infos[first_term][i]
                for k, v in info.items():
                    assert infos["final_info"][k][i] == v
                o, _ = e.reset()
                assert obs[i].tobytes() == o.tobytes(), f"step {t} copy {i}: first obs after the reset"
            else:
                assert obs[i].tobytes() == o.tobytes(), f"step {t} copy {i}"
                if "final_obs" in infos:
                    assert not infos["_final_obs"][i] and infos["final_obs"][i] is None
                for k, v in info.items():
                    assert infos[k][i] == v and infos["_" + k][i]
    assert ended_steps >= n, "every copy crossed its time limit"


def test_any_thread_count_gives_identical_arrays():
    def trace(threads):
        venv = sacsim.make_vec("reacher", 7, threads=threads)
        obs, _ = venv.reset(seed=4)
        out = [obs.tobytes()]
        for t in range(60):
            obs, r, te, tr, infos = venv.step(actions(t, 7, 2, 1.0))
            out += [obs.tobytes(), r.tobytes(), tr.tobytes()]
            if "final_obs" in infos:
                out += [f.tobytes() for f in infos["final_obs"] if f is not None]
        return out

    one = trace(1)
    assert trace(2) == one
    assert trace(3) == one


def test_gymnasium_make_vec_uses_the_rust_vector_env():
    import gymnasium

    venv = gymnasium.make_vec("sacsim/reacher-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 10)
    venv.step(np.zeros((3, 2)))

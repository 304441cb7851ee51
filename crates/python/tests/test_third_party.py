"""A learner that is not sacsim's trains on a sacsim env: a pure-numpy cross-entropy search over
linear policies, CleanRL-style, through the Gymnasium vector API."""

import numpy as np

import sacsim


def episode_returns(venv, weights, seed):
    """Mean return of each candidate (one copy per candidate) over one episode."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=seed)
    returns, done = np.zeros(n), np.zeros(n, dtype=bool)
    while not done.all():
        a = np.clip(np.einsum("nij,nj->ni", weights, obs), -1.0, 1.0)
        obs, r, te, tr, _ = venv.step(a)
        returns += np.where(done, 0.0, r)
        done |= te | tr
    return returns


def test_cross_entropy_search_learns_the_planar_reach():
    pop, elite = 32, 6
    venv = sacsim.make_vec("reach-planar3", pop, threads=2)
    od, ad = venv.single_observation_space.shape[0], venv.single_action_space.shape[0]
    rng = np.random.default_rng(0)
    mean, std = np.zeros((ad, od)), np.full((ad, od), 0.5)
    first = None
    for it in range(15):
        cand = mean + std * rng.standard_normal((pop, ad, od))
        ret = episode_returns(venv, cand, seed=it)
        if first is None:
            first = ret.mean()
        best = cand[np.argsort(ret)[-elite:]]
        mean, std = best.mean(0), best.std(0) + 0.02
    final = episode_returns(venv, np.repeat(mean[None], pop, 0), seed=99).mean()
    assert final > first + 2.0, f"random {first:.2f} -> learned {final:.2f}"

"""No input reaches Python as a Rust panic: hypothesis draws shapes, dtypes, NaN and huge
values, seeds and env parameters for every entry point of the package. Whatever it draws, the
call either works or raises an ``Exception`` (``ValueError``, ``TypeError``, ``OverflowError``,
...); a ``pyo3_runtime.PanicException`` (a ``BaseException``) or a ``sacsim.InternalError``
(a panic the boundary caught) fails the test."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sacsim

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)

ENVS = ["pendulum", "reacher", "reach-planar3", "reach-arm7"]
MADE = {e: sacsim.make(e) for e in ENVS}
VECS = {e: sacsim.make_vec(e, 3, threads=2) for e in ["pendulum", "reacher"]}

FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e-310, np.nan, np.inf, 3e38, 1e39]),
)
DTYPES = st.sampled_from(
    [np.float64, np.float32, np.float16, np.int64, np.int8, np.uint8, np.bool_, np.complex128, object]
)


@st.composite
def arrays(draw, min_dims=0, max_dims=3):
    shape = tuple(draw(st.lists(st.integers(0, 4), min_size=min_dims, max_size=max_dims)))
    values = draw(st.lists(FLOATS, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
    dtype = draw(DTYPES)
    a = np.array(values, dtype=np.float64).reshape(shape)
    with np.errstate(all="ignore"):
        try:
            return a.astype(dtype)
        except (ValueError, OverflowError, TypeError):
            return a


def call(f, *args, **kwargs):
    try:
        return f(*args, **kwargs)
    except sacsim.InternalError:
        raise  # a Rust panic, caught at the boundary: still a bug
    except Exception:  # noqa: BLE001 - any other Exception is a refusal
        return None


SEEDS = st.one_of(
    st.none(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, 2**63 - 1, 2**64 - 1, 2**64, -1]),
    st.floats(allow_nan=True),
    st.text(max_size=3),
)


@SETTINGS
@given(env=st.sampled_from(ENVS), seed=SEEDS, action=arrays(), steps=st.integers(1, 3))
def test_single_envs_never_panic(env, seed, action, steps):
    e = MADE[env]
    call(e.reset, seed=seed)
    for _ in range(steps):
        call(e.step, action)
    # Whatever came before, the env still resets and steps.
    e.reset(seed=1)
    e.step(e.action_space.sample())


@SETTINGS
@given(env=st.sampled_from(sorted(VECS)), seed=SEEDS, actions=arrays(max_dims=3))
def test_vector_envs_never_panic(env, seed, actions):
    v = VECS[env]
    call(v.reset, seed=seed)
    call(v.step, actions)
    v.reset(seed=2)
    v.step(v.action_space.sample())


PARAM_VALUES = st.one_of(
    st.integers(-(2**70), 2**70),
    FLOATS,
    st.text(max_size=5),
    st.booleans(),
    st.none(),
    st.lists(st.integers(-3, 3), max_size=3),
    st.sampled_from(["chain", "rapier", "torque"]),
)
PARAM_KEYS = st.sampled_from(
    ["substeps", "engine", "dt", "home", "start_noise", "max_episode_steps", "stiffness", "nope"]
)


@SETTINGS
@given(
    env=st.sampled_from(ENVS),
    params=st.dictionaries(PARAM_KEYS, PARAM_VALUES, max_size=3),
    num_envs=st.integers(-2, 4),
    threads=st.integers(-2, 300),
)
def test_parameters_never_panic(env, params, num_envs, threads):
    e = call(sacsim.make, env, **params)
    if e is not None:
        e.reset(seed=0)
        e.step(e.action_space.sample())
    v = call(sacsim.make_vec, env, num_envs, threads=threads, **params)
    if v is not None:
        v.reset(seed=0)
        v.step(v.action_space.sample())


@SETTINGS
@given(
    key=st.sampled_from(
        ["buffer_size", "batch_size", "hidden", "num_envs", "gamma", "tau", "total_steps", "x"]
    ),
    value=PARAM_VALUES,
    threads=st.integers(-1, 300),
)
def test_train_arguments_never_panic(tmp_path_factory, key, value, threads):
    out = tmp_path_factory.mktemp("fuzz")
    config = {"learning_starts": 50, "hidden": [4], "batch_size": 8, "eval_interval": 0, key: value}
    call(sacsim.train, env="pendulum", steps=60, out=out / "run", config=config, threads=threads)


def test_policy_inputs_never_panic(tmp_path):
    run, _ = sacsim.train(
        env="pendulum",
        steps=120,
        out=tmp_path / "run",
        config={"learning_starts": 50, "hidden": [4], "batch_size": 8, "eval_interval": 0},
    )
    policy = sacsim.Policy.load(run)

    @SETTINGS
    @given(obs=arrays(max_dims=3))
    def check(obs):
        call(policy, obs)

    check()
    assert policy(np.zeros(3)).shape == (1,)

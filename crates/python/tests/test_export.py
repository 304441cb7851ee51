"""Exported policies: every registered env's policy, both variants, several checkpoints of one
run, written as ONNX by `Policy.export_onnx` and `sacsim export` (the same bytes), accepted by
`onnx.checker`, and run by onnxruntime to the actions of `sacsim.Policy` within 1e-5 on 2,000
observations from real rollouts and scaled copies of them; `Policy.load_onnx` on top."""

import json
import subprocess
import sys

import numpy as np
import onnx
import onnxruntime
import pytest

import sacsim
from conftest import cli, sacsim_bin

STEPS = 600
CHECKPOINTS = [200, 400, 600]
CONFIG = {
    "learning_starts": 150,
    "checkpoint_interval": 200,
    "eval_interval": 600,
    "eval_episodes": 1,
    "log_interval": 200,
}
TOLERANCE = 1e-5


def observations(env_id: str, rows: int = 2000) -> np.ndarray:
    """``rows`` observations: half from rollouts of random actions, half the same scaled by 3
    and by 0.25 (inputs off the training distribution, where the squash saturates)."""
    env = sacsim.make(env_id)
    env.action_space.seed(5)
    obs, _ = env.reset(seed=11)
    real = []
    while len(real) < rows // 2:
        real.append(obs)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
    real = np.array(real)
    quarter = rows // 4
    return np.concatenate([real, 3.0 * real[:quarter], 0.25 * real[quarter : rows // 2]])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One short run per registered env and variant, with three checkpoints each."""
    out = {}
    for env_id in sacsim.env_ids():
        for variant in ["sac", "sac-v"]:
            run, _ = sacsim.train(
                env=env_id,
                config={**CONFIG, "variant": variant},
                out=tmp_path_factory.mktemp(f"{env_id}-{variant}") / "run",
                steps=STEPS,
                seed=2,
            )
            out[(env_id, variant)] = run
    return out


def test_every_env_and_variant_exports_to_the_same_actions(runs, tmp_path):
    assert {e for e, _ in runs} == set(sacsim.env_ids()) and len(runs) == 2 * len(sacsim.env_ids())
    worst = 0.0
    for (env_id, variant), run in runs.items():
        obs = observations(env_id)
        assert obs.shape[0] == 2000 and np.isfinite(obs).all()
        for step in CHECKPOINTS:
            policy = sacsim.Policy.load(run, checkpoint=step)
            assert policy.step == step and policy.variant == variant
            path = tmp_path / f"{env_id}-{variant}-{step}.onnx"
            policy.export_onnx(path)
            model = onnx.load(path)
            onnx.checker.check_model(model, full_check=True)
            assert [i.name for i in model.graph.input] == ["obs"]
            assert [o.name for o in model.graph.output] == ["action"]
            meta = {p.key: p.value for p in model.metadata_props}
            assert meta["env_id"] == env_id and meta["sacsim_version"] == sacsim.__version__
            assert meta["variant"] == variant and meta["env_steps"] == str(step)
            low, high = policy.action_bounds
            assert json.loads(meta["action_low"]) == low.tolist()
            assert json.loads(meta["action_high"]) == high.tolist()
            names = json.loads(meta["obs_names"])
            assert len(names) == policy.obs_dim == obs.shape[1] and len(set(names)) == len(names)

            session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
            (got,) = session.run(["action"], {"obs": obs.astype(np.float32)})
            assert got.dtype == np.float32 and got.shape == (2000, policy.act_dim)
            want = policy(obs)
            err = float(np.abs(got - want).max())
            worst = max(worst, err)
            assert err <= TOLERANCE, f"{env_id} {variant} step {step}: max |onnx - policy| = {err}"
            # A batch of one and the dynamic batch dimension.
            (one,) = session.run(["action"], {"obs": obs[:1].astype(np.float32)})
            assert np.abs(one[0] - want[0]).max() <= TOLERANCE
    print(f"worst |onnxruntime - Policy| over every env, variant and checkpoint: {worst:.3g}")


def test_the_cli_writes_the_same_model(runs, tmp_path):
    for (env_id, variant), run in runs.items():
        cli("export", run, "--step", 400, "--onnx", tmp_path / "cli.onnx")
        sacsim.Policy.load(run, checkpoint=400).export_onnx(tmp_path / "py.onnx")
        assert (tmp_path / "cli.onnx").read_bytes() == (tmp_path / "py.onnx").read_bytes(), (env_id, variant)


def test_load_onnx_acts_as_the_policy(runs, tmp_path):
    run = runs[("reacher", "sac")]
    policy = sacsim.Policy.load(run)
    policy.export_onnx(tmp_path / "p.onnx")
    shipped = sacsim.Policy.load_onnx(tmp_path / "p.onnx")
    obs = observations("reacher", 200)
    assert shipped.obs_dim == policy.obs_dim and shipped.act_dim == policy.act_dim
    assert shipped.env_id == "reacher" and shipped.step == policy.step and shipped.variant == "sac"
    for a, b in zip(shipped.action_bounds, policy.action_bounds):
        assert a.tolist() == b.tolist()
    got = shipped(obs)
    assert got.dtype == np.float64 and got.shape == (200, 2)
    assert np.abs(got - policy(obs)).max() <= TOLERANCE
    assert shipped(obs[0]).shape == (2,)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        shipped(np.zeros(3))
    with pytest.raises(ValueError, match="keeps its weights in the graph"):
        shipped.weights
    shipped.export_onnx(tmp_path / "copy.onnx")
    assert (tmp_path / "copy.onnx").read_bytes() == (tmp_path / "p.onnx").read_bytes()
    with pytest.raises(FileNotFoundError, match="no such ONNX file"):
        sacsim.Policy.load_onnx(tmp_path / "missing.onnx")
    (tmp_path / "other.onnx").write_bytes(b"not a model")
    with pytest.raises(ValueError, match=r"other\.onnx: not a readable ONNX model"):
        sacsim.Policy.load_onnx(tmp_path / "other.onnx")


def test_load_onnx_without_onnxruntime_names_the_package(runs, tmp_path):
    sacsim.Policy.load(runs[("pendulum", "sac")]).export_onnx(tmp_path / "p.onnx")
    # A fresh interpreter where `import onnxruntime` fails, as on a machine without it.
    script = (
        "import sys; sys.modules['onnxruntime'] = None\n"
        "import sacsim\n"
        "try:\n"
        f"    sacsim.Policy.load_onnx({str(tmp_path / 'p.onnx')!r})\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert "needs the onnxruntime package: pip install onnxruntime" in out.stdout, out


def test_export_errors_name_the_path(runs, tmp_path):
    policy = sacsim.Policy.load(runs[("pendulum", "sac")])
    target = tmp_path / "no-such-folder" / "p.onnx"
    with pytest.raises(OSError, match="no-such-folder/p.onnx: cannot write the exported policy"):
        policy.export_onnx(target)
    assert not (tmp_path / "no-such-folder").exists()
    # The CLI: a missing run folder and an unwritable target, each named, nothing written.
    out = subprocess.run(
        [sacsim_bin(), "export", tmp_path / "nope", "--onnx", tmp_path / "x.onnx"], capture_output=True, text=True
    )
    assert out.returncode != 0 and "nope" in out.stderr and not (tmp_path / "x.onnx").exists()
    out = subprocess.run(
        [sacsim_bin(), "export", runs[("pendulum", "sac")], "--onnx", target], capture_output=True, text=True
    )
    assert out.returncode != 0 and "no-such-folder/p.onnx" in out.stderr, out.stderr
    out = subprocess.run(
        [sacsim_bin(), "export", runs[("pendulum", "sac")], "--step", "123", "--onnx", tmp_path / "x.onnx"],
        capture_output=True,
        text=True,
    )
    assert out.returncode != 0 and "no checkpoint at step 123" in out.stderr, out.stderr
    assert list(tmp_path.iterdir()) == [], "a failed export leaves nothing behind"

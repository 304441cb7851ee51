"""`python -m sacsim.bench`: sacsim's Reacher from Python beside Gymnasium's MuJoCo Reacher-v5,
measured in the same run, and the Python call's overhead over the Rust `VecEnv` step.

Needs `gymnasium[mujoco]` for the reference (`pip install "gymnasium[mujoco]"`). Each figure is
the median of `--repeats` timed runs; the contenders alternate within each repeat.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from typing import Any, Optional

import numpy as np

import sacsim
from sacsim import _sacsim


def _single_rate(env: Any, actions: np.ndarray, steps: int) -> float:
    env.reset(seed=0)
    t = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[k % len(actions)])
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t)


def _vec_rate(venv: Any, actions: np.ndarray, steps: int) -> float:
    venv.reset(seed=0)
    t = time.perf_counter()
    for k in range(steps):
        venv.step(actions[k % len(actions)])
    return float(steps * venv.num_envs / (time.perf_counter() - t))


def main(argv: Optional[list[str]] = None) -> None:
    p = argparse.ArgumentParser(prog="python -m sacsim.bench", description=__doc__)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--steps", type=int, default=20_000, help="single-env steps per repeat")
    p.add_argument("--vec-steps", type=int, default=1_000, help="vectorised steps per repeat")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--engines", default="rapier,chain", help="comma-separated engines of sacsim's Reacher to measure")
    p.add_argument("--json", action="store_true", help="one JSON object")
    args = p.parse_args(argv)

    import gymnasium

    try:
        ref_single = gymnasium.make("Reacher-v5")
    except Exception as e:  # noqa: BLE001 - the message says what to install
        raise SystemExit(f"Gymnasium's Reacher-v5 is not available ({e}): pip install \"gymnasium[mujoco]\"")
    rng = np.random.default_rng(0)
    n, threads = args.num_envs, args.threads
    single_actions = rng.uniform(-1, 1, size=(997, 2))
    vec_actions = rng.uniform(-1, 1, size=(97, n, 2))
    ref_vec = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("Reacher-v5") for _ in range(n)])
    fixed = vec_actions[0]
    engines = args.engines.split(",")
    ours = {
        engine: (
            sacsim.make("reacher", engine=engine),
            gymnasium.make("sacsim/reacher-v0", engine=engine),
            sacsim.make_vec("reacher", n, threads=threads, engine=engine),
        )
        for engine in engines
    }

    keys = ["single", "single_gym_make", "vec", "python_vec_s", "rust_vec_s"]
    rows: dict[str, list[float]] = {"gymnasium_single": [], "gymnasium_sync_vec": []}
    rows.update({f"{engine}_{k}": [] for engine in engines for k in keys})
    for _ in range(args.repeats):
        rows["gymnasium_single"].append(_single_rate(ref_single, single_actions, args.steps // 4))
        rows["gymnasium_sync_vec"].append(_vec_rate(ref_vec, vec_actions, max(args.vec_steps // 20, 20)))
        for engine, (single, gym_made, vec) in ours.items():
            rows[f"{engine}_single"].append(_single_rate(single, single_actions, args.steps))
            rows[f"{engine}_single_gym_make"].append(_single_rate(gym_made, single_actions, args.steps))
            rows[f"{engine}_vec"].append(_vec_rate(vec, vec_actions, args.vec_steps))
            # The overhead: the same fixed actions, the Python call against the Rust loop alone.
            vec.reset(seed=0)
            t = time.perf_counter()
            for _ in range(args.vec_steps):
                vec.step(fixed)
            rows[f"{engine}_python_vec_s"].append((time.perf_counter() - t) / args.vec_steps)
            rows[f"{engine}_rust_vec_s"].append(
                _sacsim.time_rust_vec_step(n, threads, fixed, args.vec_steps, 0, "reacher", None, {"engine": engine})
            )
    med = {k: statistics.median(v) for k, v in rows.items()}
    result: dict[str, Any] = {
        "machine": platform.processor() or platform.machine(),
        "repeats": args.repeats,
        "num_envs": n,
        "threads": threads,
        "gymnasium_reacher_v5_steps_per_s": med["gymnasium_single"],
        "gymnasium_sync_vec_env_steps_per_s": med["gymnasium_sync_vec"],
        "engines": {},
    }
    for engine in engines:
        # Overhead per repeat (same repeat, back to back), then the median.
        overheads = [py / rs - 1.0 for py, rs in zip(rows[f"{engine}_python_vec_s"], rows[f"{engine}_rust_vec_s"])]
        result["engines"][engine] = {
            "single_steps_per_s": med[f"{engine}_single"],
            "single_gymnasium_make_steps_per_s": med[f"{engine}_single_gym_make"],
            "single_ratio": med[f"{engine}_single"] / med["gymnasium_single"],
            "single_ratio_through_gymnasium_make": med[f"{engine}_single_gym_make"] / med["gymnasium_single"],
            "vec_env_steps_per_s": med[f"{engine}_vec"],
            "vec_ratio": med[f"{engine}_vec"] / med["gymnasium_sync_vec"],
            "python_vec_step_us": med[f"{engine}_python_vec_s"] * 1e6,
            "rust_vec_step_us": med[f"{engine}_rust_vec_s"] * 1e6,
            "python_overhead": statistics.median(overheads),
        }
    if args.json:
        print(json.dumps(result))
        return
    print(f"Reacher from Python, median of {args.repeats} repeats (contenders alternate in each repeat)")
    print(f"  gymnasium.make('Reacher-v5') (MuJoCo), one env: {med['gymnasium_single']:.0f} steps/s; "
          f"SyncVectorEnv of {n} Reacher-v5: {med['gymnasium_sync_vec']:.0f} env-steps/s")
    for engine in engines:
        r = result["engines"][engine]
        print(f"  engine={engine}:")
        print(f"    one env, random actions:   sacsim.make {r['single_steps_per_s']:>10.0f} steps/s   "
              f"gymnasium.make('sacsim/reacher-v0', engine='{engine}') {r['single_gymnasium_make_steps_per_s']:>10.0f}   "
              f"ratio {r['single_ratio']:.1f}x ({r['single_ratio_through_gymnasium_make']:.1f}x through gymnasium.make)")
        print(f"    {n} copies, {threads} threads:  sacsim.make_vec {r['vec_env_steps_per_s']:>10.0f} env-steps/s   "
              f"ratio {r['vec_ratio']:.1f}x")
        print(f"    Python call over the Rust VecEnv step ({n} copies): {r['python_vec_step_us']:.1f} us vs "
              f"{r['rust_vec_step_us']:.1f} us: overhead {100 * r['python_overhead']:.1f}%")


if __name__ == "__main__":
    main()

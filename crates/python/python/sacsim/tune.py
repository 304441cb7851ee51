"""``python -m sacsim.tune`` (``sacsim-tune``): hyperparameter searches and seed studies of
sacsim runs on Optuna, with rl-baselines3-zoo's vocabulary. Trials are shared through Optuna's
storage, so any number of workers on any number of machines join one study by naming the same
database (``postgresql+psycopg2://...``, ``sqlite:///...``) or journal file (``*.log``).

    python -m sacsim.tune --env pendulum --space assets/tune/sac.toml --study-name p \\
        --trials 8 --steps 20000 --seeds-per-trial 2 --out tune/p
    python -m sacsim.tune best --study-name p --storage tune/p/study.log --out best.toml
    python -m sacsim.tune report --study-name p --storage tune/p/study.log --out tune/p/report

A trial runs its seeds with :func:`sacsim.train` side by side in this process, each in its own
run folder ``OUT/trial-<number>/seed-<k>/``; it reports the mean over its seeds of each
evaluation (``trial.report``), is pruned when the pruner says so, and its value is the mean over
seeds of the final policy's evaluation (mean return). Needs ``pip install "sacsim[tune]"``
(optuna; psycopg2 for PostgreSQL; pandas and matplotlib for ``report``).
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

try:  # Python 3.11+
    import tomllib
except ImportError:  # pragma: no cover - Python 3.9 and 3.10
    import tomli as tomllib  # type: ignore[no-redef,import-not-found,unused-ignore]

from . import _sacsim
from ._sacsim import DivergedError
from .train import train as _train

__all__ = ["Space", "SpaceError", "load_space", "main"]

#: Heartbeat of a running trial in an RDB storage (seconds); a trial whose worker stopped
#: beating for ``GRACE_PERIOD`` is marked failed and retried once by the next worker.
HEARTBEAT_INTERVAL = 10
GRACE_PERIOD = 20

#: ``learning_rate`` in a space sets the three learning rates together, as SB3's does.
LEARNING_RATE_KEYS = ("actor_lr", "critic_lr", "alpha_lr")
#: Keys a trial sets itself from ``--steps``, ``--n-evaluations``, ``--eval-episodes``.
RESERVED = {"seed", "total_steps", "eval_interval", "eval_episodes", "log_interval", "checkpoint_interval", "variant"}


def _optuna() -> Any:
    try:
        import optuna
    except ImportError as e:
        raise SystemExit('sacsim.tune needs optuna: pip install "sacsim[tune]" (or pip install optuna)') from e
    return optuna


class SpaceError(ValueError):
    """A search space file that cannot be used: the message names the file and the key."""


@dataclass
class Param:
    """One dimension of the space, in Optuna's terms."""

    name: str
    kind: str
    low: Any = None
    high: Any = None
    step: Any = None
    log: bool = False
    choices: list[Any] = field(default_factory=list)

    def suggest(self, trial: Any) -> Any:
        if self.kind == "float":
            return trial.suggest_float(self.name, self.low, self.high, step=self.step, log=self.log)
        if self.kind == "int":
            return trial.suggest_int(self.name, self.low, self.high, step=self.step or 1, log=self.log)
        # Optuna's categorical choices are scalars: a list (a network's widths) goes as its text.
        picked = trial.suggest_categorical(self.name, [_choice_key(c) for c in self.choices])
        return _choice_value(self, picked)

    def example(self) -> Any:
        """A value of the space, to check it resolves before any trial runs."""
        if self.kind == "categorical":
            return self.choices[0]
        return self.low


def _choice_key(c: Any) -> Any:
    return ",".join(str(x) for x in c) if isinstance(c, list) else c


def _choice_value(p: Param, key: Any) -> Any:
    for c in p.choices:
        if _choice_key(c) == key:
            return c
    raise ValueError(f"{p.name}: {key!r} is not one of the space's choices")


@dataclass
class Space:
    """A search space: ``[sac]`` keys and ``env.`` parameters."""

    path: str
    params: list[Param]

    def sample(self, trial: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        """The trial's values as ``(config, env_params)`` for :func:`sacsim.train`."""
        return self.split({p.name: p.suggest(trial) for p in self.params})

    def split(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        config: dict[str, Any] = {}
        env: dict[str, Any] = {}
        for name, v in values.items():
            if name.startswith("env."):
                env[name[4:]] = v
            elif name == "learning_rate":
                config.update({k: v for k in LEARNING_RATE_KEYS})
            else:
                config[name] = v
        return config, env

    def from_params(self, params: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """``(config, env_params)`` of a finished trial's ``params`` (categorical lists back)."""
        by_name = {p.name: p for p in self.params}
        values = {}
        for k, v in params.items():
            p = by_name.get(k)
            values[k] = _choice_value(p, v) if p is not None and p.kind == "categorical" else v
        return self.split(values)


def _number(path: str, key: str, field_name: str, v: Any, integer: bool) -> Any:
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or (isinstance(v, float) and not math.isfinite(v)):
        want = "an integer" if integer else "a finite number"
        raise SpaceError(f"{path}: '{key}': {field_name} is {v!r}: expected {want}")
    return v if integer else float(v)


def _param(path: str, key: str, spec: Any) -> Param:
    if not isinstance(spec, dict):
        raise SpaceError(
            f"{path}: '{key}': expected a table such as {{ type = \"float\", low = 1e-4, high = 1e-2, log = true }}"
        )
    kind = spec.get("type")
    allowed = {
        "float": {"type", "low", "high", "step", "log"},
        "int": {"type", "low", "high", "step", "log"},
        "categorical": {"type", "choices"},
    }
    if kind not in allowed:
        raise SpaceError(f"{path}: '{key}': type is {kind!r}: expected \"float\", \"int\" or \"categorical\"")
    extra = sorted(set(spec) - allowed[kind])
    if extra:
        raise SpaceError(f"{path}: '{key}': unknown field {extra[0]!r} for type {kind} (expected {sorted(allowed[kind])})")
    if kind == "categorical":
        choices = spec.get("choices")
        if not isinstance(choices, list) or not choices:
            raise SpaceError(f"{path}: '{key}': choices must be a non-empty list")
        keys = [_choice_key(c) for c in choices]
        if len(set(map(repr, keys))) != len(keys):
            raise SpaceError(f"{path}: '{key}': choices repeat a value")
        for c in choices:
            if isinstance(c, dict) or (isinstance(c, list) and any(isinstance(x, (list, dict)) for x in c)):
                raise SpaceError(f"{path}: '{key}': choice {c!r}: expected a number, a string, a bool or a list of numbers")
        return Param(key, kind, choices=list(choices))
    integer = kind == "int"
    for f in ("low", "high"):
        if f not in spec:
            raise SpaceError(f"{path}: '{key}': {f} is missing")
    low = _number(path, key, "low", spec["low"], integer)
    high = _number(path, key, "high", spec["high"], integer)
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise SpaceError(f"{path}: '{key}': log is {log!r}: expected true or false")
    step = spec.get("step")
    if step is not None:
        step = _number(path, key, "step", step, integer)
        if step <= 0:
            raise SpaceError(f"{path}: '{key}': step is {step}: expected a positive number")
        if log:
            raise SpaceError(f"{path}: '{key}': step and log = true cannot be combined (Optuna refuses it)")
    if not low < high:
        raise SpaceError(f"{path}: '{key}': low {low} is not below high {high}")
    if log and low <= 0:
        raise SpaceError(f"{path}: '{key}': log = true needs low > 0, found {low}")
    return Param(key, kind, low=low, high=high, step=step, log=log)


def load_space(path: "os.PathLike[str] | str", env: Optional[str] = None, env_file: Optional[str] = None) -> Space:
    """Reads and checks a space file: every key a ``[sac]`` key, ``learning_rate`` or an
    ``env.`` parameter of the env, every range one Optuna accepts; with ``env`` or
    ``env_file``, one value of each is resolved into a run config to catch what the trainer
    would refuse."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            table = tomllib.load(f)
    except FileNotFoundError:
        raise SpaceError(f"{p}: no such search space file") from None
    except tomllib.TOMLDecodeError as e:
        raise SpaceError(f"{p}: not valid TOML: {e}") from None
    if not table:
        raise SpaceError(f"{p}: the space is empty: expected keys such as batch_size = {{ type = \"categorical\", choices = [64, 128] }}")
    sac_keys = set(_sacsim.sac_keys())
    params = []
    for key, spec in table.items():
        if key == "env" and isinstance(spec, dict) and "type" not in spec:
            # [env] table: env parameters.
            for k, s in spec.items():
                params.append(_param(p, f"env.{k}", s))
            continue
        if key in RESERVED:
            raise SpaceError(f"{p}: '{key}': set by sacsim.tune itself (--steps, --n-evaluations, --eval-episodes, seeds); not searchable")
        if not key.startswith("env.") and key != "learning_rate" and key not in sac_keys:
            raise SpaceError(
                f"{p}: '{key}': unknown key (expected a [sac] key, learning_rate, or env.PARAMETER; [sac] keys: {', '.join(sorted(sac_keys))})"
            )
        if key == "learning_rate" and any(k in table for k in LEARNING_RATE_KEYS):
            raise SpaceError(f"{p}: 'learning_rate' sets {', '.join(LEARNING_RATE_KEYS)}: do not search them too")
        params.append(_param(p, key, spec))
    space = Space(p, params)
    if env is not None or env_file is not None:
        for param in params:
            config, env_params = space.split({param.name: param.example()})
            try:
                _sacsim.resolve_run_config(env, env_file, env_params, config, 0, 1000)
            except (ValueError, FileNotFoundError) as e:
                raise SpaceError(f"{p}: '{param.name}': {e}") from None
    return space


def _storage(url: Optional[str], out: str) -> Any:
    """Optuna's storage for ``--storage``: an RDB URL (with heartbeats and one retry of a trial
    whose worker died), a journal file (``*.log``), or by default ``OUT/study.log``."""
    optuna = _optuna()
    if url is None:
        os.makedirs(out, exist_ok=True)
        url = os.path.join(out, "study.log")
    if url.endswith(".log") and "://" not in url:
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        folder = os.path.dirname(os.path.abspath(url))
        if not os.path.isdir(folder):
            raise SystemExit(f"--storage {url}: no such folder {folder}")
        return JournalStorage(JournalFileBackend(url))
    if "://" not in url:
        raise SystemExit(f"--storage {url}: expected a database URL (postgresql+psycopg2://..., sqlite:///...) or a journal file ending in .log")
    from optuna.storages import RDBStorage

    try:
        from optuna.storages import RetryHeartbeatStaleTrialCallback as Retry
    except ImportError:  # Optuna before 4.9
        from optuna.storages import RetryFailedTrialCallback as Retry
    kwargs: dict[str, Any] = {"heartbeat_interval": HEARTBEAT_INTERVAL, "grace_period": GRACE_PERIOD}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        for attempt in range(5):
            try:
                try:
                    return RDBStorage(url, heartbeat_stale_trial_callback=Retry(max_retry=1), **kwargs)
                except TypeError:  # Optuna before 4.9
                    return RDBStorage(url, failed_trial_callback=Retry(max_retry=1), **kwargs)
            except Exception as e:  # noqa: BLE001 - any driver error: say which storage
                # Workers that start together race to create Optuna's tables: the loser's
                # CREATE fails on the winner's, and a second look finds them.
                racing = type(e).__name__ in ("IntegrityError", "ProgrammingError")
                if racing and attempt < 4:
                    time.sleep(0.5 * (attempt + 1))
                    continue
                raise SystemExit(f"--storage {url}: cannot open the database: {type(e).__name__}: {e}") from None
        raise AssertionError("unreachable")


def _sampler(name: str, seed: Optional[int]) -> Any:
    """The sampler of ``--sampler``: TPE (multivariate) or random, each trial drawing from a
    generator seeded by ``(--seed, trial number)``, so workers started with one ``--seed``
    never repeat each other's draws and a study's draws do not depend on which worker ran
    which trial (TPE's still depend on the history it has seen)."""
    optuna = _optuna()
    import warnings

    def make(trial_seed: Optional[int]) -> Any:
        if name == "tpe":
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                return optuna.samplers.TPESampler(n_startup_trials=5, seed=trial_seed, multivariate=True)
        return optuna.samplers.RandomSampler(seed=trial_seed)

    class PerTrialSeeded(optuna.samplers.BaseSampler):  # type: ignore[misc,name-defined,unused-ignore]
        def __init__(self) -> None:
            self.inner = make(seed)

        def before_trial(self, study: Any, trial: Any) -> None:
            if seed is not None:
                self.inner = make((seed * 1_000_003 + trial.number) % 2**32)
            self.inner.before_trial(study, trial)

        def infer_relative_search_space(self, study: Any, trial: Any) -> Any:
            return self.inner.infer_relative_search_space(study, trial)

        def sample_relative(self, study: Any, trial: Any, search_space: Any) -> Any:
            return self.inner.sample_relative(study, trial, search_space)

        def sample_independent(self, study: Any, trial: Any, param_name: str, param_distribution: Any) -> Any:
            return self.inner.sample_independent(study, trial, param_name, param_distribution)

        def after_trial(self, study: Any, trial: Any, state: Any, values: Any) -> None:
            self.inner.after_trial(study, trial, state, values)

        def reseed_rng(self) -> None:
            self.inner.reseed_rng()

    return PerTrialSeeded()


def _pruner(name: str, n_evaluations: int) -> Any:
    optuna = _optuna()
    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=n_evaluations // 3)
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=1, reduction_factor=4, min_early_stopping_rate=0)
    return optuna.pruners.NopPruner()


class _Stop(Exception):
    """Raised in a seed's callback to end its run: the trial was pruned or a seed diverged."""


class _Trial:
    """One trial's seeds, trained side by side; their evaluations meet here."""

    def __init__(self, trial: Any, seeds: int) -> None:
        self.trial = trial
        self.seeds = seeds
        self.lock = threading.Lock()
        self.evals: dict[int, dict[int, float]] = {}
        self.curve: list[tuple[int, float]] = []
        self.stop: Optional[str] = None

    def on_eval(self, k: int, row: dict[str, Any]) -> None:
        with self.lock:
            if self.stop is not None:
                raise _Stop(self.stop)
            step = int(row["step"])
            at = self.evals.setdefault(step, {})
            at[k] = float(row["mean_return"])
            if len(at) == self.seeds:
                mean = sum(at.values()) / self.seeds
                self.curve.append((step, mean))
                self.trial.report(mean, len(self.curve))
                if self.trial.should_prune():
                    self.stop = f"pruned at step {step} (mean evaluation {mean:.4g})"
                    raise _Stop(self.stop)

    def halt(self, why: str) -> None:
        with self.lock:
            if self.stop is None:
                self.stop = why


@dataclass
class Settings:
    """What every trial of a study shares (the study's ``base`` attribute)."""

    env: Optional[str]
    env_file: Optional[str]
    steps: int
    seeds_per_trial: int
    n_evaluations: int
    eval_episodes: int
    threads: int
    out: str

    def config(self, sampled: dict[str, Any]) -> dict[str, Any]:
        interval = max(self.steps // self.n_evaluations, 1)
        return {
            **sampled,
            "eval_interval": interval,
            "eval_episodes": self.eval_episodes,
            "log_interval": interval,
            "checkpoint_interval": 0,
        }


def _objective(space: Space, s: Settings) -> Any:
    optuna = _optuna()

    def objective(trial: Any) -> float:
        config, env_params = space.sample(trial)
        run = _Trial(trial, s.seeds_per_trial)
        dirs = [os.path.join(s.out, f"trial-{trial.number}", f"seed-{k}") for k in range(s.seeds_per_trial)]
        trial.set_user_attr("run_dirs", [os.path.abspath(d) for d in dirs])
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")
        finals: list[Optional[dict[str, Any]]] = [None] * s.seeds_per_trial
        errors: list[Optional[BaseException]] = [None] * s.seeds_per_trial
        threads_each = max(1, s.threads // s.seeds_per_trial)

        seconds: list[float] = [0.0] * s.seeds_per_trial

        def seed(k: int) -> None:
            start = time.perf_counter()
            try:
                _, finals[k] = _train(
                    env=s.env,
                    env_file=s.env_file,
                    env_params=env_params,
                    config=s.config(config),
                    out=dirs[k],
                    steps=s.steps,
                    seed=k,
                    threads=threads_each,
                    eval_callback=lambda row: run.on_eval(k, row),
                    force=True,
                )
            except BaseException as e:  # noqa: BLE001 - handed to the trial below
                errors[k] = e
                run.halt(f"seed {k}: {type(e).__name__}: {e}")
            finally:
                seconds[k] = time.perf_counter() - start

        workers = [threading.Thread(target=seed, args=(k,), name=f"trial-{trial.number}-seed-{k}") for k in range(s.seeds_per_trial)]
        started = time.perf_counter()
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        # The training's own time: each seed's sacsim.train call, and the trial's span of them.
        trial.set_user_attr("train_seconds", seconds)
        trial.set_user_attr("train_wall_seconds", time.perf_counter() - started)
        trial.set_user_attr("eval_curve", run.curve)
        diverged = [e for e in errors if isinstance(e, DivergedError)]
        if diverged:
            trial.set_user_attr("diverged", str(diverged[0]))
            raise optuna.TrialPruned(f"diverged: {diverged[0]}")
        stopped = [e for e in errors if isinstance(e, _Stop)]
        other = [e for e in errors if e is not None and not isinstance(e, _Stop)]
        if other:
            raise other[0]
        if stopped:
            trial.set_user_attr("pruned", run.stop)
            raise optuna.TrialPruned(run.stop)
        done = [f for f in finals if f is not None]
        returns = [float(f["mean_return"]) for f in done]
        trial.set_user_attr("seed_returns", returns)
        with open(os.path.join(dirs[0], "config.toml")) as f:
            trial.set_user_attr("config_toml", f.read())
        return sum(returns) / len(returns)

    return objective


def _optimize(args: argparse.Namespace, argv: Sequence[str]) -> None:
    optuna = _optuna()
    if (args.env is None) == (args.env_file is None):
        raise SystemExit("expected one of --env ID and --env-file FILE")
    if args.env is not None and args.env not in _sacsim.env_ids():
        raise SystemExit(f"--env {args.env}: unknown env (registered: {', '.join(_sacsim.env_ids())})")
    for name in ("trials", "steps", "seeds_per_trial", "n_evaluations", "eval_episodes", "threads"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} is {getattr(args, name)}: expected at least 1")
    env_file = os.path.abspath(args.env_file) if args.env_file else None
    try:
        space = load_space(args.space, args.env, env_file)
    except SpaceError as e:
        raise SystemExit(str(e)) from None
    out = args.out
    settings = Settings(args.env, env_file, args.steps, args.seeds_per_trial, args.n_evaluations, args.eval_episodes, args.threads, out)
    storage = _storage(args.storage, out)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=args.study_name,
        storage=storage,
        sampler=_sampler(args.sampler, args.seed),
        pruner=_pruner(args.pruner, args.n_evaluations),
        direction="maximize",
        load_if_exists=True,
    )
    attrs = study.user_attrs
    base = {k: v for k, v in vars(settings).items() if k != "out"}
    if "base" not in attrs:
        with open(args.space) as f:
            space_text = f.read()
        study.set_user_attr("command", shlex.join(["python", "-m", "sacsim.tune", *argv]))
        study.set_user_attr("base", base)
        study.set_user_attr("space", space_text)
    elif attrs["base"] != base:
        theirs = attrs["base"]
        changed = sorted(k for k in base if theirs.get(k) != base[k])
        study_values = ", ".join(f"{k}={theirs.get(k)!r}" for k in changed)
        raise SystemExit(
            f"study {args.study_name}: this worker's {', '.join(changed)} differ from the study's "
            f"({study_values}): join it with the same settings"
        )
    counted = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.RUNNING, optuna.trial.TrialState.PRUNED)
    callbacks = []
    if args.max_total_trials is not None:
        # As the zoo counts: running trials too, else the study overshoots by the workers.
        if len(study.get_trials(deepcopy=False, states=counted)) >= args.max_total_trials:
            print(f"study {args.study_name}: already {args.max_total_trials} trials; nothing to do")
            return
        callbacks.append(optuna.study.MaxTrialsCallback(args.max_total_trials, states=counted))
    start = time.perf_counter()
    study.optimize(_objective(space, settings), n_trials=args.trials, callbacks=callbacks, gc_after_trial=False)
    print(f"study {args.study_name}: {len(study.trials)} trials in the study; this worker took {time.perf_counter() - start:.1f} s")
    try:
        best = study.best_trial
        print(f"best: trial {best.number}, value {best.value:.6g}, params {best.params}")
    except ValueError:
        print("no trial completed yet")


def _load_study(args: argparse.Namespace) -> Any:
    optuna = _optuna()
    if args.storage is None:
        raise SystemExit("--storage is needed: the study's database URL or journal file")
    storage = _storage(args.storage, os.path.dirname(args.storage) or ".")
    try:
        return optuna.load_study(study_name=args.study_name, storage=storage)
    except KeyError:
        names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
        raise SystemExit(f"--study-name {args.study_name}: no such study in {args.storage} (studies: {', '.join(names) or 'none'})") from None


def _best(args: argparse.Namespace) -> None:
    study = _load_study(args)
    try:
        best = study.best_trial
    except ValueError:
        raise SystemExit(f"study {args.study_name}: no trial has completed yet") from None
    text = best.user_attrs.get("config_toml")
    if text is None:
        raise SystemExit(f"study {args.study_name}: trial {best.number} keeps no config (not written by sacsim.tune)")
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}: trial {best.number} (value {best.value:.6g}), seed 0: sacsim train --config {args.out}")


def iqm(scores: Sequence[float]) -> float:
    """The interquartile mean: the mean of the middle 50% (rliable's ``aggregate_iqm``,
    ``scipy.stats.trim_mean(scores, 0.25)``)."""
    xs = sorted(scores)
    cut = int(0.25 * len(xs))
    middle = xs[cut : len(xs) - cut]
    return sum(middle) / len(middle)


def iqm_interval(scores: Sequence[float], reps: int = 2000, seed: int = 0) -> tuple[float, float]:
    """The 95% stratified bootstrap interval of the IQM (rliable's percentile method: runs are
    resampled with replacement within the one task)."""
    import numpy as np

    x = np.asarray(scores, dtype=np.float64)
    rng = np.random.default_rng(seed)
    samples = x[rng.integers(0, len(x), size=(reps, len(x)))]
    samples.sort(axis=1)
    cut = int(0.25 * len(x))
    means = samples[:, cut : len(x) - cut].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def _report(args: argparse.Namespace) -> None:
    study = _load_study(args)
    os.makedirs(args.out, exist_ok=True)
    try:
        frame = study.trials_dataframe(attrs=("number", "value", "datetime_start", "datetime_complete", "duration", "params", "state"))
    except ImportError as e:
        raise SystemExit(f'report needs pandas: pip install "sacsim[tune]" ({e})') from None
    csv = os.path.join(args.out, "report.csv")
    frame.to_csv(csv)
    written = [csv]
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from optuna.visualization import matplotlib as ovm
    except ImportError as e:
        raise SystemExit(f'report needs matplotlib: pip install "sacsim[tune]" ({e})') from None
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plots: list[tuple[str, Callable[[Any], Any]]] = [("optimization_history.png", ovm.plot_optimization_history)]
        finished = [t for t in study.trials if t.state.name == "COMPLETE"]
        if len(finished) >= 2 and len({tuple(sorted(t.params.items())) for t in finished}) >= 2:
            plots.append(("param_importances.png", ovm.plot_param_importances))
        for name, plot in plots:
            figure: Any = plot(study).figure
            figure.savefig(os.path.join(args.out, name), dpi=110, bbox_inches="tight")
            plt.close(figure)
            written.append(os.path.join(args.out, name))
    fig, ax = plt.subplots(figsize=(8, 5))
    for t in study.trials:
        curve = t.user_attrs.get("eval_curve") or []
        if curve:
            steps, values = zip(*curve)
            ax.plot(steps, values, marker=".", label=f"trial {t.number} ({t.state.name.lower()})")
    ax.set_xlabel("env step")
    ax.set_ylabel("mean evaluation return over seeds")
    ax.set_title(f"{study.study_name}: each trial's evaluations")
    if ax.lines:
        ax.legend(fontsize="small", ncol=2)
    curves = os.path.join(args.out, "eval_curves.png")
    fig.savefig(curves, dpi=110, bbox_inches="tight")
    plt.close(fig)
    written.append(curves)
    lines = ["number,state,seeds,mean,iqm,iqm_ci95_low,iqm_ci95_high"]
    for t in study.trials:
        returns = t.user_attrs.get("seed_returns") or []
        if len(returns) >= 2:
            lo, hi = iqm_interval(returns)
            lines.append(f"{t.number},{t.state.name},{len(returns)},{sum(returns) / len(returns)!r},{iqm(returns)!r},{lo!r},{hi!r}")
    seeds_csv = os.path.join(args.out, "seeds.csv")
    with open(seeds_csv, "w") as f:
        f.write("\n".join(lines) + "\n")
    written.append(seeds_csv)
    print("wrote " + ", ".join(written))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sacsim.tune", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", help="a registered env id")
    p.add_argument("--env-file", help="an env spec file")
    p.add_argument("--space", required=True, help="the search space (TOML)")
    p.add_argument("--study-name", required=True)
    p.add_argument("--storage", help="database URL or journal file (*.log) [default: OUT/study.log]")
    p.add_argument("--trials", type=int, default=10, help="this worker's trials")
    p.add_argument("--max-total-trials", type=int, help="the study's cap (complete, pruned and running trials)")
    p.add_argument("--steps", type=int, default=20_000, help="env steps per run")
    p.add_argument("--seeds-per-trial", type=int, default=1)
    p.add_argument("--sampler", choices=["tpe", "random"], default="tpe")
    p.add_argument("--seed", type=int, help="the sampler's seed")
    p.add_argument("--pruner", choices=["median", "halving", "none"], default="median")
    p.add_argument("--n-evaluations", type=int, default=10, help="evaluations per run (reported to the pruner)")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--out", default="tune", help="folder of the trials' run folders")
    p.add_argument("--threads", type=int, default=1, help="threads of each trial, shared by its seeds")
    return p


def _study_parser(what: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"python -m sacsim.tune {what}")
    p.add_argument("--study-name", required=True)
    p.add_argument("--storage", required=True)
    p.add_argument("--out", required=True, help="best: the config file to write; report: its folder")
    return p


def main(argv: Optional[Sequence[str]] = None) -> None:
    """The command line (``python -m sacsim.tune``, ``sacsim-tune``)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list[:1] == ["best"]:
        _best(_study_parser("best").parse_args(args_list[1:]))
    elif args_list[:1] == ["report"]:
        _report(_study_parser("report").parse_args(args_list[1:]))
    else:
        _optimize(_parser().parse_args(args_list), args_list)


if __name__ == "__main__":
    main()

"""`python -m sacsim.tune`: Optuna studies of sacsim runs. Against a real PostgreSQL server that
the tests start themselves (Debian's `postgresql`: initdb and pg_ctl as the `postgres` user in a
temporary folder, a Unix socket, no network): two workers share one study, a worker killed with
SIGKILL leaves a failed trial that the next worker retries, `best` reproduces its run byte for
byte. The embedded default (a journal file) needs nothing started; bad input is one clear error."""

import glob
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import optuna
import pytest

import sacsim
from conftest import cli
from sacsim import tune

try:
    import tomllib
except ImportError:  # Python 3.9 and 3.10
    import tomli as tomllib

SPACE = """
learning_rate = { type = "float", low = 1e-4, high = 1e-3, log = true }
batch_size = { type = "categorical", choices = [64, 128] }
hidden = { type = "categorical", choices = [[32, 32], [64, 64]] }
"""


def _pg_tool(name: str) -> str:
    found = shutil.which(name) or (sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}")) or [None])[-1]
    if found is None:
        pytest.fail(f"PostgreSQL's {name} is not installed: apt-get install postgresql (Debian's package)")
    return found


def _as_postgres(cmd: list) -> list:
    # initdb refuses to run as root: the server runs as Debian's `postgres` user.
    return ["runuser", "-u", "postgres", "--", *cmd] if os.geteuid() == 0 else cmd


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL server on a Unix socket in a temporary folder; yields its database URL."""
    import psycopg2

    base = tempfile.mkdtemp(prefix="sacsim-pg-", dir="/tmp")
    os.chmod(base, 0o755)
    if os.geteuid() == 0:
        shutil.chown(base, "postgres", "postgres")
    data = os.path.join(base, "data")
    run = lambda cmd: subprocess.run(_as_postgres(cmd), capture_output=True, text=True, check=True)  # noqa: E731
    run([_pg_tool("initdb"), "-D", data, "-U", "postgres", "--auth=trust", "--no-sync", "-E", "UTF8"])
    run([_pg_tool("pg_ctl"), "-D", data, "-l", os.path.join(base, "log"), "-w", "-o",
         f"-k {base} -c listen_addresses='' -c fsync=off", "start"])
    try:
        conn = psycopg2.connect(host=base, dbname="postgres", user="postgres")
        conn.autocommit = True
        conn.cursor().execute("CREATE DATABASE optuna")
        conn.close()
        yield f"postgresql+psycopg2://postgres@/optuna?host={base}"
    finally:
        subprocess.run(_as_postgres([_pg_tool("pg_ctl"), "-D", data, "-m", "immediate", "stop"]), capture_output=True)
        shutil.rmtree(base, ignore_errors=True)


@pytest.fixture
def space(tmp_path) -> pathlib.Path:
    p = tmp_path / "space.toml"
    p.write_text(SPACE)
    return p


def worker(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sacsim.tune", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def finish(p: subprocess.Popen) -> str:
    out, err = p.communicate(timeout=600)
    assert p.returncode == 0, f"worker failed:\n{out}\n{err}"
    return out


def common(space, storage, out, name, steps=1200, seeds=2):
    return ["--env", "pendulum", "--space", space, "--study-name", name, "--storage", storage,
            "--steps", steps, "--seeds-per-trial", seeds, "--n-evaluations", 3, "--eval-episodes", 2,
            "--out", out, "--threads", 1]


def test_two_workers_share_one_study_and_best_reproduces_its_run(postgres, space, tmp_path):
    out = tmp_path / "runs"
    # Each worker may take 4 of the study's 6: neither can run them all, so both take part whatever
    # the start-up order on a loaded machine (a worker that started late once found the study
    # already full), and together they ask for 8, so the study's cap has to stop them.
    args = common(space, postgres, out, "two") + ["--trials", 4, "--max-total-trials", 6, "--seed", 7]
    a, b = worker(*args), worker(*args)
    finish(a), finish(b)
    study = optuna.load_study(study_name="two", storage=postgres)
    trials = study.trials
    # The zoo's cap counts running trials: a worker that finishes while the other is mid-trial
    # stops; both can only overshoot by starting at the same instant.
    assert 6 <= len(trials) <= 7, [t.state for t in trials]
    assert {t.state for t in trials} <= {optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED}
    assert len({t.user_attrs["worker"] for t in trials}) == 2, "both workers ran trials"
    values = [tuple(sorted(t.params.items())) for t in trials]
    assert len(set(values)) == len(values), f"two trials ran the same values: {values}"
    assert study.user_attrs["base"]["steps"] == 1200 and "sacsim.tune" in study.user_attrs["command"]
    assert study.user_attrs["space"] == SPACE
    for t in trials:
        dirs = t.user_attrs["run_dirs"]
        assert [pathlib.Path(d).name for d in dirs] == ["seed-0", "seed-1"]
        for k, d in enumerate(dirs):
            assert pathlib.Path(d).parent.name == f"trial-{t.number}"
            sac = tomllib.loads((pathlib.Path(d) / "config.toml").read_text())["sac"]
            assert sac["seed"] == k and sac["total_steps"] == 1200
            assert sac["batch_size"] == t.params["batch_size"]
            assert sac["actor_lr"] == sac["critic_lr"] == sac["alpha_lr"] == t.params["learning_rate"]
            assert ",".join(map(str, sac["hidden"])) == t.params["hidden"]
        if t.state == optuna.trial.TrialState.COMPLETE:
            assert len(t.user_attrs["seed_returns"]) == 2
            assert t.value == sum(t.user_attrs["seed_returns"]) / 2
            assert [s for s, _ in t.user_attrs["eval_curve"]] == [400, 800, 1200]
            assert t.intermediate_values[3] == t.value

    best = study.best_trial
    cfg = tmp_path / "best.toml"
    subprocess.run([sys.executable, "-m", "sacsim.tune", "best", "--study-name", "two", "--storage", postgres,
                    "--out", cfg], check=True, capture_output=True)
    again = tmp_path / "again"
    cli("train", "--config", cfg, "--out", again, "--quiet", "--threads", 2)
    seed0 = pathlib.Path(best.user_attrs["run_dirs"][0])
    assert (again / "config.toml").read_text() == (seed0 / "config.toml").read_text() == cfg.read_text()
    final = "checkpoints/step-000001200/model.safetensors"
    assert (again / final).read_bytes() == (seed0 / final).read_bytes(), "best reproduces the run byte for byte"


def test_a_killed_worker_leaves_a_failed_trial_that_the_next_worker_retries(postgres, space, tmp_path):
    out = tmp_path / "runs"
    args = common(space, postgres, out, "kill", steps=20000) + ["--trials", 1, "--seed", 3]
    dead = worker(*args)
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            running = optuna.load_study(study_name="kill", storage=postgres).get_trials(
                states=(optuna.trial.TrialState.RUNNING,))
        except KeyError:
            running = []
        if running and (out / "trial-0/seed-1/config.toml").exists():
            break
        time.sleep(0.2)
    else:
        dead.kill()
        pytest.fail("the worker never started training")
    time.sleep(0.5)
    assert dead.poll() is None, "the worker is mid-trial"
    dead.send_signal(signal.SIGKILL)
    dead.communicate()
    # After the grace period, the next worker marks the trial failed and runs it again first.
    time.sleep(tune.GRACE_PERIOD + 2)
    finish(worker(*args))
    trials = optuna.load_study(study_name="kill", storage=postgres).trials
    assert [t.state for t in trials] == [optuna.trial.TrialState.FAIL, optuna.trial.TrialState.COMPLETE]
    assert trials[1].system_attrs["failed_trial"] == 0 and trials[1].params == trials[0].params
    assert pathlib.Path(trials[1].user_attrs["run_dirs"][0]).parent.name == "trial-1"
    # What the dead worker wrote is intact: its config, and no half-written checkpoint.
    for k in range(2):
        d = out / f"trial-0/seed-{k}"
        assert tomllib.loads((d / "config.toml").read_text())["sac"]["seed"] == k
        assert not list(d.glob("checkpoints/*.tmp*")) and not list(d.glob("checkpoints/.*"))


def test_the_embedded_default_needs_nothing_started_and_reports(space, tmp_path):
    out = tmp_path / "study"
    text = finish(worker(*[a for a in common(space, "-", out, "local") if a not in ("--storage", "-")],
                         "--trials", 3, "--seed", 1, "--pruner", "none"))
    assert "3 trials in the study" in text
    journal = out / "study.log"
    assert journal.is_file()
    study = optuna.load_study(study_name="local", storage=tune._storage(str(journal), str(out)))
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.COMPLETE] * 3
    report = tmp_path / "report"
    subprocess.run([sys.executable, "-m", "sacsim.tune", "report", "--study-name", "local", "--storage", journal,
                    "--out", report], check=True, capture_output=True)
    lines = (report / "report.csv").read_text().splitlines()
    assert lines[0].split(",")[1:6] == ["number", "value", "datetime_start", "datetime_complete", "duration"]
    assert lines[0].endswith(",state") and len(lines) == 4
    for png in ["optimization_history.png", "param_importances.png", "eval_curves.png"]:
        assert (report / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    seeds = (report / "seeds.csv").read_text().splitlines()
    assert seeds[0] == "number,state,seeds,mean,iqm,iqm_ci95_low,iqm_ci95_high" and len(seeds) == 4


def test_iqm_and_its_interval_follow_rliable():
    # The middle half of 8 runs: runs 3-6 of the sorted scores.
    assert tune.iqm([8, 1, 7, 2, 6, 3, 5, 4]) == 4.5
    # scipy.stats.trim_mean(x, 0.25) cuts int(0.25 * n) from each end: 2 of 9.
    assert tune.iqm([1, 2, 3, 4, 5, 6, 7, 8, 100]) == (3 + 4 + 5 + 6 + 7) / 5
    lo, hi = tune.iqm_interval([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    assert lo < 4.5 < hi and 1.0 <= lo and hi <= 8.0
    assert (lo, hi) == tune.iqm_interval([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]), "seeded"
    assert tune.iqm_interval([3.0, 3.0, 3.0]) == (3.0, 3.0)


@pytest.mark.parametrize(
    "text, message",
    [
        ('batch_sise = { type = "categorical", choices = [64] }', "'batch_sise': unknown key"),
        ('gamma = { type = "float", low = 0.99, high = 0.9 }', "'gamma': low 0.99 is not below high 0.9"),
        ('learning_rate = { type = "float", low = 0.0, high = 1e-3, log = true }', "'learning_rate': log = true needs low > 0"),
        ('batch_size = { type = "integer", low = 1, high = 2 }', "'batch_size': type is 'integer'"),
        ('batch_size = { type = "int", low = 1.5, high = 2 }', "'batch_size': low is 1.5: expected an integer"),
        ('batch_size = { type = "categorical", choices = [] }', "'batch_size': choices must be a non-empty list"),
        ('tau = { type = "float", low = 0.001, high = 0.1, steps = 0.01 }', "'tau': unknown field 'steps'"),
        ('seed = { type = "int", low = 0, high = 9 }', "'seed': set by sacsim.tune itself"),
        ('"env.gravity" = { type = "float", low = 1.0, high = 2.0 }', "'env.gravity': "),
        ('batch_size = { type = "categorical", choices = [0, 64] }', "'batch_size': "),
        ("batch_size = [", "not valid TOML"),
    ],
)
def test_bad_spaces_are_refused_naming_the_file_and_the_key(tmp_path, text, message):
    bad = tmp_path / "bad.toml"
    bad.write_text(text + "\n")
    p = worker("--env", "pendulum", "--space", bad, "--study-name", "x", "--out", tmp_path / "o", "--trials", 1)
    _, err = p.communicate()
    assert p.returncode != 0 and str(bad) in err and message in err, err
    assert "Traceback" not in err, err
    assert not (tmp_path / "o").exists(), "nothing is started on a bad space"


def test_an_unreachable_storage_and_an_unknown_env_are_one_clear_error(space, tmp_path):
    p = worker("--env", "pendulum", "--space", space, "--study-name", "x", "--out", tmp_path / "o", "--trials", 1,
               "--storage", "postgresql+psycopg2://postgres@/optuna?host=/nonexistent-socket-folder")
    _, err = p.communicate()
    assert p.returncode != 0 and "cannot open the database" in err and "/nonexistent-socket-folder" in err, err
    assert "Traceback" not in err, err
    p = worker("--env", "pendulm", "--space", space, "--study-name", "x", "--out", tmp_path / "o", "--trials", 1)
    _, err = p.communicate()
    assert p.returncode != 0 and "--env pendulm: unknown env" in err and "Traceback" not in err, err
    p = worker("--env", "pendulum", "--space", tmp_path / "none.toml", "--study-name", "x", "--out", tmp_path / "o")
    _, err = p.communicate()
    assert p.returncode != 0 and "none.toml: no such search space file" in err, err


def test_the_shipped_space_resolves_for_every_registered_env(repo):
    for env_id in sacsim.env_ids():
        space = tune.load_space(repo / "assets/tune/sac.toml", env_id)
        names = {p.name for p in space.params}
        assert {"gamma", "learning_rate", "batch_size", "tau", "num_envs", "hidden", "updates_per_step"} == names


def test_a_diverged_run_prunes_its_trial_with_the_message(tmp_path):
    space = tmp_path / "diverge.toml"
    # Learning rates no network survives: the first updates make a weight infinite.
    space.write_text(
        'learning_rate = { type = "float", low = 1e6, high = 1e7, log = true }\n'
        'learning_starts = { type = "int", low = 100, high = 101 }\n'
    )
    out = tmp_path / "o"
    text = finish(worker("--env", "pendulum", "--space", space, "--study-name", "d", "--trials", 2, "--steps", 1500,
                         "--seeds-per-trial", 2, "--n-evaluations", 3, "--eval-episodes", 1, "--out", out))
    assert "no trial completed yet" in text, "the worker carries on and ends normally"
    study = optuna.load_study(study_name="d", storage=tune._storage(str(out / "study.log"), str(out)))
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.PRUNED] * 2
    for t in study.trials:
        assert "training diverged at update" in t.user_attrs["diverged"] and "not finite" in t.user_attrs["diverged"]

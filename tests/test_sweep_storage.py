"""Sweep storages (SQLite, journal file, a real PostgreSQL server) and workers, one killed.

The trials here are ``synthetic`` (no model: a pause and a made-up value), so what is
under test is the launcher: K worker processes on one study, heartbeats, retries.
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from had_lightning.sweeps.launch import launch, open_storage, quiet_optuna
from had_lightning.sweeps.spec import load_spec

REPO = Path(__file__).resolve().parents[1]


def synthetic_sweep(folder: Path, name: str = "synthetic", seconds: float = 0.1, phases=("had", "pmr_only", "amr_only"),
                    seeds=(1, 2)) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(
        f"name: {name}\nkind: synthetic\ntable: table3\nseconds: {seconds}\nseeds: {list(seeds)}\n"
        f"space:\n  sampler.phases: {list(phases)}\n"
    )
    return path


def assert_complete(study: optuna.Study, grid_size: int) -> None:
    complete = [t for t in study.trials if t.state is TrialState.COMPLETE]
    points = {(t.params["sampler.phases"], t.params["seed"]) for t in complete}
    assert len(points) == grid_size, [(t.number, t.state.name, t.params) for t in study.trials]
    for t in complete:
        (record,) = t.user_attrs["records"]
        assert record["seed"] == t.params["seed"] and Path(record["folder"], "trial.json").exists()


def test_sqlite_file_in_process(tmp_path):
    spec = load_spec(synthetic_sweep(tmp_path))
    quiet_optuna()
    study, state = launch(spec, f"sqlite:///{tmp_path / 's.db'}", root=tmp_path / "runs")
    assert state.left == 0 and (tmp_path / "s.db").exists()
    assert_complete(study, 6)
    # Running the finished sweep again adds no trial.
    again, _ = launch(spec, f"sqlite:///{tmp_path / 's.db'}", root=tmp_path / "runs")
    assert len(again.trials) == 6


def test_journal_file(tmp_path):
    spec = load_spec(synthetic_sweep(tmp_path))
    url = f"journal:{tmp_path / 'journal.log'}"
    quiet_optuna()
    study, state = launch(spec, url, root=tmp_path / "runs")
    assert state.left == 0 and (tmp_path / "journal.log").stat().st_size > 0
    assert_complete(optuna.load_study(study_name=spec.name, storage=open_storage(url)), 6)


def _postgres_bin() -> Path | None:
    found = shutil.which("initdb")
    if found:
        return Path(found).resolve().parent
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return Path(candidates[-1]).parent if candidates else None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def postgres_url():
    """A PostgreSQL server of our own on 127.0.0.1 (a free port, a temp data folder), stopped after."""
    bindir = _postgres_bin()
    if bindir is None:
        if os.environ.get("CI"):
            pytest.fail("CI needs the PostgreSQL server binaries (.ci/run installs the postgresql package)")
        pytest.skip("PostgreSQL is not installed (apt-get install postgresql)")
    data = Path(tempfile.mkdtemp(prefix="had_pg_"))  # under /tmp, which the postgres user can reach
    as_user: list[str] = []
    if os.geteuid() == 0:  # initdb refuses root: run the server as the postgres user
        shutil.chown(data, "postgres", "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    port = _free_port()
    run = lambda *cmd: subprocess.run([*as_user, *cmd], check=True, capture_output=True, text=True)  # noqa: E731
    try:
        run(str(bindir / "initdb"), "-D", str(data / "db"), "-U", "postgres", "-A", "trust")
        run(str(bindir / "pg_ctl"), "-D", str(data / "db"), "-l", str(data / "server.log"), "-w", "-t", "60",
            "-o", f"-p {port} -k {data} -c listen_addresses=127.0.0.1", "start")
    except subprocess.CalledProcessError as err:
        shutil.rmtree(data, ignore_errors=True)
        raise RuntimeError(f"PostgreSQL did not start: {err.stderr or err.stdout}") from None
    try:
        yield f"postgresql+psycopg2://postgres@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run([*as_user, str(bindir / "pg_ctl"), "-D", str(data / "db"), "-m", "fast", "-w", "stop"],
                       capture_output=True)
        shutil.rmtree(data, ignore_errors=True)


def test_postgresql_server_with_two_workers(postgres_url, tmp_path):
    spec = load_spec(synthetic_sweep(tmp_path, seconds=0.3))
    quiet_optuna()
    study, state = launch(spec, postgres_url, workers=2, root=tmp_path / "runs")
    assert state.left == 0
    workers = {t.user_attrs["worker"]["pid"] for t in study.trials}
    assert len(workers) == 2 and os.getpid() not in workers  # --workers 2: two processes took trials
    assert_complete(optuna.load_study(study_name=spec.name, storage=postgres_url), 6)
    # The table builder reads the same study back through the URL.
    from had_lightning.sweeps.tables import build

    table = build("table3", postgres_url)
    assert table.row("had").n == 2 and table.row("pmr_only").ours["mpjpe"] is not None


def _sweep_process(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "had_lightning", "sweep", *args], cwd=REPO,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _wait_for_running(url: str, name: str, timeout: float = 60) -> optuna.trial.FrozenTrial:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            study = optuna.load_study(study_name=name, storage=url)
            for t in study.get_trials(states=(TrialState.RUNNING,)):
                if "worker" in t.user_attrs:
                    return t
        except KeyError:  # the study is not created yet
            pass
        time.sleep(0.1)
    raise AssertionError("no trial started")


def _assert_killed_trial_retried(url: str, name: str, killed: int, grid_size: int) -> None:
    study = optuna.load_study(study_name=name, storage=url)
    by_number = {t.number: t for t in study.trials}
    assert by_number[killed].state is TrialState.FAIL
    retries = [t for t in study.trials if t.system_attrs.get("failed_trial") == killed]
    assert retries and retries[-1].state is TrialState.COMPLETE
    assert retries[-1].params == by_number[killed].params
    assert_complete(study, grid_size)


def test_killed_worker_trial_fails_and_is_retried(tmp_path):
    """kill -9 one of two workers mid-trial: the other one fails its trial (stale
    heartbeat), runs the retry, and the study completes."""
    spec_file = synthetic_sweep(tmp_path, name="killed", seconds=1.5, phases=("had", "amr_only"))
    url = f"sqlite:///{tmp_path / 'k.db'}"
    proc = _sweep_process([str(spec_file), "--storage", url, "--workers", "2", "--heartbeat", "1",
                           "--root", str(tmp_path / "runs")])
    try:
        victim = _wait_for_running(url, "killed")
        os.kill(victim.user_attrs["worker"]["pid"], signal.SIGKILL)
        out, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out[-3000:]
    _assert_killed_trial_retried(url, "killed", victim.number, 4)


def test_sweep_relaunched_after_its_only_worker_died(tmp_path):
    """The whole launcher killed mid-trial; the same command run again retries that trial."""
    spec_file = synthetic_sweep(tmp_path, name="relaunch", seconds=1.5, phases=("had", "amr_only"), seeds=(1,))
    url = f"sqlite:///{tmp_path / 'r.db'}"
    args = [str(spec_file), "--storage", url, "--heartbeat", "1", "--root", str(tmp_path / "runs")]
    first = _sweep_process(args)
    victim = _wait_for_running(url, "relaunch")
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    second = _sweep_process(args)
    out, _ = second.communicate(timeout=90)
    assert second.returncode == 0, out[-3000:]
    _assert_killed_trial_retried(url, "relaunch", victim.number, 2)


def test_journal_fail_running_retries_a_dead_workers_trial(tmp_path):
    """Journal files keep no heartbeat: a trial left RUNNING by a dead worker waits for
    ``--fail-running``, which fails it and runs it again."""
    spec = load_spec(synthetic_sweep(tmp_path, phases=("had",), seeds=(1,)))
    url = f"journal:{tmp_path / 'j.log'}"
    quiet_optuna()
    from had_lightning.sweeps.launch import open_study

    study = open_study(spec, open_storage(url))
    dead = study.ask()  # as a worker that died right after starting its trial
    dead.suggest_categorical("sampler.phases", ["had"])
    dead.suggest_categorical("seed", [1])
    _, state = launch(spec, url, root=tmp_path / "runs")
    assert state.left == 1 and state.running == 1  # nobody can tell it is dead: the launcher says so
    study, state = launch(spec, url, root=tmp_path / "runs", fail_running_first=True)
    assert state.left == 0
    assert study.trials[0].state is TrialState.FAIL and study.trials[-1].state is TrialState.COMPLETE
    assert study.trials[-1].system_attrs["failed_trial"] == 0


def test_only_narrows_a_grid_sweep_for_its_workers_too(tmp_path):
    from had_lightning.sweeps.spec import SpecError

    spec = load_spec(synthetic_sweep(tmp_path, seeds=(1, 2, 3)))
    part = spec.narrowed(["sampler.phases=had,amr_only", "seed=2"])
    assert part.grid() == {"sampler.phases": ["had", "amr_only"], "seed": [2]} and part.grid_size() == 2
    assert part.name == "synthetic.only-sampler.phases=had+amr_only-seed=2" and spec.grid_size() == 9
    for bad in (["fold=dance"], ["seed=7"], ["sampler.phases"]):
        with pytest.raises(SpecError, match="--only"):
            spec.narrowed(bad)
    # two worker processes re-read the file: each must narrow it the same way
    quiet_optuna()
    study, state = launch(part, f"sqlite:///{tmp_path / 's.db'}", workers=2, root=tmp_path / "runs")
    assert state.left == 0 and study.study_name == part.name
    done = {(t.params["sampler.phases"], t.params["seed"]) for t in study.trials if t.state is TrialState.COMPLETE}
    assert done == {("had", 2), ("amr_only", 2)}

"""Sweep storages (SQLite, journal file, a real PostgreSQL server) and workers, one killed.

The trials here are ``synthetic`` (no model: a pause and a made-up value), so what is
under test is the launcher: K worker processes on one study, heartbeats, retries.
"""

from __future__ import annotations

import glob
import re
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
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


def test_retry_failed_runs_a_trial_that_raised_again(tmp_path):
    """A trial whose run raised is FAIL and finished for the grid (a re-run adds nothing);
    ``--retry-failed`` queues it again, once, and the re-run completes it."""
    spec = load_spec(synthetic_sweep(tmp_path, phases=("had",), seeds=(1, 2)))
    url = f"sqlite:///{tmp_path / 's.db'}"
    quiet_optuna()
    from had_lightning.sweeps.launch import open_study

    study = open_study(spec, open_storage(url))
    raised = study.ask()  # as a trial whose objective raised (optimize(catch=...) tells FAIL)
    raised.suggest_categorical("sampler.phases", ["had"])
    raised.suggest_categorical("seed", [1, 2])  # the spec's choices, as the objective asks for them
    study.tell(raised, state=TrialState.FAIL)
    study, state = launch(spec, url, root=tmp_path / "runs")
    assert state.left == 0 and len(study.trials) == 2  # the other seed ran; the failed one did not
    study, state = launch(spec, url, root=tmp_path / "runs", retry_failed_first=True)
    assert state.left == 0 and len(study.trials) == 3
    retry = study.trials[-1]
    assert retry.state is TrialState.COMPLETE and retry.system_attrs["failed_trial"] == raised.number
    assert retry.params == study.trials[raised.number].params  # the grid point that raised, not another
    assert_complete(study, 2)  # both seeds now, each once
    again, _ = launch(spec, url, root=tmp_path / "runs", retry_failed_first=True)
    assert len(again.trials) == 3  # nothing left to retry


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


# ---- faults: one line, exit 2, nothing written --------------------------------------------
def _closed_port_url() -> str:
    return f"postgresql+psycopg2://postgres@127.0.0.1:{_free_port()}/postgres"  # nothing listens there


FAULTS = {
    # case: (sweep file text or None for a good one, storage URL or None, what the line says)
    "malformed_yaml": ("name: s\nkind: [synthetic\n", None, r"not valid YAML at line 3"),
    "not_a_mapping": ("- name: s\n- kind: synthetic\n", None, r"a sweep file is a mapping"),
    "seeds_not_a_list": ("name: s\nkind: synthetic\nseeds: abc\n", None, r"seeds: want a list"),
    "seed_not_a_number": ("name: s\nkind: synthetic\nseeds: [1, x]\n", None, r"seeds: 'x' is not an integer"),
    "binary_file": (b"\xff\xfe\x00name", None, r"cannot read it as text"),
    "postgres_closed_port": (None, "closed", r"storage postgresql\+psycopg2://postgres@127\.0\.0\.1:\d+/postgres: "
                                             r"cannot open it: .*(refused|failed)"),
    "unknown_scheme": (None, "foo://host/db", r"storage foo://host/db: unknown scheme 'foo'"),
    "password_hidden": (None, "mysql+nodriver://u:secret@127.0.0.1/db", r"u:\*\*\*@"),
}


@pytest.mark.parametrize("case", sorted(FAULTS))
def test_sweep_faults_end_in_one_line(case, tmp_path, capsys):
    from had_lightning.cli import main as cli_main

    text, url, said = FAULTS[case]
    spec_file = synthetic_sweep(tmp_path, phases=("had",), seeds=(1,))
    if text is not None:
        spec_file = tmp_path / "bad.yaml"
        spec_file.write_bytes(text if isinstance(text, bytes) else text.encode())
    args = [str(spec_file), "--root", str(tmp_path / "runs")]
    args += ["--storage", _closed_port_url() if url == "closed" else (url or f"sqlite:///{tmp_path / 's.db'}")]
    assert cli_main(["sweep", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
    assert re.search(said, err), err
    assert "secret" not in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists() and not (tmp_path / "s.db").exists()  # nothing half-made


def test_bare_postgresql_url_names_the_missing_driver(capsys, tmp_path):
    """SQLAlchemy 2.1 reads ``postgresql://`` as psycopg 3, which is not a dependency: one line
    saying so and naming the form that works (the one the README documents)."""
    pytest.importorskip("sqlalchemy")
    try:
        import psycopg  # noqa: F401
        pytest.skip("psycopg 3 is installed here: the bare form works")
    except ImportError:
        pass
    from had_lightning.sweeps.launch import StorageError

    with pytest.raises(StorageError, match=r"driver 'psycopg' is not installed.*postgresql\+psycopg2://"):
        open_storage(f"postgresql://postgres@127.0.0.1:{_free_port()}/postgres")


def test_sqlite_storage_in_a_read_only_folder(tmp_path):
    """Root writes into any folder whatever its mode: as root the folder is a read-only tmpfs
    mounted over it in a mount namespace of the sweep's own (``unshare -m``); else chmod 555."""
    spec_file = synthetic_sweep(tmp_path, phases=("had",), seeds=(1,))
    locked = tmp_path / "locked"
    locked.mkdir()
    url = f"sqlite:///{locked / 's.db'}"
    cmd = [sys.executable, "-m", "had_lightning", "sweep", str(spec_file), "--storage", url, "--root",
           str(tmp_path / "runs")]
    if os.geteuid() == 0:
        probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
        if probe.returncode != 0:
            pytest.skip(f"root without mount namespaces ({probe.stderr.decode().strip()}): no read-only folder")
        cmd = ["unshare", "-m", "sh", "-c", f'mount -t tmpfs -o ro tmpfs "{locked}" && exec "$@"', "sh", *cmd]
    else:
        locked.chmod(0o555)
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    locked.chmod(0o755)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.splitlines() == [f"error: storage {url}: {locked} is not writable"]
    assert not list(locked.iterdir()) and not (tmp_path / "runs").exists()


# ---- what a sweep shows: progress, dashboard columns, Optuna's figures ---------------------
def test_sweep_shows_progress_metric_columns_and_figures(tmp_path, capsys):
    """A TPE sweep through the command: a progress line per trial (done/needed, best so far),
    each metric a user attribute, and Optuna's three figures as PNGs beside the trials."""
    from PIL import Image

    from had_lightning.cli import main as cli_main
    from had_lightning.sweeps.paper import METRICS

    spec_file = tmp_path / "search.yaml"
    spec_file.write_text("name: search\nkind: synthetic\nsampler: tpe\nn_trials: 4\nseeds: [1]\nsplits: [val, test]\n"
                         "pruner: median\nspace:\n  sampler.eta: {low: 0.0, high: 1.0}\n"
                         "  sampler.steps: {low: 2, high: 20, int: true}\n")
    url = f"sqlite:///{tmp_path / 's.db'}"
    assert cli_main(["sweep", str(spec_file), "--storage", url, "--root", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    study = optuna.load_study(study_name="search", storage=url)
    lines = [line for line in out.splitlines() if line.startswith("[search] ")]
    assert [line.split(" trials done")[0] for line in lines] == [f"[search] {i}/4" for i in range(1, 5)]
    best_after = [min(t.value for t in study.trials[: i + 1]) for i in range(4)]
    for line, best in zip(lines, best_after):  # the best so far, as it was after each trial
        assert f"best mpjpe {best:.4g} (trial #" in line
    for t in study.trials:
        (record,) = t.user_attrs["records"]
        for split in ("val", "test"):
            for metric in METRICS:
                assert t.user_attrs[f"{split}/{metric}"] == record["metrics"][split][record["method"]][metric]
        assert t.user_attrs["val/mpjpe"] == t.value
    plots = tmp_path / "runs" / "plots"
    names = sorted(p.name for p in plots.iterdir())
    assert names == ["intermediate_values.png", "optimization_history.png", "parallel_coordinate.png",
                     "param_importances.png"]
    for name in names:
        with Image.open(plots / name) as image:
            assert image.size[0] > 400 and len(np.unique(np.asarray(image.convert("L")))) > 10  # a drawn figure
    assert f"figures: {plots / 'intermediate_values.png'}" in out or "figures: " in out

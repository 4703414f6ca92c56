"""Sweep workers started at the same moment on a fresh storage (issue 24, "workers that start together").

Four ``sweep`` commands, each a launcher of its own (as on four machines), wait at a barrier
after their imports and then open the same new SQLite file or PostgreSQL database at once:
every one must run (no ``UNIQUE constraint failed: alembic_version``, no ``duplicate key …
pg_type_typname_nsp_index``) and every grid point must be done exactly once.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import optuna
from optuna.trial import TrialState

from test_sweep_storage import postgres_url, synthetic_sweep  # noqa: F401 - the server fixture

REPO = Path(__file__).resolve().parents[1]
WORKERS = 4

# Imports first (seconds on a busy machine), then a barrier, so the four reach the storage together.
TOGETHER = """
import os, sys, time
from pathlib import Path
import had_lightning.sweeps.launch, had_lightning.sweeps.commands, sqlalchemy
from had_lightning.cli import main
barrier = Path(os.environ["HAD_TEST_BARRIER"])
(barrier / f"ready-{os.getpid()}").touch()
while not (barrier / "go").exists():
    time.sleep(0.002)
sys.exit(main(["sweep", *sys.argv[1:]]))
"""


def _start_together(spec: Path, url: str, root: Path, barrier: Path) -> list[str]:
    barrier.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1", OMP_NUM_THREADS="1", HAD_TEST_BARRIER=str(barrier))
    procs = [subprocess.Popen([sys.executable, "-c", TOGETHER, str(spec), "--storage", url, "--root", str(root),
                               "--heartbeat", "2"], cwd=REPO, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True) for _ in range(WORKERS)]
    try:
        deadline = time.time() + 120
        while len(list(barrier.glob("ready-*"))) < WORKERS:
            assert time.time() < deadline and all(p.poll() is None for p in procs), \
                [p.communicate()[0][-2000:] for p in procs if p.poll() is not None]
            time.sleep(0.05)
        (barrier / "go").touch()
        outs = [p.communicate(timeout=240)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    for p, out in zip(procs, outs):
        assert p.returncode == 0, out[-3000:]
    return outs


def _assert_each_point_once(url: str, name: str, grid: set) -> None:
    study = optuna.load_study(study_name=name, storage=url)
    complete = [t for t in study.trials if t.state is TrialState.COMPLETE]
    points = [(t.params["sampler.phases"], t.params["seed"]) for t in complete]
    assert sorted(points) == sorted(grid), [(t.number, t.state.name, t.params) for t in study.trials]
    assert not [t for t in study.trials if t.state is TrialState.FAIL]
    # the pruned ones, if any, are the duplicates given way, never a point's only trial
    assert all("duplicate_of" in t.user_attrs for t in study.trials if t.state is TrialState.PRUNED)


GRID = {(p, s) for p in ("had", "pmr_only", "amr_only") for s in (1, 2)}  # 6 points: not a multiple of 4


def test_four_workers_started_together_on_a_new_sqlite_file(tmp_path):
    spec = synthetic_sweep(tmp_path, name="together", seconds=0.3)
    url = f"sqlite:///{tmp_path / 'new.db'}"
    _start_together(spec, url, tmp_path / "runs", tmp_path / "barrier")
    _assert_each_point_once(url, "together", GRID)


def test_four_workers_started_together_on_a_new_postgresql_database(postgres_url, tmp_path):  # noqa: F811
    import sqlalchemy

    # A database of its own: the module's server is shared with test_sweep_storage's studies.
    engine = sqlalchemy.create_engine(postgres_url, isolation_level="AUTOCOMMIT")
    with engine.connect() as connection:
        connection.execute(sqlalchemy.text("CREATE DATABASE together"))
    engine.dispose()
    url = postgres_url.rsplit("/", 1)[0] + "/together"
    spec = synthetic_sweep(tmp_path, name="together", seconds=0.3)
    _start_together(spec, url, tmp_path / "runs", tmp_path / "barrier")
    _assert_each_point_once(url, "together", GRID)

"""Storages, the study, and the worker loop: ``sweep`` runs on one process or K.

Storage URLs:

- none: ``sqlite:///runs/sweeps/STUDY.db`` (one file per study, beside its run folders
  ``runs/sweeps/STUDY/``; STUDY is the sweep's name unless ``--study-name`` says otherwise);
- ``sqlite:///PATH`` or a ``PATH.db``; ``postgresql+psycopg2://user@host:port/db`` for
  workers on several machines (any SQLAlchemy URL whose driver is installed works; a bare
  ``postgresql://`` means psycopg 3 to SQLAlchemy 2.1, which is not a dependency): RDB
  storages, with Optuna's heartbeat;
- ``journal:PATH`` (or a ``PATH.log``): Optuna's journal file, for file systems where
  SQLite's locking is not to be trusted (NFS). Optuna 5.1 keeps no heartbeat there, so a
  killed worker's trial stays RUNNING: re-run ``sweep`` with ``--fail-running`` once no
  worker is alive to fail and retry it.

A storage that cannot be opened (no server at the address, an unknown scheme, a driver
that is not installed, a folder that cannot be written) is a :class:`StorageError`: one
line naming the URL (password hidden) and the fault.

Workers: every worker runs :func:`work` on the same study: fail any trial whose heartbeat
went stale (its worker died; RetryHeartbeatStaleTrialCallback queues it again with the
same params), then run one trial, until every trial the study needs has finished. A
worker with nothing left to start but trials still running elsewhere waits, so that if
one of those workers dies, someone is there to retry its trial. Only Optuna's public API
is used (``fail_stale_trials``, ``study.tell``, the retry callback).

Workers started together (several ``sweep`` commands at once, on one machine or many) on a
fresh storage: one creates the schema and the study, the others retry until they find them
(:func:`retry_race`), and a grid point two of them picked at the same moment is run by the
first trial only (``objective.grid_twin``: the later one is pruned as its duplicate).
"""

from __future__ import annotations

import logging
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import optuna
from optuna.storages import RDBStorage, RetryHeartbeatStaleTrialCallback
from optuna.trial import TrialState

from .kept import SWEEP_RUNS
from .objective import Objective, checkpoint_stamp, resolve
from .report import Progress, progress, progress_line
from .spec import Direction, PrunerKind, SamplerKind, SweepKind, SweepSpec

#: Seconds between heartbeats of a running trial; a trial is stale after 2 of them.
#: Long enough that a busy 2-core machine never misses one, short next to a training trial.
DEFAULT_HEARTBEAT = 30
MAX_RETRY = 3  # a trial whose worker keeps dying is not retried for ever


def default_storage(study_name: str) -> str:
    return f"sqlite:///{SWEEP_RUNS / (study_name + '.db')}"


class StorageError(ValueError):
    """A storage URL that cannot be opened; ``str()`` is one line."""


#: What ``--storage`` takes, for the error lines.
STORAGE_FORMS = "sqlite:///F.db, F.db, journal:F.log or postgresql+psycopg2://USER@HOST:PORT/DB"


def open_storage(url: str, heartbeat: int = DEFAULT_HEARTBEAT) -> optuna.storages.BaseStorage:
    """A storage URL (see the module docstring) -> an Optuna storage, or StorageError."""
    if url.startswith("journal:") or url.endswith((".log", ".journal")):
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        path = Path(url.removeprefix("journal:"))
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            return JournalStorage(JournalFileBackend(str(path)))
        except OSError as err:
            raise StorageError(f"storage {url}: cannot write {path}: {err.strerror or err}") from None
    if "://" not in url:
        url = f"sqlite:///{Path(url).resolve()}"
    engine_kwargs = {}
    if url.startswith("sqlite:///"):
        path = Path(url.removeprefix("sqlite:///"))
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StorageError(f"storage {url}: cannot make the folder {path.parent}: {err.strerror or err}") from None
        if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
            raise StorageError(f"storage {url}: {path if path.exists() else path.parent} is not writable")
        engine_kwargs = {"connect_args": {"timeout": 60}}  # several workers write one file
    try:
        return retry_race(lambda: RDBStorage(
            url, engine_kwargs=engine_kwargs, heartbeat_interval=heartbeat, grace_period=2 * heartbeat,
            heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)))
    except Exception as err:  # SQLAlchemy's and the drivers' errors: many kinds, all multi-line
        raise StorageError(_storage_fault(url, err)) from None


#: What a database says when another worker creates the same schema, table row or study at
#: the same moment (SQLite: "UNIQUE constraint failed: alembic_version.version_num", "table
#: studies already exists"; PostgreSQL: "duplicate key value violates unique constraint
#: pg_type_typname_nsp_index"): the work is done, by the other worker; doing it again finds it.
RACE_SIGNS = ("already exists", "unique constraint", "duplicate key", "database is locked", "deadlock detected")


def _racing(err: BaseException) -> bool:
    seen, texts = set(), []
    while err is not None and id(err) not in seen:  # Optuna wraps the driver's error (StorageInternalError)
        seen.add(id(err))
        texts.append(f"{type(err).__name__}: {err}")
        err = err.__cause__ or err.__context__
    return any(sign in " ".join(texts).lower() for sign in RACE_SIGNS)


def retry_race(make, tries: int = 10):
    """``make()``, tried again (after a short random pause) while it fails because another
    worker is creating the same storage schema or study at that moment; any other error, or
    the last try's, is raised."""
    for attempt in range(tries):
        try:
            return make()
        except Exception as err:  # noqa: BLE001 - _racing tells which ones are the race
            if attempt == tries - 1 or not _racing(err):
                raise
            time.sleep(random.uniform(0.05, 0.25) * (attempt + 1))


def _storage_fault(url: str, err: Exception) -> str:
    """One line for an RDB storage that did not open: which URL (password hidden), what went wrong."""
    import sqlalchemy.exc
    from sqlalchemy.engine import make_url

    try:
        parsed = make_url(url)
        shown = parsed.render_as_string(hide_password=True)
    except sqlalchemy.exc.ArgumentError:
        return f"storage {url!r} is not a storage URL (one of {STORAGE_FORMS})"
    if isinstance(err, sqlalchemy.exc.NoSuchModuleError):
        return f"storage {shown}: unknown scheme {parsed.drivername!r} (one of {STORAGE_FORMS})"
    if isinstance(err, ImportError):  # Optuna re-raises the driver's ModuleNotFoundError as one
        missing = getattr(err.__cause__, "name", None) or getattr(err, "name", None) or "its DB-API module"
        hint = " (or write postgresql+psycopg2://, whose driver the [test] extra installs)" \
            if parsed.get_backend_name() == "postgresql" else ""
        return f"storage {shown}: its driver {missing!r} is not installed: pip install it{hint}"
    # OperationalError and the like: the driver's own message, first line (e.g. "connection refused")
    cause = getattr(err, "orig", None) or err
    first = next((line.strip() for line in str(cause).splitlines() if line.strip()), type(cause).__name__)
    return f"storage {shown}: cannot open it: {first}"


def has_heartbeat(storage: optuna.storages.BaseStorage) -> bool:
    """An RDB storage opened with a heartbeat (journal files keep none)."""
    return isinstance(storage, RDBStorage) and storage.get_heartbeat_interval() is not None


def make_sampler(spec: SweepSpec) -> optuna.samplers.BaseSampler:
    if spec.sampler is SamplerKind.grid:
        return optuna.samplers.GridSampler(spec.grid(), seed=0)
    return optuna.samplers.TPESampler(seed=0, n_startup_trials=max(2, min(10, spec.total_trials() // 3)))


def make_pruner(spec: SweepSpec) -> optuna.pruners.BasePruner:
    if spec.pruner.kind is PrunerKind.median:
        return optuna.pruners.MedianPruner(n_startup_trials=spec.pruner.n_startup_trials,
                                           n_warmup_steps=spec.pruner.n_warmup_steps)
    return optuna.pruners.NopPruner()


def open_study(spec: SweepSpec, storage, study_name: str | None = None, extra: list[str] = (),
               create: bool = True) -> optuna.Study:
    name = study_name or spec.name
    if create:  # workers started together on a fresh storage: one creates it, the others find it
        return retry_race(lambda: _create_study(spec, storage, name, extra))
    return optuna.load_study(study_name=name, storage=storage, sampler=make_sampler(spec), pruner=make_pruner(spec))


def _create_study(spec: SweepSpec, storage, name: str, extra: list[str]) -> optuna.Study:
    study = optuna.create_study(storage=storage, study_name=name, direction=spec.direction.value,
                                sampler=make_sampler(spec), pruner=make_pruner(spec), load_if_exists=True)
    if "sweep" not in study.user_attrs:
        study.set_user_attr("sweep", spec.to_dict())
        study.set_user_attr("extra_overrides", list(extra))
    if spec.kind is SweepKind.evaluate:  # a study scores one trained checkpoint
        stamp, previous = checkpoint_stamp(resolve(spec.checkpoint)), study.user_attrs.get("checkpoint")
        if previous is None:
            study.set_user_attr("checkpoint", stamp)
        elif previous != stamp:
            raise ValueError(f"{spec.checkpoint} changed since study {name} scored it: start a new study "
                             "(--study-name) or delete the old one")
    if study.direction.name.lower() != Direction(spec.direction).value:
        raise ValueError(f"study {name} exists with direction {study.direction.name.lower()}")
    return study


def work(spec: SweepSpec, study: optuna.Study, root: Path, extra: list[str] = (), n_trials: int | None = None,
         poll: float = 1.0, heartbeat: bool = True, keep_root: Path | None = None) -> Progress:
    """The worker loop: run the study's trials until it needs none (see the module docstring).
    ``heartbeat``: the storage keeps one (:func:`has_heartbeat`), so a dead worker's trial
    can be told from a live one's. After each trial it prints the study's progress line.
    ``keep_root``: each finished trial's light files are copied there (``sweep --keep``)."""
    objective = Objective(spec, root, extra, keep_root)
    while True:
        if heartbeat:
            optuna.storages.fail_stale_trials(study)
        state = progress(study, spec, n_trials)
        if state.left == 0:
            return state
        if state.startable > 0:
            # catch: a trial that raises is marked FAIL and the sweep goes on; the launcher reports it.
            study.optimize(objective, n_trials=1, catch=(Exception,), gc_after_trial=True)
            print(progress_line(study, spec, progress(study, spec, n_trials)), flush=True)
        elif heartbeat:
            time.sleep(poll)  # the last trials run elsewhere: wait in case their worker dies
        else:
            return state  # journal: nobody can tell a dead worker's RUNNING trial from a live one


def _without_grid(study: optuna.Study, storage: optuna.storages.BaseStorage) -> optuna.Study:
    """The same study loaded without the grid sampler, to tell and queue trials through:
    GridSampler.after_trial calls study.stop() once every grid point has been tried, which is
    an error outside optimize()."""
    return optuna.load_study(study_name=study.study_name, storage=storage, sampler=optuna.samplers.RandomSampler())


def fail_running(study: optuna.Study, storage: optuna.storages.BaseStorage) -> list[int]:
    """Fail every RUNNING trial and queue its retry (``--fail-running``: for a journal storage
    after its workers died; never while a worker is alive)."""
    retry = RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
    study = _without_grid(study, storage)
    failed = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        try:
            frozen = study.tell(t.number, state=TrialState.FAIL)
        except ValueError:  # finished meanwhile: its worker was alive after all
            continue
        failed.append(t.number)
        retry(study, frozen)
    return failed


def retry_failed(study: optuna.Study, storage: optuna.storages.BaseStorage) -> list[int]:
    """Queue again every FAIL trial that no trial retries yet (``--retry-failed``): a trial whose
    objective raised (a fault since fixed) is finished for the grid until it is asked for."""
    retry = RetryHeartbeatStaleTrialCallback(max_retry=None)  # asked for by name: no retry limit
    study = _without_grid(study, storage)
    trials = study.get_trials(deepcopy=False)
    retried = {n for t in trials for n in t.system_attrs.get("retry_history", [])}
    queued = []
    for t in trials:
        if t.state is TrialState.FAIL and t.number not in retried:
            retry(study, t)
            queued.append(t.number)
    return queued


def launch(spec: SweepSpec, storage_url: str | None = None, workers: int = 1, n_trials: int | None = None,
           extra: list[str] = (), study_name: str | None = None, heartbeat: int = DEFAULT_HEARTBEAT,
           root: str | Path | None = None, fail_running_first: bool = False,
           retry_failed_first: bool = False, keep_root: str | Path | None = None) -> tuple[optuna.Study, Progress]:
    """Create (or load) the study and run it on ``workers`` processes; returns it and its
    progress. ``keep_root``: where each finished trial's light files go (kept.py)."""
    url = storage_url or default_storage(study_name or spec.name)
    storage = open_storage(url, heartbeat)
    study = open_study(spec, storage, study_name, extra)
    root = Path(root) if root else SWEEP_RUNS / (study_name or spec.name)
    if fail_running_first:
        failed = fail_running(study, storage)
        if failed:
            print(f"failed and queued again: trials {failed}")
    if retry_failed_first and (queued := retry_failed(study, storage)):
        print(f"failed trials queued again: {queued}")
    heartbeat_on = has_heartbeat(storage)
    if workers <= 1:
        return study, work(spec, study, root, extra, n_trials, heartbeat=heartbeat_on, keep_root=keep_root)
    # K workers share this machine's cores: without a limit each would start one thread per
    # core and they would spin against each other (torch/OpenMP), many times slower.
    threads = str(max(1, (os.cpu_count() or 1) // workers))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("OMP_NUM_THREADS", threads)
    # Same working folder as this process: relative paths in overrides mean the same there.
    procs = [subprocess.Popen(worker_command(spec, url, study.study_name, extra, n_trials, heartbeat, root,
                                             keep_root), env=env)
             for _ in range(workers)]
    for proc in procs:
        proc.wait()
    state = progress(study, spec, n_trials)
    if state.left and heartbeat_on:
        # Every worker is gone (killed?) with trials unfinished: finish them here.
        state = work(spec, study, root, extra, n_trials, heartbeat=heartbeat_on, keep_root=keep_root)
    return study, state


def worker_command(spec: SweepSpec, url: str, study_name: str, extra: list[str], n_trials: int | None,
                   heartbeat: int, root: Path, keep_root: str | Path | None = None) -> list[str]:
    cmd = [sys.executable, "-m", "had_lightning", "sweep", spec.source, "--storage", url, "--study-name",
           study_name, "--heartbeat", str(heartbeat), "--root", str(Path(root).resolve()), "--worker"]
    for item in spec.only:  # the worker narrows the file's grid as this process did
        cmd += ["--only", item]
    if n_trials is not None:
        cmd += ["--n-trials", str(n_trials)]
    if keep_root is not None:
        cmd += ["--keep", str(Path(keep_root).resolve())]
    return cmd + list(extra)


def quiet_optuna() -> None:
    import warnings

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # Heartbeats and the retry callback are "experimental" in Optuna 5.1; we depend on them on purpose.
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)

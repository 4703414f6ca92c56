"""Fixtures shared by the whole suite, and the ``slow`` tier (see ``SLOW``)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

import pytest

from had_lightning.threads import torch_threads

REPO_ROOT = Path(__file__).resolve().parents[1]
#: Where the CMU data lives unless ``HAD_MOCAP_ROOT`` says otherwise (never inside the repo).
DEFAULT_MOCAP_ROOT = REPO_ROOT.parent / "shared" / "data" / "mocap"
BUNDLED_SPLIT = REPO_ROOT / "configs" / "data" / "splits" / "bundled.yaml"

#: What the prepared bundled cache is made from besides the data and the split: the
#: converter and everything it imports from the package (package-relative globs).
CONVERTER_SOURCES = ("data/**/*.py", "data/**/*.yaml", "geometry/**/*.py", "threads.py", "stops.py")
#: Prepared caches kept side by side (one per key; the least recently used go first).
KEEP_CACHES = 4
#: A cache or half-built folder used this recently may belong to a pytest running beside us.
IN_USE_S = 3600


@pytest.fixture
def one_thread():
    """The test body on one torch thread (steady timings; the same float sums in every process)."""
    with torch_threads(1):
        yield


@pytest.fixture(scope="session")
def mocap_root() -> Path:
    """The real motion-capture folder (``cmu/bvh/...``, ``cmu/asfamc/...``).

    It fails rather than skips when the folder is missing: the bundled data is the
    default input of every test and CI has it, so a missing folder is a broken setup,
    not an optional feature.
    """
    root = Path(os.environ.get("HAD_MOCAP_ROOT", DEFAULT_MOCAP_ROOT))
    if not (root / "cmu").is_dir():
        pytest.fail(
            f"no mocap data at {root}: the suite needs the bundled CMU data "
            "(../shared/data/mocap beside the repo, or set HAD_MOCAP_ROOT)",
            pytrace=False,
        )
    return root


@pytest.fixture(scope="session")
def prepared_cache(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory,
                   mocap_root: Path) -> Path:
    """The bundled data prepared with the bundled split (read-only for tests).

    Returns the cache folder (``manifest.json``, ``sequences/``, ``skeleton.npz``,
    ``stats.npz``). Tests that modify a cache work on a copy of it.

    The conversion takes about a minute, so the cache is kept across pytest runs in
    pytest's own temporary root, outside the project (``/tmp/pytest-of-<user>/
    had_bundled_cache/<key>/cache``; tests check that paths outside the project stay
    absolute): the key hashes everything it is made from (the split file, the converter's
    sources, every data file's name, size and mtime, the numpy/torch versions). A kept cache
    is used only if every take still matches its manifest checksum and no file was added,
    changed or removed since it was built; otherwise, and for a new key, it is built again
    in a temporary folder and renamed into place. ``pytest --cache-clear`` builds it afresh;
    with ``--basetemp`` it is built for that session only.
    """
    root = _cache_root(request.config, tmp_path_factory)
    if root is None:  # a --basetemp of its own: one conversion for this session only
        yield _build_cache(mocap_root, tmp_path_factory.mktemp("bundled_cache") / "cache")
        return
    key = _cache_key(mocap_root)
    slot = root / key
    cache = slot / "cache"
    if request.config.getoption("cacheclear", False) or not _cache_valid(slot):
        if slot.exists():
            _discard(slot)
        building = Path(tempfile.mkdtemp(dir=root, prefix=f".build-{key}-"))
        os.chmod(building, 0o755)
        try:
            _build_cache(mocap_root, building / "cache")
            _write_stamp(building, key)
            try:
                os.rename(building, slot)  # atomic: a reader sees all of it or none of it
            except OSError:
                if not _cache_valid(slot):  # a pytest beside us won the race with a good one
                    raise
        finally:
            if building.exists():
                shutil.rmtree(building, ignore_errors=True)
    os.utime(slot / "stamp.json")  # most recently used
    _prune(root, keep=key)
    yield cache
    if not _cache_valid(slot):  # a test wrote into it: leave nothing wrong for the next run
        _discard(slot)
        message = (f"a test modified the shared prepared cache {cache}; it is rebuilt on the next run "
                   "(tests that modify a cache must work on a copy)")
        warnings.warn(message, pytest.PytestWarning)
        print(f"\nwarning: {message}", file=sys.stderr)


@pytest.fixture(scope="module")
def motion_cache(prepared_cache: Path):
    """The prepared bundled cache, opened (``MotionCache``)."""
    from had_lightning.data.dataset import MotionCache

    return MotionCache(prepared_cache)


@pytest.fixture(scope="module")
def crop_batch(motion_cache) -> dict:
    """Four 12-frame training crops of the bundled cache (seed 0), collated: a real batch."""
    from torch.utils.data import default_collate

    from had_lightning.data.dataset import CropDataset

    crops = CropDataset(motion_cache.split_features("train"), 12, 4, seed=0)
    return default_collate([crops[i] for i in range(4)])


def _cache_root(config: pytest.Config, tmp_path_factory: pytest.TempPathFactory) -> Path | None:
    """``had_bundled_cache`` beside pytest's numbered session folders (which pytest prunes, not it)."""
    if config.getoption("basetemp", None):
        return None
    root = tmp_path_factory.getbasetemp().parent / "had_bundled_cache"  # /tmp/pytest-of-<user>, mode 0700
    root.mkdir(exist_ok=True)
    return root


def _cache_key(mocap_root: Path) -> str:
    import numpy
    import torch

    import had_lightning

    digest = hashlib.sha1()

    def add(*parts: object) -> None:
        for part in parts:
            digest.update(part if isinstance(part, bytes) else str(part).encode())
            digest.update(b"\0")

    add("v1", sys.version_info[:2], numpy.__version__, torch.__version__, mocap_root.resolve())
    add(BUNDLED_SPLIT.read_bytes())
    package = Path(had_lightning.__file__).resolve().parent
    sources = sorted({p for pattern in CONVERTER_SOURCES for p in package.glob(pattern) if p.is_file()})
    for path in sources:
        add(path.relative_to(package).as_posix(), path.read_bytes())
    for path in sorted(p for p in mocap_root.rglob("*") if p.is_file()):
        st = path.stat()
        add(path.relative_to(mocap_root).as_posix(), st.st_size, st.st_mtime_ns)
    return digest.hexdigest()[:16]


def _build_cache(mocap_root: Path, out: Path) -> Path:
    from had_lightning.data.cache import prepare
    from had_lightning.data.splits import load_split

    with torch_threads(1):
        report = prepare([mocap_root], out, load_split(BUNDLED_SPLIT), progress=False)
    if not report.usable:
        pytest.fail(f"prepare converted nothing from {mocap_root}", pytrace=False)
    return out


def _listing(cache: Path) -> dict[str, list]:
    """Every file of the cache: relative path -> [size, SHA-1 for the dataset files, else mtime]."""
    from had_lightning.data.integrity import file_checksum

    out = {}
    for path in sorted(p for p in cache.rglob("*") if p.is_file()):
        rel, st = path.relative_to(cache).as_posix(), path.stat()
        # The take files are checked against the manifest's own checksums (integrity.entry_intact).
        out[rel] = [st.st_size, st.st_mtime_ns if rel.startswith("sequences/") else file_checksum(path)]
    return out


def _write_stamp(slot: Path, key: str) -> None:
    stamp = {"key": key, "files": _listing(slot / "cache")}
    (slot / "stamp.json").write_text(json.dumps(stamp, indent=1))


def _cache_valid(slot: Path) -> bool:
    """Whether a kept cache is whole: the files it was built with, each take matching its checksum."""
    from had_lightning.data.cache import load_manifest
    from had_lightning.data.integrity import entry_intact, load_arrays

    cache = slot / "cache"
    try:
        stamp = json.loads((slot / "stamp.json").read_text())
        if stamp.get("files") != _listing(cache) or stamp.get("key") != slot.name:
            return False
        takes = [e for e in load_manifest(cache)["takes"] if e.get("file")]
        if not takes or not all(entry_intact(cache, e) for e in takes):
            return False
        load_arrays(cache / "skeleton.npz", ("offsets",))
        load_arrays(cache / "stats.npz", ("mean", "std"))
    except (OSError, ValueError):
        return False
    return True


def _discard(slot: Path) -> None:
    """Move a folder out of the way first (a reader beside us keeps its open files), then delete it."""
    gone = slot.with_name(f".gone-{slot.name}-{os.getpid()}-{time.monotonic_ns()}")
    try:
        os.rename(slot, gone)
    except OSError:
        return
    shutil.rmtree(gone, ignore_errors=True)


def _prune(root: Path, keep: str) -> None:
    """Keep the ``KEEP_CACHES`` most recently used caches; drop leftovers of killed builds."""
    now = time.time()

    def used(path: Path) -> float:
        try:
            return max(path.stat().st_mtime, (path / "stamp.json").stat().st_mtime)
        except OSError:
            return path.stat().st_mtime if path.exists() else 0.0

    slots = sorted((p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and p.name != keep),
                   key=used, reverse=True)
    for slot in slots[KEEP_CACHES - 1:]:
        if now - used(slot) > IN_USE_S:
            _discard(slot)
    for leftover in root.glob(".*"):
        if leftover.is_dir() and now - leftover.stat().st_mtime > IN_USE_S:
            shutil.rmtree(leftover, ignore_errors=True)


# -- the slow tier -----------------------------------------------------------------------
#: The end-to-end cases that ``make test`` leaves to ``make test-slow`` (CI runs both):
#: node ids relative to tests/, a whole file or one test (all its parameters). Each
#: component keeps fast tests in ``make test``; the durations are on a loaded 2-core
#: machine (``pytest --durations=0``), setup of their module fixtures included.
SLOW: dict[str, str] = {
    # training: every shipped run re-trained from a copy of the project (~400 s all told),
    # DDP, budget checkpoints, a killed fit resumed (fast: fit, loss, test, baselines, seeds)
    "test_training.py::test_a_copy_of_the_project_elsewhere_reproduces_the_shipped_run": "23-160 s each",
    "test_training.py::test_ddp_on_two_cpu_processes_matches_single_process": "48 s",
    "test_training.py::test_budget_checkpoints_equal_shorter_fits_and_log_training_time": "28 s",
    "test_training.py::test_resume_after_kill_mid_training_continues_from_the_saved_step": "15 s",
    "test_resume_log.py::test_a_resumed_fit_logs_each_step_once": "18 s",
    "test_speedup.py::test_every_way_learns_the_same_from_the_same_samples": "123 s",
    "test_speedup.py::test_the_position_term_cost_runs_the_term_in_its_way": "91 s",
    "test_schedule.py::test_paper_experiment_trains_steps_on_the_cpu_and_resumes": "74 s",
    "test_schedule.py::test_cooldown_branched_from_a_step_checkpoint_equals_a_fresh_run": "29 s",
    # bench --quick end to end (its module fixture), both methods' operating points in every
    # backend (fast: a checkpoint's operating point, the timing tools)
    "test_bench.py::test_bench_json_has_every_model_with_consistent_numbers": "135 s (bench --quick)",
    "test_bench.py::test_bench_json_online_training_and_table": "shares bench --quick",
    "test_bench.py::test_bench_draws_its_roofline_beside_an_explicit_out": "shares bench --quick",
    "test_bench.py::test_operating_points_time_both_methods_in_each_backend": "64 s",
    # sweeps: several worker processes, a PostgreSQL server (fast: SQLite, journal, progress)
    "test_sweep_workers_together.py": "57 s + 55 s",
    "test_sweep_storage.py::test_killed_worker_trial_fails_and_is_retried": "48 s",
    "test_sweep_storage.py::test_sweep_relaunched_after_its_only_worker_died": "31 s",
    "test_sweep_storage.py::test_only_narrows_a_grid_sweep_for_its_workers_too": "30 s",
    "test_sweep_storage.py::test_postgresql_server_with_two_workers": "29 s",
    "test_sweeps.py::test_evaluate_sweep_table3_scores_each_plan_without_training": "25 s",
    "test_sweeps.py::test_a_trial_can_train_as_the_fit_command_in_its_own_processes": "35-85 s (two DDP processes)",
    "test_notebooks.py::test_notebook_runs": "12-17 s each, 72 s (fast: the budget notebook)",
    # apps: subprocesses stopped by SIGTERM, the stream command, ONNX Runtime, the demo
    # (fast: the SIGTERM during reconstruct, the exported ONNX graphs checked in-process)
    "test_clean_stops.py::test_sigterm_during_prepare_keeps_finished_takes_for_the_next_run": "48 s",
    "test_clean_stops.py::test_sigterm_during_render_leaves_no_partial_video": "17 s",
    "test_apps_onnx.py::test_export_command_with_fewer_steps": "51 s",
    "test_apps_onnx.py::test_onnxruntime_backend_samples_what_pytorch_samples": "41 s",
    "test_apps_online.py::test_stream_command_reports_online_offline_loss_and_latency": "24 s",
    "test_apps_demo.py::test_demo_writes_every_output_and_they_open": "21 s",
    "test_streamed_input.py::test_the_input_stage_memory_does_not_grow_with_the_take": "43 s",
    # packaging: the wheel built, installed into a fresh venv (pip, the CPU torch), run there
    "test_wheel.py": "~6 min",
}


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark the ``SLOW`` cases ``slow`` (``-m "not slow"`` is ``make test``)."""
    slow = pytest.mark.slow
    seen: set[str] = set()
    files = set()
    for item in items:
        rel = item.nodeid.split("tests/", 1)[-1]
        path, _, name = rel.partition("::")
        files.add(path)
        base = f"{path}::{name.split('[', 1)[0]}" if name else path
        for key in (path, base):
            if key in SLOW:
                item.add_marker(slow)
                seen.add(key)
    stale = [key for key in SLOW if key.split("::", 1)[0] in files and key not in seen]
    if stale:
        warnings.warn(f"tests/conftest.py SLOW names tests that no longer exist: {stale}", pytest.PytestWarning)

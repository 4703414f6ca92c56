"""The wheel, installed into a fresh venv outside the checkout, runs what a user runs (issue 25).

Built from a copy of the tracked files (so no stale ``build/`` of the checkout leaks in),
installed with the verified pins (``requirements/runtime.lock`` as constraints: the local
CPU torch, nothing fetched on its own) into a venv in a temporary folder, and run from a
working folder that is not the checkout:

1. the core install (torch, numpy and the readers; no Lightning, torchmetrics, Optuna or
   matplotlib): ``load_pretrained("had_default")`` imports none of them, ``reconstruct
   --run had_default`` and ``stream --run had_online`` work on the example take the wheel
   carries, and ``fit`` says in one line which extra it needs;
2. with ``[train,render]``: ``demo`` writes its outputs and ``fit experiment=paper`` trains
   a step.

And the wheel carries every shipped file of the checkout (configs, split and sweep files,
the example, every shipped run) and the licence.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHIPPED = ("configs", "pretrained", "sweeps", "examples")
HEAVY = ("lightning", "torchmetrics", "optuna", "pandas", "matplotlib", "sqlalchemy")


def _tracked_files() -> list[str]:
    if (REPO / ".git").exists():
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                             capture_output=True, check=True).stdout
        return [f for f in out.decode().split("\0") if f and (REPO / f).is_file()]
    skip = {".venv", "cache", "runs", "build", "dist", ".git"}
    return [str(p.relative_to(REPO)) for p in REPO.rglob("*") if p.is_file() and p.relative_to(REPO).parts[0] not in skip]


def _run(cmd: list[str], cwd: Path, env: dict, timeout: int = 900) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for rel in _tracked_files():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, src / rel)
    dist = tmp_path_factory.mktemp("dist")
    done = _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist),
                 str(src)], src, dict(os.environ))
    assert done.returncode == 0, done.stderr[-3000:]
    (built,) = dist.glob("had_lightning-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(tmp_path_factory, wheel) -> Path:
    root = tmp_path_factory.mktemp("venv") / "v"
    done = _run([sys.executable, "-m", "venv", str(root)], root.parent, dict(os.environ))
    assert done.returncode == 0, done.stderr
    pip = [str(root / "bin" / "python"), "-m", "pip", "install", "-q", "-c", str(REPO / "requirements" / "runtime.lock")]
    done = _run([*pip, str(wheel)], root.parent, dict(os.environ))
    assert done.returncode == 0, done.stderr[-3000:]
    return root


@pytest.fixture
def env(mocap_root) -> dict:
    return {**os.environ, "OMP_NUM_THREADS": "1", "HAD_MOCAP_ROOT": str(mocap_root), "WANDB_MODE": "offline",
            "PYTHONPATH": ""}


def test_the_wheel_carries_every_shipped_file_and_the_licence(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    data = "had_lightning-0.1.0.data/data/share/had_lightning/"
    carried = {n[len(data):] for n in names if n.startswith(data)}
    tracked = {f for f in _tracked_files() if f.split("/", 1)[0] in SHIPPED}
    # Every shipped file a user's command can need: all of configs/, examples/, the sweep
    # files and every file of every shipped run.
    wanted = {f for f in tracked if not f.startswith("sweeps/") or f.endswith((".yaml", "README.md"))}
    assert wanted - carried == set(), sorted(wanted - carried)[:10]
    assert "LICENSE" in carried and any(n.endswith("dist-info/licenses/LICENSE") for n in names)
    runs = {f.split("/")[1] for f in carried if f.startswith("pretrained/")}
    assert runs == {p.name for p in (REPO / "pretrained").iterdir() if p.is_dir()}
    assert all(f"pretrained/{r}/DATA.md" in carried for r in runs)  # each run's data terms beside it
    metadata = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("dist-info/METADATA"))).decode()
    core = [line.split(":", 1)[1].strip() for line in metadata.splitlines()
            if line.startswith("Requires-Dist:") and "extra ==" not in line]
    assert not [c for c in core if c.split("<")[0].split(">")[0].split("=")[0] in HEAVY], core
    assert "License-Expression: MIT" in metadata and "Project-URL:" in metadata


def test_the_core_install_reconstructs_and_streams_without_training_packages(venv, env, tmp_path):
    python = str(venv / "bin" / "python")
    work = tmp_path / "work"
    work.mkdir()
    probe = ("import json, sys, had_lightning; m = had_lightning.load_pretrained('had_default'); "
             f"print(json.dumps({{'model': type(m).__name__, 'heavy': sorted({{k.split('.')[0] for k in sys.modules}}"
             f" & set({list(HEAVY)!r})), 'file': had_lightning.__file__}}))")
    done = _run([python, "-c", probe], work, env)
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["model"] == "TrainedModel" and seen["heavy"] == [] and str(venv) in seen["file"]
    example = venv / "share" / "had_lightning" / "examples" / "tracking_salsa.csv"
    done = _run([python, "-m", "had_lightning", "reconstruct", "--run", "had_default", "--input", str(example),
                 "--output", "salsa.bvh"], work, env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (work / "salsa.bvh").read_text().startswith("HIERARCHY")
    done = _run([python, "-m", "had_lightning", "stream", "--run", "had_online", "--input", str(example)], work, env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "361 frames streamed" in done.stdout + done.stderr
    done = _run([python, "-m", "had_lightning", "fit", "experiment=paper"], work, env)
    assert done.returncode == 2
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and "pip install 'had_lightning[train]'" in err[0], err


def test_with_its_extras_the_wheel_runs_the_demo_and_trains_the_paper_experiment(venv, env, wheel, prepared_cache,
                                                                                  tmp_path):
    python = str(venv / "bin" / "python")
    done = _run([python, "-m", "pip", "install", "-q", "-c", str(REPO / "requirements" / "runtime.lock"),
                 f"{wheel}[train,render]"], tmp_path, env)
    assert done.returncode == 0, done.stderr[-3000:]
    work = tmp_path / "work"
    work.mkdir()
    done = _run([python, "-m", "had_lightning", "demo"], work, env)
    assert done.returncode == 0, done.stderr[-2000:]
    for name in ("salsa05.bvh", "salsa05.npz", "salsa05.mp4", "salsa05_timeline.png"):
        assert (work / "runs" / "demo" / name).stat().st_size > 0, name
    overrides = ["experiment=paper", f"data.cache_dir={prepared_cache}", "data.auto_prepare=false", "run_dir=paper",
                 "data.batch_size=2", "data.samples_per_epoch=2", "eval.max_sequences=1", "eval.every_n_epochs=1",
                 "trainer.enable_progress_bar=false", "train.compile=false", "train.max_steps=1"]
    done = _run([python, "-m", "had_lightning", "fit", *overrides], work, env)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (work / "paper" / "checkpoints" / "last.ckpt").exists()  # the project is the working folder
    stored = (work / "paper" / "config.yaml").read_text()
    assert "split: configs/data/splits/cmu_bandai2.yaml" in stored  # the shipped split, stored portably

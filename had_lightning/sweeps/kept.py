"""A sweep's results kept in the repository: the small files of each trial folder the tables read.

A trial folder (``runs/sweeps/SWEEP/<row>-seed<S>-<hash>/``) holds checkpoints (MBs) and
what Tables 2-5 are built from (70-460 kB here): its ``trial.json``, its val history and config, and
each tested split's metrics and per-take values (the paired claims need those). ``runs/`` is
not committed, so a fresh checkout has none of them, and a table remade there would lose
every trial of an earlier working stretch. ``sweep ... --keep`` copies the light files of each
trial as it finishes, ``table NAME --keep`` those of the trials a table was built from, to
``results/sweeps/SWEEP/<trial>/`` (:data:`KEPT_ROOT`), where ``table NAME`` finds them again
beside ``runs/sweeps``; a trial in both counts once (the one under ``runs/``).

Imports neither torch nor Lightning.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Iterable

from ..roots import REPO_ROOT

#: Where ``sweep`` puts a study's trial folders (runs/sweeps/<study>/), not committed.
SWEEP_RUNS = REPO_ROOT / "runs" / "sweeps"
#: Where kept trials live (committed): results/sweeps/<sweep folder>/<trial folder>/.
KEPT_ROOT = REPO_ROOT / "results" / "sweeps"
#: A trial folder's own light files.
TRIAL_FILES = ("trial.json", "val_history.jsonl", "config.yaml", "budgets.jsonl")
#: The light files ``test --out`` writes into each tested split's folder.
SPLIT_FILES = ("metrics.json", "metrics.md", "per_take.json", "metrics_by_source.json", "scored_on.json")


def kept_folder(trial_folder: str | Path, root: Path | None = None) -> Path:
    """Where a trial folder is kept: its sweep folder's name and its own under ``root``
    (default :data:`KEPT_ROOT`)."""
    folder = Path(trial_folder)
    return (root or KEPT_ROOT) / folder.parent.name / folder.name


def keep(records: Iterable[dict], root: Path | None = None) -> list[Path]:
    """Copy each record's trial folder's light files under ``root`` (default
    :data:`KEPT_ROOT`); returns the folders written.

    A record read back from ``root`` itself is skipped (it is kept already). Raises
    FileNotFoundError where a record's folder has no ``trial.json`` (a study's record whose
    run folder is gone: nothing to keep)."""
    written = []
    for record in records:
        source = Path(record["folder"])
        dest = kept_folder(source, root)
        if source.resolve() == dest.resolve():
            continue
        if not (source / TRIAL_FILES[0]).is_file():
            raise FileNotFoundError(f"no {TRIAL_FILES[0]} in {source}: its trial folder is gone")
        # every split the record scored (an evaluate trial tests val into val/ too; a train
        # trial's val numbers are its history, and it has no val/ folder)
        names = list(TRIAL_FILES) + [f"{split}/{name}" for split in record.get("metrics", {}) for name in SPLIT_FILES]
        for name in names:
            if (source / name).is_file():
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source / name, dest / name)
        written.append(dest)
    return written

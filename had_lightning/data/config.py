"""The data's config (sources, cache, split, window) and where the repository and the bundled data are.

``training.datamodule.MotionDataModule`` (Lightning) reads it; everything below Lightning
(``config``, ``paths``, ``inference``) imports it from here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .dataset import SkeletonPolicy

REPO_ROOT = Path(__file__).resolve().parents[2]


def default_mocap_root() -> str:
    """The bundled mocap root: ``$HAD_MOCAP_ROOT`` or ``../shared/data/mocap`` beside the repo.

    As a source it gives both datasets: ``cmu/`` (BVH, ASF/AMC files) and
    ``bandai2/data.zip`` (read in place), take ids ``cmu/...`` and ``bandai2/data/...``.
    """
    return os.environ.get("HAD_MOCAP_ROOT", str(REPO_ROOT.parent / "shared" / "data" / "mocap"))


@dataclass
class DataConfig:
    # Folders or zips of motion files (BVH, ASF/AMC, AMASS npz). Default: the mocap root,
    # i.e. CMU (cmu/) and bandai2 (bandai2/data.zip, CC BY-NC 4.0: non-commercial).
    sources: list[str] = field(default_factory=lambda: [default_mocap_root()])
    # Where the converted cache lives; one folder per dataset/split.
    cache_dir: str = str(REPO_ROOT / "cache" / "cmu_bandai2")
    # Split file (configs/data/splits/*.yaml); bundled.yaml is the CMU-only one.
    split: str = str(REPO_ROOT / "configs" / "data" / "splits" / "cmu_bandai2.yaml")
    # SMPL-H model file (.npz) whose rest joints AMASS takes are posed with.
    smplh_model: str | None = None
    # Override every file's frame rate (None: trust the header).
    fps: float | None = None
    # BVH length unit: auto (a mapping's unit:, else from the posed body), m, cm, mm, in, cmu.
    unit: str = "auto"
    # User skeleton mappings (YAML) tried before the bundled ones.
    mappings: list[str] = field(default_factory=list)
    # canonical (protocol) or per_sequence.
    skeleton: SkeletonPolicy = SkeletonPolicy.canonical
    # N: the training crop and evaluation window (protocol: 196).
    window: int = 196
    batch_size: int = 64
    # Crops per training epoch (an "epoch" is this many random windows).
    samples_per_epoch: int = 4096
    num_workers: int = 0
    # Prepare the cache on setup when it is missing.
    auto_prepare: bool = True

"""The data's config (sources, cache, split, window) and where the project, its shipped files and the bundled data are.

``training.datamodule.MotionDataModule`` (Lightning) reads it; everything below Lightning
(``config``, ``paths``, ``inference``) imports it from here.
The project's and the shipped files' roots are ``roots.REPO_ROOT`` / ``roots.RESOURCE_ROOT``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..roots import REPO_ROOT, RESOURCE_ROOT  # noqa: F401 (the roots everything below Lightning reads from here)
from .augment import AugmentConfig
from .dataset import ShortTakes, SkeletonPolicy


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
    split: str = str(RESOURCE_ROOT / "configs" / "data" / "splits" / "cmu_bandai2.yaml")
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
    # A training take shorter than the window: pad (used whole, its first frame held) or
    # drop (the protocol's training; 40 % of bandai2's clips are under 196 frames).
    short_takes: ShortTakes = ShortTakes.pad
    # Give each source (cmu, bandai2, ...) an equal share of the training crops (False: in
    # proportion to its frames; bandai2 is ~89 % of the default data's).
    balance_sources: bool = False
    # Training-crop augmentation (data/augment.py); all off by default.
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    # Prepare the cache on setup when it is missing.
    auto_prepare: bool = True

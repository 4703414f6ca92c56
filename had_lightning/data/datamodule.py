"""The LightningDataModule over a prepared cache, and its config."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import lightning as L
from torch.utils.data import DataLoader, DistributedSampler

from .cache import ReaderOptions, prepare
from .dataset import CropDataset, MotionCache, SequenceDataset, SkeletonPolicy
from .splits import load_split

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


class MotionDataModule(L.LightningDataModule):
    def __init__(self, config: DataConfig, seed: int = 0) -> None:
        super().__init__()
        self.config = config
        self.seed = seed
        self.cache: MotionCache | None = None
        self.train_set: CropDataset | None = None

    def prepare_data(self) -> None:
        cache = Path(self.config.cache_dir)
        if self.config.auto_prepare and not (cache / "manifest.json").exists():
            report = prepare(
                [Path(s) for s in self.config.sources], cache, load_split(self.config.split),
                ReaderOptions(fps=self.config.fps, smplh_model=self.config.smplh_model, mappings=list(self.config.mappings),
                              unit=self.config.unit),
            )
            if not report.usable:
                raise RuntimeError(f"no take converted into {cache}")

    def setup(self, stage: str | None = None) -> None:
        if self.cache is None:
            self.cache = MotionCache(self.config.cache_dir, self.config.skeleton)
        if stage in (None, "fit") and self.train_set is None:
            self.train_set = CropDataset(
                self.cache.split_features("train"), self.config.window, self.config.samples_per_epoch, self.seed
            )

    def train_dataloader(self) -> DataLoader:
        # No shuffling: every index is already a random crop, drawn from (seed, epoch, index).
        # Over several processes each takes every world_size-th index in order (we build the
        # sampler, as Lightning's own would shuffle), so two processes with half the batch
        # train on exactly the samples of one process with the whole batch.
        # data.batch_size is the optimiser's batch: each of W processes loads batch_size / W.
        sampler, world = None, 1
        trainer = getattr(self, "trainer", None)
        if trainer is not None and trainer.world_size > 1:
            world = trainer.world_size
            sampler = DistributedSampler(self.train_set, num_replicas=world, rank=trainer.global_rank,
                                         shuffle=False, drop_last=True)
        if self.config.batch_size % world:
            raise ValueError(f"data.batch_size {self.config.batch_size} does not split over {world} processes")
        return DataLoader(self.train_set, batch_size=self.config.batch_size // world, shuffle=False, sampler=sampler,
                          num_workers=self.config.num_workers, drop_last=True,
                          persistent_workers=self.config.num_workers > 0)

    def sequences(self, split: str) -> SequenceDataset:
        assert self.cache is not None, "call setup() first"
        return SequenceDataset(self.cache.split_features(split))

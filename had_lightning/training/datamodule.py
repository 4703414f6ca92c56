"""The LightningDataModule over a prepared cache (its config: ``data.config.DataConfig``)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from torch.utils.data import DataLoader, DistributedSampler

from ..data.augment import Augmenter
from ..data.cache import ReaderOptions, prepare
from ..data.config import DataConfig
from ..data.dataset import CropDataset, MotionCache, SequenceDataset
from ..data.splits import load_split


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
            c = self.config
            augment = Augmenter(c.augment) if c.augment.enabled else None
            self.train_set = CropDataset(
                self.cache.split_features("train"), c.window, c.samples_per_epoch, self.seed,
                sources=self.cache.split_sources("train"), balance_sources=c.balance_sources,
                augment=augment, offsets=self.cache.training_offsets("train") if augment else None,
                short_takes=c.short_takes,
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

"""Training cost: the LightningModule's step against a bare PyTorch loop, and data waiting.

Both loops train the same MotionModule on the same fixed batch, in the config's precision
(bf16-mixed by default: autocast around the forward, as Lightning's precision plugin
does), with the same optimiser and gradient clipping; their rounds alternate. The data
share comes from a third run over a real DataLoader of random crops (the prepared cache
when there is one, else synthetic takes), timing each ``next()`` of the loader.
"""

from __future__ import annotations

import logging
import statistics
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterator

import torch
from torch.utils.data import DataLoader, Dataset

from ...config import ExperimentConfig, to_container
from ...data.dataset import CropDataset, MotionCache
from ...data.features import SequenceFeatures
from ...geometry import MOTION_DIM, NUM_JOINTS, SPARSE_DIM
from ...training.module import MotionModule


def synthetic_batch(batch: int, frames: int, seed: int = 0) -> dict[str, torch.Tensor]:
    """A batch shaped like CropDataset's, collated: sparse (B, N, 54), motion (B, N, 132),
    positions (B, N, 22, 3), noise_seed (B,) int64."""
    g = torch.Generator().manual_seed(seed)
    return {
        "sparse": torch.randn(batch, frames, SPARSE_DIM, generator=g),
        "motion": torch.randn(batch, frames, MOTION_DIM, generator=g),
        "positions": torch.randn(batch, frames, NUM_JOINTS, 3, generator=g),
        "noise_seed": torch.randint(0, 2**62, (batch,), generator=g, dtype=torch.int64),
    }


def synthetic_takes(count: int, frames: int, seed: int = 0) -> list[SequenceFeatures]:
    """Stand-in takes for CropDataset when no cache is prepared."""
    g = torch.Generator().manual_seed(seed)
    return [SequenceFeatures(f"synthetic_{i}", torch.randn(frames, SPARSE_DIM, generator=g),
                             torch.randn(frames, MOTION_DIM, generator=g),
                             torch.randn(frames, NUM_JOINTS, 3, generator=g)) for i in range(count)]


class _Repeat(Dataset):
    """The same collated batch ``steps`` times (DataLoader with batch_size=None)."""

    def __init__(self, batch: dict[str, torch.Tensor], steps: int):
        self.batch, self.steps = batch, steps

    def __len__(self) -> int:
        return self.steps

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return self.batch


class _TimedLoader:
    """Iterates ``loader``, recording the seconds each ``next()`` takes."""

    def __init__(self, loader: DataLoader):
        self.loader = loader
        self.waits: list[float] = []

    def __len__(self) -> int:
        return len(self.loader)

    def __iter__(self) -> Iterator:
        it = iter(self.loader)
        while True:
            start = time.perf_counter()
            try:
                item = next(it)
            except StopIteration:
                return
            self.waits.append(time.perf_counter() - start)
            yield item


def _step_timer():
    import lightning as L

    class StepTimer(L.Callback):
        """Seconds from one training batch's start to the next one's: the whole cycle."""

        def __init__(self):
            self.starts: list[float] = []

        def on_train_batch_start(self, *args) -> None:
            self.starts.append(time.perf_counter())

        def on_train_end(self, *args) -> None:
            self.starts.append(time.perf_counter())

        @property
        def cycles(self) -> list[float]:
            return [b - a for a, b in zip(self.starts, self.starts[1:])]

    return StepTimer()


def lightning_steps(module: MotionModule, loader, cfg: ExperimentConfig) -> list[float]:
    """Seconds of each step of ``Trainer.fit`` over ``loader`` (one epoch)."""
    import lightning as L

    timer = _step_timer()
    trainer = L.Trainer(
        max_epochs=1, precision=cfg.train.precision, accelerator="cpu", devices=1, logger=False,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
        callbacks=[timer], limit_val_batches=0, num_sanity_val_steps=0, log_every_n_steps=cfg.trainer.log_every_n_steps,
        gradient_clip_val=cfg.train.optim.grad_clip or None, use_distributed_sampler=False,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trainer.fit(module, train_dataloaders=loader)
    return timer.cycles


def plain_step(module: MotionModule, cfg: ExperimentConfig, batch: dict[str, torch.Tensor], losses_of=None):
    """One plain PyTorch training step of ``module`` as ``fit`` takes it (the module's losses in
    the config's precision, backward, the module's gradient clip, the optimiser), as a
    callable returning the loss; the optimiser is made once, here. ``losses_of``: batch ->
    {name: loss} (default: the module's own; a DDP wrapper of them all-reduces the grads)."""
    optimizer = module.configure_optimizers()
    optimizer = optimizer["optimizer"] if isinstance(optimizer, dict) else optimizer
    bf16 = str(cfg.train.precision).startswith("bf16")
    clip = cfg.train.optim.grad_clip
    if losses_of is None:
        losses_of = module._diffusion_losses if module.is_diffusion else module._regression_losses

    def step() -> float:
        with torch.autocast("cpu", torch.bfloat16, enabled=bf16):
            total = torch.stack(list(losses_of(batch).values())).sum()
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        if clip:
            module.configure_gradient_clipping(optimizer, clip, "norm")
        optimizer.step()
        return float(total.detach())

    return step


def bare_steps(module: MotionModule, batch: dict[str, torch.Tensor], steps: int, cfg: ExperimentConfig) -> list[float]:
    """Seconds of each of ``steps`` plain PyTorch steps: the module's losses, backward, clip, Adam."""
    module.train()
    step = plain_step(module, cfg, batch)
    out = []
    for _ in range(steps):
        start = time.perf_counter()
        step()
        out.append(time.perf_counter() - start)
    return out


@dataclass
class TrainingCost:
    lightning_step_ms: float  # median cycle of Trainer.fit on a fixed in-memory batch
    bare_step_ms: float  # median step of the plain loop on the same batch
    overhead_ratio: float  # lightning / bare
    data_step_ms: float  # median cycle of Trainer.fit over the real DataLoader
    data_wait_ms: float  # median next() of that loader
    data_wait_share: float  # total next() time / total cycle time in that run
    data_source: str  # the cache folder, or "synthetic"
    batch: int
    frames: int
    precision: str
    method: str
    steps_per_round: int
    rounds: int


def training_cost(cfg: ExperimentConfig, steps: int, rounds: int, cache_dir: str | Path | None = None,
                  seed: int = 0) -> TrainingCost:
    """Lightning against bare (``rounds`` alternating rounds of ``steps`` measured steps, one
    warm-up step each), then one Lightning run of ``steps`` over a real DataLoader."""
    for name in ("lightning.pytorch", "lightning.fabric", "lightning"):
        logging.getLogger(name).setLevel(logging.ERROR)
    batch_size, frames = cfg.data.batch_size, cfg.data.window
    torch.manual_seed(seed)
    module = MotionModule(to_container(cfg))
    batch = synthetic_batch(batch_size, frames, seed)
    fixed = DataLoader(_Repeat(batch, steps + 1), batch_size=None)
    lightning, bare = [], []
    for _ in range(rounds):
        lightning += lightning_steps(module, fixed, cfg)[1:]  # the first step warms up
        bare += bare_steps(module, batch, steps + 1, cfg)[1:]

    cache = Path(cache_dir) if cache_dir else None
    if cache is not None and (cache / "manifest.json").exists():
        takes, source = MotionCache(cache, cfg.data.skeleton).split_features("train"), str(cache)
    else:
        takes, source = synthetic_takes(8, 4 * frames, seed), "synthetic"
    crops = CropDataset(takes, frames, samples_per_epoch=batch_size * (steps + 1), seed=seed)
    timed = _TimedLoader(DataLoader(crops, batch_size=batch_size, shuffle=False, drop_last=True,
                                    num_workers=cfg.data.num_workers))
    cycles = lightning_steps(module, timed, cfg)[1:]
    waits = timed.waits[-len(cycles):] if cycles else timed.waits
    l_ms, b_ms = statistics.median(lightning) * 1e3, statistics.median(bare) * 1e3
    return TrainingCost(
        lightning_step_ms=l_ms, bare_step_ms=b_ms, overhead_ratio=l_ms / b_ms,
        data_step_ms=statistics.median(cycles) * 1e3, data_wait_ms=statistics.median(waits) * 1e3,
        data_wait_share=sum(waits) / sum(cycles), data_source=source, batch=batch_size, frames=frames,
        precision=str(cfg.train.precision), method=str(cfg.method.value), steps_per_round=steps, rounds=rounds,
    )


def training_entry(cost: TrainingCost) -> dict:
    return asdict(cost)

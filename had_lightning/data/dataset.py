"""Datasets over a prepared cache: random N-frame training crops, whole takes for evaluation."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from ..geometry import rot6d_to_matrix
from .augment import Augmenter
from .cache import load_manifest
from .integrity import load_arrays, load_cached
from .features import SequenceFeatures, sequence_features


class ShortTakes(str, Enum):
    """What training does with a take shorter than the window."""

    pad = "pad"  # used whole, front-padded by its first frame (this project's default, CropDataset)
    drop = "drop"  # left out of training (protocol.md: "sequences shorter than N are dropped")


class SkeletonPolicy(str, Enum):
    """Which rest skeleton turns rotations into positions (ground truth and prediction alike)."""

    canonical = "canonical"  # the protocol's rule: one body for every take (mean of training takes)
    per_sequence = "per_sequence"  # each take's own retargeted skeleton


@dataclass
class Normalizer:
    """Per-feature mean/std of the 132-d target over the training split (protocol.md)."""

    mean: torch.Tensor  # (132,)
    std: torch.Tensor  # (132,)

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean.to(x)) / self.std.to(x)

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std.to(x) + self.mean.to(x)


class MotionCache:
    """A prepared dataset folder (see ``cache.py``), loaded once into memory.

    ``offsets`` (22, 3) and ``normalizer``: the canonical skeleton and the target
    normalisation to use instead of the folder's ``skeleton.npz`` / ``stats.npz`` (a
    trained run brings its own: scoring it on a folder without training takes needs no
    statistics of that folder). Without them the folder must hold both files.

    Every file is checked as it is read (``integrity``): a missing or corrupt one is one
    ``integrity.CacheError`` line naming it and the repair.
    """

    def __init__(self, root: str | Path, skeleton: SkeletonPolicy = SkeletonPolicy.canonical,
                 offsets: torch.Tensor | None = None, normalizer: Normalizer | None = None) -> None:
        self.root = Path(root)
        self.manifest = load_manifest(self.root)
        self.policy = SkeletonPolicy(skeleton)
        if offsets is not None:
            self.offsets = torch.as_tensor(offsets).double()  # (22, 3) the caller's canonical skeleton
        else:
            skel_path = self.root / "skeleton.npz"
            if not skel_path.exists():
                raise FileNotFoundError(f"{self.root}: no skeleton.npz (the split has no training takes?)")
            z = load_arrays(skel_path, ("offsets",), what="the canonical skeleton")
            self.offsets = torch.from_numpy(z["offsets"]).double()  # (22, 3) canonical skeleton
        if normalizer is not None:
            self.normalizer = normalizer
        else:
            stats_path = self.root / "stats.npz"
            if not stats_path.exists():
                raise FileNotFoundError(f"{self.root}: no stats.npz (the split has no training takes?)")
            z = load_arrays(stats_path, ("mean", "std"), what="the normalisation statistics")
            self.normalizer = Normalizer(torch.from_numpy(z["mean"]), torch.from_numpy(z["std"]))
        self._features: dict[str, SequenceFeatures] = {}

    def takes(self, split: str) -> list[dict]:
        return [e for e in self.manifest["takes"] if e.get("file") and e["split"] == split]

    def features(self, entry: dict) -> SequenceFeatures:
        """The take's sparse input, target and world positions (cached after the first call)."""
        take = entry["take"]
        if take not in self._features:
            z = load_cached(self.root, entry, ("local_rot6d", "root_translation", "offsets"))
            rot = rot6d_to_matrix(torch.from_numpy(z["local_rot6d"]).double())  # (T, 22, 3, 3)
            trans = torch.from_numpy(z["root_translation"]).double()
            own = torch.from_numpy(z["offsets"]).double()
            offsets = self.offsets if self.policy is SkeletonPolicy.canonical else own
            self._features[take] = sequence_features(take, rot, trans, offsets)
        return self._features[take]

    def split_features(self, split: str) -> list[SequenceFeatures]:
        return [self.features(e) for e in self.takes(split)]

    def training_offsets(self, split: str) -> torch.Tensor | list[torch.Tensor]:
        """The skeleton ``split_features(split)`` are posed with: the canonical (22, 3), or
        (per_sequence) each take's own."""
        if self.policy is SkeletonPolicy.canonical:
            return self.offsets
        return [self.skeleton_for(e["take"]) for e in self.takes(split)]

    def split_sources(self, split: str) -> list[str]:
        """Each of ``split_features(split)``'s takes' source (the manifest's, e.g. cmu, bandai2)."""
        return [e.get("source") or e["take"].split("/", 1)[0] for e in self.takes(split)]

    def skeleton_for(self, take: str) -> torch.Tensor:
        """(22, 3) offsets that evaluation must use for this take."""
        if self.policy is SkeletonPolicy.canonical:
            return self.offsets
        entry = next(e for e in self.manifest["takes"] if e["take"] == take)
        return torch.from_numpy(load_cached(self.root, entry, ("offsets",))["offsets"]).double()


class CropDataset(Dataset):
    """Random ``window``-frame crops of the training takes; short takes are front-padded.

    A take shorter than the window (40 % of bandai2's clips are under 196 frames at
    60 fps) is used whole, padded at the front by repeating its first frame (sparse
    input, target and positions alike), exactly as the protocol's evaluation pads a
    short sequence (``evaluation.loop.make_windows``). Input and target are padded alike
    (the first frame held), so the loss needs no mask and sees every row. Such a take
    counts as T crops (T its frames): between one crop (every window equally likely)
    and N (every frame equally likely), so its frames are neither lost nor repeated N
    times. Takes of a window or more are drawn in proportion to the crops they hold.

    ``sources`` + ``balance_sources``: each source (one per take, e.g. cmu, bandai2) gets an
    equal share of the crops, its takes weighted as above within it (off: a source's share
    is its share of the crops, bandai2's ~89 % on the default data). ``augment`` (with the
    ``offsets`` the takes are posed with: (22, 3), or a list with each take's): each crop is transformed by
    ``augment.Augmenter`` and its features made again through FK; a sample then also
    carries its skeleton's ``offsets``. Without it a crop is the cached rows as they are.

    ``short_takes=drop`` leaves the takes shorter than the window out instead, as the
    protocol's training does.

    Crops are a pure function of (seed, epoch, index), so a resumed or multi-process run
    sees exactly the crops an uninterrupted single-process run sees.
    """

    def __init__(self, sequences: list[SequenceFeatures], window: int, samples_per_epoch: int, seed: int = 0,
                 sources: list[str] | None = None, balance_sources: bool = False,
                 augment: Augmenter | None = None, offsets: torch.Tensor | list[torch.Tensor] | None = None,
                 short_takes: ShortTakes = ShortTakes.pad):
        if sources is not None and len(sources) != len(sequences):
            raise ValueError(f"{len(sources)} sources for {len(sequences)} takes")
        shortest = window if ShortTakes(short_takes) is ShortTakes.drop else 1
        keep = [i for i, s in enumerate(sequences) if s.num_frames >= shortest]
        self.sequences = [sequences[i] for i in keep]
        if not self.sequences:
            raise ValueError("no training take has a frame" if shortest == 1 else f"no training take has {window} frames")
        self.sources = [sources[i] for i in keep] if sources is not None else None
        if balance_sources and self.sources is None:
            raise ValueError("balance_sources needs each take's source")
        if augment is not None and offsets is None:
            raise ValueError("augment needs the skeleton the takes are posed with")
        if isinstance(offsets, (list, tuple)):  # one skeleton per take (SkeletonPolicy.per_sequence)
            offsets = [offsets[i] for i in keep]
        self.augment, self.offsets = augment, offsets
        self.window = window
        self.samples_per_epoch = samples_per_epoch
        self.seed = seed
        self.epoch = 0
        frames = np.array([s.num_frames for s in self.sequences], dtype=np.float64)
        starts = np.maximum(frames - window + 1, 1)  # a short take has one (padded) crop
        weights = np.where(frames >= window, starts, frames)
        if balance_sources:
            names = np.array(self.sources)
            for name in set(self.sources):
                weights[names == name] /= weights[names == name].sum()
        self._weights = weights / weights.sum()
        self._starts = starts.astype(np.int64)
        self.num_short = int((frames < window).sum())

    def source_shares(self) -> dict[str, float]:
        """{source: the share of crops drawn from it}."""
        shares: dict[str, float] = {}
        for name, w in zip(self.sources or ["all"] * len(self.sequences), self._weights):
            shares[name] = shares.get(name, 0.0) + float(w)
        return shares

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.samples_per_epoch

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        rng = np.random.default_rng([self.seed, self.epoch, index])
        k = int(rng.choice(len(self.sequences), p=self._weights))
        start = int(rng.integers(self._starts[k]))
        # Seeds this sample's diffusion step and noise: a sample is trained the same
        # whichever process or batch it lands in (resume, DDP).
        noise_seed = torch.tensor(int(rng.integers(2**62)), dtype=torch.int64)
        seq = self.sequences[k]
        if self.augment is not None:  # its own stream: the take and noise seed stay those of the plain crop
            offsets = self.offsets[k] if isinstance(self.offsets, list) else self.offsets
            sample = self.augment.window(seq, offsets, self.window, np.random.default_rng([self.seed, self.epoch, index, 1]))
            return {**sample, "noise_seed": noise_seed}
        if seq.num_frames >= self.window:
            rows = slice(start, start + self.window)
        else:  # front padding: rows before the take read its first frame
            rows = (torch.arange(self.window) - (self.window - seq.num_frames)).clamp_min(0)
        return {
            "sparse": seq.sparse[rows],  # (N, 54)
            "motion": seq.rot6d[rows],  # (N, 132), not normalised
            "positions": seq.positions[rows],  # (N, 22, 3)
            "noise_seed": noise_seed,
        }


class SequenceDataset(Dataset):
    """Whole takes, one item each, for the protocol's evaluation loop."""

    def __init__(self, sequences: list[SequenceFeatures]):
        self.sequences = sequences

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, index: int) -> SequenceFeatures:
        return self.sequences[index]

"""Checkpoints and run folders: which file a run folder runs, what a checkpoint file holds,
and the runs shipped under ``pretrained/``.

A run folder holds ``checkpoints/best.ckpt`` (HAD's val MPJPE) and ``checkpoints/last.ckpt``
(for resuming); a checkpoint is Lightning's dict, read with ``weights_only`` (tensors and
plain containers only). ``model.load_model`` turns one into a model to run; everything here
is plain ``torch.load`` and file checks.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import torch

from ..config import ConfigError
from ..data.config import RESOURCE_ROOT

BEST = "best.ckpt"  # the best validation so far (HAD's val MPJPE)
LAST = "last.ckpt"  # the newest, for resuming

#: ``load_pretrained("had_default")`` looks here (the checkout's ``pretrained/``, or the wheel's copy).
PRETRAINED_DIR = RESOURCE_ROOT / "pretrained"


def shipped_runs() -> list[str]:
    """The names of the runs shipped under ``pretrained/`` (``had_default``, ``agrol``, ...)."""
    return sorted(p.name for p in PRETRAINED_DIR.iterdir() if p.is_dir()) if PRETRAINED_DIR.is_dir() else []


def resolve_run(run: str | Path) -> Path:
    """What ``--run`` names -> its folder: a folder as it is, else a shipped run's name (``pretrained/``).
    Neither: a FileNotFoundError line naming the shipped runs."""
    path = Path(run)
    if path.is_dir():
        return path
    shipped = PRETRAINED_DIR / str(run)
    if path.name == str(run) and shipped.is_dir():  # a bare name, not a path that happens to be missing
        return shipped
    raise FileNotFoundError(f"no run folder {run} (nor a shipped run of that name; pretrained/ has: "
                            f"{', '.join(shipped_runs())})")


def find_checkpoint(run_dir: str | Path) -> Path:
    """A run folder's checkpoint to run: ``best.ckpt``, else ``last.ckpt``."""
    if not Path(run_dir).is_dir():
        raise FileNotFoundError(f"no run folder {run_dir}")
    ckpts = Path(run_dir) / "checkpoints"
    for name in (BEST, LAST):
        if (ckpts / name).exists():
            return ckpts / name
    raise FileNotFoundError(f"no best.ckpt or last.ckpt under {ckpts}")


def first_line(err: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _unreadable(checkpoint: Path, err: BaseException) -> str:
    """Why torch could not read ``checkpoint``, in words."""
    with open(checkpoint, "rb") as f:
        head = f.read(64)
    objects = "Weights only load failed" in str(err)
    if head.startswith(b"PK"):  # torch's zip format
        if not zipfile.is_zipfile(checkpoint):
            return f"truncated or damaged ({checkpoint.stat().st_size} bytes; its zip archive has no end)"
        if not objects:
            return f"a damaged archive ({first_line(err)})"
    elif not head.startswith(b"\x80"):  # not a pickle either
        try:
            head.decode("utf-8")
            return "it is a text file, not a PyTorch checkpoint"
        except UnicodeDecodeError:
            return f"not a PyTorch checkpoint (it starts with {head[:8]!r})"
    if objects:
        return "it holds Python objects beyond tensors and plain containers: not a had_lightning checkpoint"
    return f"not a PyTorch checkpoint ({first_line(err)})"


def read_checkpoint(checkpoint: str | Path) -> dict:
    """A Lightning checkpoint file of ours as a dict, or one ConfigError line saying what it is."""
    checkpoint = Path(checkpoint)
    if not checkpoint.exists():
        raise FileNotFoundError(f"no checkpoint at {checkpoint}")
    if checkpoint.is_dir():
        raise ConfigError(f"checkpoint {checkpoint} is a folder (pass its .ckpt file, or --run FOLDER)")
    if checkpoint.stat().st_size == 0:
        raise ConfigError(f"checkpoint {checkpoint} is empty (0 bytes)")
    try:
        ckpt = torch.load(str(checkpoint), map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - torch raises many types for a bad file
        raise ConfigError(f"checkpoint {checkpoint} is unreadable: {_unreadable(checkpoint, err)}") from None
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ConfigError(f"checkpoint {checkpoint} is not a Lightning checkpoint (no state_dict)")
    hparams = ckpt.get("hyper_parameters")
    if not isinstance(hparams, dict) or not isinstance(hparams.get("config"), dict):
        what = "no hyper-parameters" if not hparams else f"hyper-parameters without a had_lightning config " \
                                                         f"(keys: {', '.join(sorted(map(str, hparams))[:6])})"
        raise ConfigError(f"checkpoint {checkpoint} has {what}: it was not written by `had_lightning fit`")
    return ckpt

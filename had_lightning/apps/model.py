"""The trained model the apps run, and the body its 6D output makes.

Below both the take-level flow (``reconstruct``) and the causal reconstructor
(``online``): each imports from here, neither from the other's side of it.
"""

from __future__ import annotations

from pathlib import Path

import torch

from ..evaluation.loop import head_aligned_positions
from ..geometry import NUM_JOINTS, ROT6D_DIM, Joint, rot6d_to_matrix

#: ``load_pretrained("had_default")`` looks here (the repository's ``pretrained/``).
PRETRAINED_DIR = Path(__file__).resolve().parents[2] / "pretrained"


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


def load_trained(run: str | Path | None = None, ckpt: str | Path | None = None, steps: int | None = None):
    """The trained MotionModule of a run folder (best.ckpt, else last.ckpt) or a checkpoint, in eval mode.

    ``steps``: sample with R = steps instead of the run's ``sampler.steps`` (fewer is faster;
    AGRoL keeps its own 5). Everything here reads the sampler from ``module.cfg``.
    """
    from dataclasses import replace

    from ..training.run import find_checkpoint, load_module

    if steps is not None and steps < 1:
        raise ValueError(f"--steps must be at least 1, got {steps}")
    module = load_module(Path(ckpt) if ckpt else find_checkpoint(resolve_run(run)))
    if steps is not None:
        module.cfg.sampler = replace(module.cfg.sampler, steps=steps)
    return module.eval()


def load_pretrained(name_or_path: str | Path, steps: int | None = None):
    """A model by name (a folder under ``pretrained/``, e.g. ``"had_default"``), a run folder
    or a ``.ckpt`` file -> the trained module, in eval mode (see :func:`load_trained`)."""
    path = Path(name_or_path)
    if path.suffix == ".ckpt":
        return load_trained(ckpt=path, steps=steps)
    if path.is_dir() or (PRETRAINED_DIR / str(name_or_path)).is_dir():
        return load_trained(run=resolve_run(name_or_path), steps=steps)
    raise FileNotFoundError(f"{name_or_path}: not a run folder, a .ckpt, nor a shipped model (pretrained/: "
                            f"{shipped_runs()})")


def default_method(module) -> str:
    """HAD for the HAN pair, else the module's only network."""
    return module.method_names(ablations=False)[0]


def check_method(module, method: str | None) -> str:
    """``method`` (default :func:`default_method`) if the module has it, else a ValueError."""
    method = method or default_method(module)
    if method not in module.method_names():
        raise ValueError(f"method {method!r} is not in this run; it has {module.method_names()}")
    return method


def pose_from_rot6d(rot6d: torch.Tensor, offsets: torch.Tensor, head: torch.Tensor
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(T, 132) predicted 6D, (22, 3) skeleton, (T, 3) tracked head -> local rotations (T, 22, 3, 3),
    root translation (T, 3) and world positions (T, 22, 3) with the head on ``head``."""
    joint6d = rot6d.to(offsets).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (T, 22, 6)
    positions = head_aligned_positions(joint6d, offsets, head.to(offsets))
    return rot6d_to_matrix(joint6d), positions[:, Joint.pelvis] - offsets[Joint.pelvis], positions

"""The trained model the apps run, and the body its 6D output makes.

Below both the take-level flow (``reconstruct``) and the causal reconstructor
(``online``): each imports from here, neither from the other's side of it.
"""

from __future__ import annotations

from pathlib import Path

import torch

from ..evaluation.loop import head_aligned_positions
from ..geometry import NUM_JOINTS, ROT6D_DIM, Joint, forward_kinematics, rot6d_to_matrix
from ..geometry.arm_ik import solve_arms
from ..inference.checkpoints import PRETRAINED_DIR, find_checkpoint, resolve_run, shipped_runs


def load_trained(run: str | Path | None = None, ckpt: str | Path | None = None, steps: int | None = None):
    """The trained model (``inference.TrainedModel``) of a run folder (best.ckpt, else last.ckpt)
    or a checkpoint, in eval mode.

    ``steps``: sample with R = steps instead of the run's ``sampler.steps`` (fewer is faster;
    AGRoL keeps its own 5). Everything here reads the sampler from ``module.cfg``.
    """
    from dataclasses import replace

    from ..inference.model import load_model

    if steps is not None and steps < 1:
        raise ValueError(f"--steps must be at least 1, got {steps}")
    module = load_model(Path(ckpt) if ckpt else find_checkpoint(resolve_run(run)))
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


def pose_from_rot6d(rot6d: torch.Tensor, offsets: torch.Tensor, head: torch.Tensor,
                    hands: tuple[torch.Tensor, torch.Tensor] | None = None
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(T, 132) predicted 6D, (22, 3) skeleton, (T, 3) tracked head -> local rotations (T, 22, 3, 3),
    root translation (T, 3) and world positions (T, 22, 3) with the head on ``head``.

    ``hands``: the hand trackers' positions (T, 2, 3) and orientations (T, 2, 3, 3), left then
    right, to put each wrist on its tracker by the arm IK (``geometry.arm_ik``; the ``--arm-ik``
    switch); None: the network's pose as it is."""
    joint6d = rot6d.to(offsets).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (T, 22, 6)
    positions = head_aligned_positions(joint6d, offsets, head.to(offsets))
    local, root = rot6d_to_matrix(joint6d), positions[:, Joint.pelvis] - offsets[Joint.pelvis]
    if hands is not None:
        local = solve_arms(local, offsets, root, hands[0].to(offsets), hands[1].to(offsets))
        positions = forward_kinematics(local, offsets, root).positions
    return local, root, positions

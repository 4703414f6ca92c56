"""What does the arm IK add per pose? ``geometry.solve_arms`` (``reconstruct --arm-ik``,
``eval.arm_ik``) on one thread, over a 196-frame batch and over a single frame (the online case).

The input is a plausible stand-in: random small joint rotations on a random skeleton, each
wrist target the posed wrist moved by a few centimetres (so the IK bends each arm), the
tracker orientations given; the closed-form solve does the same work whatever the values.
"""

from __future__ import annotations

import torch

from ...geometry import forward_kinematics, rot6d_to_matrix
from ...geometry.arm_ik import solve_arms
from ...geometry.skeleton import HANDS, NUM_JOINTS
from ...threads import torch_threads
from ..tools.timing import interleaved


def arm_ik_inputs(frames: int, seed: int = 0) -> tuple[torch.Tensor, ...]:
    """(local rotations (T, 22, 3, 3), offsets (22, 3), root (T, 3), wrist targets (T, 2, 3),
    wrist orientations (T, 2, 3, 3)) for ``solve_arms``."""
    g = torch.Generator().manual_seed(seed)
    identity6d = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    rotations = rot6d_to_matrix(identity6d + 0.3 * torch.randn(frames, NUM_JOINTS, 6, generator=g))
    offsets = 0.15 * torch.randn(NUM_JOINTS, 3, generator=g)
    root = torch.randn(frames, 3, generator=g)
    posed = forward_kinematics(rotations, offsets, root)
    targets = posed.positions[:, list(HANDS)] + 0.05 * torch.randn(frames, 2, 3, generator=g)
    return rotations, offsets, root, targets, posed.rotations[:, list(HANDS)]


def arm_ik_cost(rounds: int = 5, batch: int = 196) -> dict[str, float]:
    """{"us_per_pose_batch196": µs per pose of one ``batch``-frame solve, "ms_single_frame": ms of
    one single-frame solve}, medians of ``rounds`` interleaved calls on one thread."""
    many, one = arm_ik_inputs(batch), arm_ik_inputs(1, seed=1)
    with torch_threads(1), torch.inference_mode():
        t = interleaved({"batch": lambda: solve_arms(*many), "single": lambda: solve_arms(*one)}, rounds=rounds, warmup=2)
    return {f"us_per_pose_batch{batch}": t["batch"].median / batch * 1e6, "ms_single_frame": t["single"].median * 1e3}

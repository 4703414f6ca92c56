"""Write a 22-joint take as BVH, the format Blender, MotionBuilder and Maya import.

The file holds the model's skeleton (``JOINT_NAMES``, the rest offsets in metres, an End
Site past each leaf), the root with 6 channels (``Xposition Yposition Zposition Zrotation
Xrotation Yrotation``) and every other joint with 3 (``Zrotation Xrotation Yrotation``:
R = Rz · Rx · Ry, degrees), at ``Frame Time`` 1/60 s.

The world is written Y-up, as BVH importers assume (Blender's turns Y-up into its Z-up
itself): the model's Z-up root orientation and translation are turned back by
``Y_UP_TO_Z_UP``ᵀ, exactly undoing what ``data.retarget`` does when it reads a BVH; the
body frame is untouched (SMPL's Y-up rest). Lengths are metres, so Blender's importer at
scale 1.0 gives a body of the right size. ``data.bvh.read_bvh`` with the ``amass``
mapping (the identity on ``JOINT_NAMES``, which ``detect_mapping`` picks by itself) reads
the file back to the same joint positions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..data.retarget import Y_UP_TO_Z_UP
from ..geometry import JOINT_NAMES, NUM_JOINTS, PARENTS
from ..geometry.skeleton import Joint

ROOT_CHANNELS = "Xposition Yposition Zposition Zrotation Xrotation Yrotation"
JOINT_CHANNELS = "Zrotation Xrotation Yrotation"
#: An End Site continues its leaf's bone by this share of the bone (the head by a fixed
#: length up), so Blender draws a bone for every leaf joint.
END_SITE_SHARE = 0.5
HEAD_END_SITE = (0.0, 0.15, 0.0)  # metres above the head joint in the rest pose (top of the skull)


def matrix_to_euler_zxy(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3) degrees (z, x, y) with R = Rz(z) · Rx(x) · Ry(y).

    R = Rz Rx Ry has R[2, 1] = sin x, R[0, 1] = -sin z cos x, R[1, 1] = cos z cos x,
    R[2, 0] = -cos x sin y, R[2, 2] = cos x cos y. At |cos x| ~ 0 (gimbal lock) only z + y
    or z - y is defined: y is set to 0 and z read from R[1, 0], R[0, 0].
    """
    sx = matrix[..., 2, 1].clamp(-1.0, 1.0)
    x = torch.asin(sx)
    z = torch.atan2(-matrix[..., 0, 1], matrix[..., 1, 1])
    y = torch.atan2(-matrix[..., 2, 0], matrix[..., 2, 2])
    locked = torch.sqrt(matrix[..., 0, 1] ** 2 + matrix[..., 1, 1] ** 2) < 1e-9
    z = torch.where(locked, torch.atan2(matrix[..., 1, 0], matrix[..., 0, 0]), z)
    y = torch.where(locked, torch.zeros_like(y), y)
    return torch.rad2deg(torch.stack([z, x, y], dim=-1))


def _children(joint: int) -> list[int]:
    return [c for c, p in enumerate(PARENTS) if p == joint]


def _end_site(joint: int, offsets: np.ndarray) -> np.ndarray:
    if joint == Joint.head:
        return np.asarray(HEAD_END_SITE)
    return END_SITE_SHARE * offsets[joint]


def hierarchy_text(offsets: np.ndarray) -> str:
    """The HIERARCHY section for (22, 3) rest offsets in metres (body frame)."""
    lines = ["HIERARCHY"]

    def block(joint: int, depth: int) -> None:
        pad = "\t" * depth
        kind = "ROOT" if PARENTS[joint] < 0 else "JOINT"
        lines.append(f"{pad}{kind} {JOINT_NAMES[joint]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET " + " ".join(f"{v:.6f}" for v in offsets[joint]))
        channels = ROOT_CHANNELS if PARENTS[joint] < 0 else JOINT_CHANNELS
        lines.append(f"{pad}\tCHANNELS {len(channels.split())} {channels}")
        children = _children(joint)
        for child in children:
            block(child, depth + 1)
        if not children:
            lines.append(f"{pad}\tEnd Site")
            lines.append(f"{pad}\t{{")
            lines.append(f"{pad}\t\tOFFSET " + " ".join(f"{v:.6f}" for v in _end_site(joint, offsets)))
            lines.append(f"{pad}\t}}")
        lines.append(f"{pad}}}")

    block(0, 0)
    return "\n".join(lines)


def joint_order() -> list[int]:
    """Joints in the depth-first order the HIERARCHY (and so each MOTION row) lists them."""
    order: list[int] = []

    def visit(joint: int) -> None:
        order.append(joint)
        for child in _children(joint):
            visit(child)

    visit(0)
    return order


def motion_rows(local_rotations: torch.Tensor, root_translation: torch.Tensor, offsets: torch.Tensor) -> np.ndarray:
    """The MOTION rows (T, 3 + 66) of frames: local_rotations (T, 22, 3, 3) with joint 0 the
    global root orientation in the model's Z-up world, root_translation (T, 3) metres (FK
    root = offsets[0] + it), offsets (22, 3) metres."""
    if local_rotations.shape[-3:] != (NUM_JOINTS, 3, 3) or root_translation.shape != (local_rotations.shape[0], 3):
        raise ValueError(f"rotations {tuple(local_rotations.shape)}, translation {tuple(root_translation.shape)} "
                         "are not (T, 22, 3, 3), (T, 3)")
    to_y_up = torch.from_numpy(Y_UP_TO_Z_UP).to(local_rotations).T  # the inverse of data.retarget's turn
    rotations = local_rotations.clone()
    rotations[:, 0] = to_y_up @ rotations[:, 0]
    # The reader takes OFFSET + channels as the root's world position: write the Y-up one.
    root_rest = offsets[0].to(local_rotations)
    translation = (root_rest + root_translation.to(local_rotations)) @ to_y_up.T - root_rest  # (T, 3)
    euler = matrix_to_euler_zxy(rotations)[:, joint_order()]  # (T, 22, 3) in file order
    return torch.cat([translation, euler.flatten(1)], dim=1).cpu().numpy()


class BvhWriter:
    """A BVH written as the frames come: ``header`` once (the frame count is known up front),
    then ``write`` per chunk of frames. ``file``: an open text file."""

    def __init__(self, file, offsets: torch.Tensor, frames: int, fps: float = 60.0):
        self.file, self.offsets, self.frames, self.written = file, offsets, frames, 0
        file.write(hierarchy_text(offsets.detach().cpu().double().numpy()) + "\n")
        file.write(f"MOTION\nFrames: {frames}\nFrame Time: {1.0 / fps:.7f}\n")

    def write(self, local_rotations: torch.Tensor, root_translation: torch.Tensor) -> None:
        np.savetxt(self.file, motion_rows(local_rotations, root_translation, self.offsets), fmt="%.6f")
        self.written += local_rotations.shape[0]

    def close(self) -> None:
        if self.written != self.frames:
            raise ValueError(f"BVH promised {self.frames} frames, got {self.written}")


def write_bvh(path: str | Path, local_rotations: torch.Tensor, root_translation: torch.Tensor, offsets: torch.Tensor,
              fps: float = 60.0) -> Path:
    """Write a whole take (shapes as :func:`motion_rows`). Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        writer = BvhWriter(f, offsets, int(local_rotations.shape[0]), fps)
        writer.write(local_rotations, root_translation)
        writer.close()
    return path


def is_our_bvh(path: str | Path) -> bool:
    """Whether a BVH file has exactly the hierarchy this module writes (by joint names, in order)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = [next(f, "") for _ in range(400)]
    except OSError:
        return False
    names = [line.split()[1] for line in head if line.strip().split()[:1] in (["ROOT"], ["JOINT"])]
    return head[:1] == ["HIERARCHY\n"] and names == [JOINT_NAMES[j] for j in joint_order()]

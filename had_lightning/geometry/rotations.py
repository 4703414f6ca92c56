"""Rotation representations: 6D, matrix, axis-angle, quaternion, Euler.

All functions accept any leading batch dimensions and keep dtype and device.
Conventions:

* 6D is the first two *columns* of the rotation matrix, concatenated:
  ``rot6d = (R[:, 0], R[:, 1])`` (protocol.md, "Input").
* Quaternions are ``(x, y, z, w)`` (roma's order), unit norm.
* Axis-angle (rotation vector) is ``angle * axis``.

Where roma does the job we call it (it is tested for tiny angles and batch dims); the
two 6D maps are written here because roma has no 6D type and the protocol fixes which
half of the matrix the 6 numbers are.
"""

from __future__ import annotations

import roma
import torch


def matrix_to_rot6d(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrices -> (..., 6): first column, then second column."""
    return torch.cat([matrix[..., :, 0], matrix[..., :, 1]], dim=-1)


def rot6d_to_matrix(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (Zhou et al. 2019); always a rotation."""
    two_columns = torch.stack([rot6d[..., 0:3], rot6d[..., 3:6]], dim=-1)  # (..., 3, 2)
    return roma.special_gramschmidt(two_columns)


def mean_rot6d(rot6d: torch.Tensor, dim: int = 0) -> torch.Tensor:
    """(..., K, ..., 6) -> (..., 6): the mean of K 6D vectors along ``dim``, made a rotation
    again (Gram-Schmidt, as :func:`rot6d_to_matrix`, then :func:`matrix_to_rot6d`)."""
    return matrix_to_rot6d(rot6d_to_matrix(rot6d.mean(dim=dim)))


def rot6d_to_matrix_unnormalised(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) as columns ``a, b, a x b`` with no re-orthonormalisation.

    This is the conversion the reference code applies before MPJRE (protocol.md,
    "Metrics"); it is *not* a rotation unless the input already was one. Use it only to
    match published MPJRE numbers.
    """
    a, b = rot6d[..., 0:3], rot6d[..., 3:6]
    return torch.stack([a, b, torch.linalg.cross(a, b, dim=-1)], dim=-1)


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3) rotation vectors, angle in [0, pi]."""
    return roma.rotmat_to_rotvec(matrix)


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) rotation vectors -> (..., 3, 3); exact and differentiable at zero."""
    return roma.rotvec_to_rotmat(axis_angle)


def matrix_to_quaternion(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 4) unit quaternions (x, y, z, w)."""
    return roma.rotmat_to_unitquat(matrix)


def quaternion_to_matrix(quaternion: torch.Tensor) -> torch.Tensor:
    """(..., 4) quaternions (x, y, z, w), normalised first -> (..., 3, 3)."""
    return roma.unitquat_to_rotmat(roma.quat_normalize(quaternion))


def axis_angle_to_rot6d(axis_angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 6)."""
    return matrix_to_rot6d(axis_angle_to_matrix(axis_angle))


def rot6d_to_axis_angle(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3) through the Gram-Schmidt matrix."""
    return matrix_to_axis_angle(rot6d_to_matrix(rot6d))


def euler_to_matrix(angles: torch.Tensor, order: str, degrees: bool = True) -> torch.Tensor:
    """(..., k) Euler angles -> (..., 3, 3) for an *intrinsic* axis order like ``"ZXY"``.

    ``R = R_order[0](a0) @ R_order[1](a1) @ ...``: the first listed axis is outermost,
    which is how BVH channel lists compose. (ASF/AMC strings compose the other way
    round, first listed applied first; ``data.asfamc`` reverses them.)
    """
    order = order.upper()
    if len(order) != angles.shape[-1]:
        raise ValueError(f"Euler order {order!r} has {len(order)} axes, angles have {angles.shape[-1]}")
    if degrees:
        angles = torch.deg2rad(angles)
    result = torch.eye(3, dtype=angles.dtype, device=angles.device).expand(*angles.shape[:-1], 3, 3)
    for k, axis in enumerate(order):
        result = result @ _axis_rotation(angles[..., k], axis)
    return result


def _axis_rotation(angle: torch.Tensor, axis: str) -> torch.Tensor:
    """(...,) angles in radians -> (..., 3, 3) rotation about one coordinate axis."""
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(angle), torch.zeros_like(angle)
    rows = {
        "X": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "Y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "Z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis]
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def geodesic_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) x 2 -> (...,) the angle in radians of the rotation taking a to b."""
    return roma.rotmat_geodesic_distance(a, b)


def slerp_matrix(a: torch.Tensor, b: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Spherical interpolation between (..., 3, 3) rotations; ``weight`` (...,) in [0, 1]."""
    qa, qb = matrix_to_quaternion(a), matrix_to_quaternion(b)
    # Take the short way round: q and -q are the same rotation.
    qb = torch.where((qa * qb).sum(-1, keepdim=True) < 0, -qb, qb)
    dot = (qa * qb).sum(-1).clamp(-1.0, 1.0)
    theta = torch.acos(dot)
    sin_theta = torch.sin(theta)
    w = weight
    small = sin_theta < 1e-6
    safe = torch.where(small, torch.ones_like(sin_theta), sin_theta)
    wa = torch.where(small, 1 - w, torch.sin((1 - w) * theta) / safe)
    wb = torch.where(small, w, torch.sin(w * theta) / safe)
    q = wa[..., None] * qa + wb[..., None] * qb
    return quaternion_to_matrix(q)


def heading_rotation(matrix: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3, 3): the rotation about world Z (up) that best matches ``matrix``.

    The heading is read from where the rotated body-frame forward axis (+Z of the
    SMPL body frame, see ``data/``) points in the ground plane.
    """
    forward = matrix[..., :, 2]  # body +Z axis in the world
    yaw = torch.atan2(forward[..., 1], forward[..., 0])
    c, s = torch.cos(yaw), torch.sin(yaw)
    zero, one = torch.zeros_like(yaw), torch.ones_like(yaw)
    return torch.stack(
        [torch.stack([c, -s, zero], -1), torch.stack([s, c, zero], -1), torch.stack([zero, zero, one], -1)],
        dim=-2,
    )

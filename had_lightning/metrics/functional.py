"""The protocol's metrics as pure functions: one per metric, one value per sequence.

Every function takes one sequence, ``(T, 22, C)``, or a batch of equal-length
sequences, ``(..., T, 22, C)``, and returns the per-sequence mean over frames and
joints, shape ``(...)``, in the unit its docstring names. With ``sum_count=True`` it
returns a :class:`SumCount` instead (the sum over frames and joints and how many terms
it has), which is what a frame-pooled accumulator needs.

The definitions are the protocol's (``shared/reference/protocol.md``, "Evaluation"),
read from AGRoL's ``utils/metrics.py``:

* positions are world-frame metres, already head-aligned; errors are Euclidean
  distances, reported in cm (velocity error in cm/s);
* velocities are ``(p(t) - p(t-1)) * fps``; jitter is the norm of the third difference
  ``(p(t+3) - 3 p(t+2) + 3 p(t+1) - p(t)) * fps**3``, reported in 10^2 m/s^3;
* MPJRE is *not* an angle: it is the mean absolute difference of axis-angle
  components, each wrapped into [-pi, pi], over joints 1..21, in degrees. The 6D is
  turned into a matrix without re-orthonormalising (columns ``a, b, a x b``) and that
  matrix into axis-angle by :func:`reference_matrix_to_axis_angle` (see there).

Sequences too short for a finite difference (T < 2 for MPJVE, T < 4 for jitter) give
NaN, as the mean of nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import torch

from ..geometry.rotations import (
    geodesic_angle,
    matrix_to_axis_angle,
    rot6d_to_matrix,
    rot6d_to_matrix_unnormalised,
)
from ..geometry.skeleton import HANDS, LOWER_BODY, NUM_JOINTS, ROOT, ROT6D_DIM, UPPER_BODY

# --- Joint sets and units -------------------------------------------------------------

ALL_JOINTS: tuple[int, ...] = tuple(range(NUM_JOINTS))
#: MPJRE's joints: every joint but the root (the root orientation is excluded).
NON_ROOT_JOINTS: tuple[int, ...] = tuple(j for j in ALL_JOINTS if j not in ROOT)

CM_PER_M: float = 100.0
DEG_PER_RAD: float = 180.0 / math.pi
#: Jitter is reported in units of 10^2 m/s^3.
JITTER_SCALE: float = 100.0
DEFAULT_FPS: float = 60.0

# --- Keys, in the order of the paper's Table 1, then the GT jitter -------------------

METRIC_KEYS: tuple[str, ...] = (
    "mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe",
    "jitter", "upper_jitter", "lower_jitter", "gt_jitter",
)
#: The ten columns of Table 1 (the GT jitter is its "GT" row, not a column).
TABLE1_KEYS: tuple[str, ...] = METRIC_KEYS[:-1]


@dataclass(frozen=True)
class MetricInfo:
    """How a metric key is shown in a table."""

    name: str  # the paper's column header
    unit: str


METRIC_INFO: dict[str, MetricInfo] = {
    "mpjre": MetricInfo("MPJRE", "deg"),
    "mpjpe": MetricInfo("MPJPE", "cm"),
    "mpjve": MetricInfo("MPJVE", "cm/s"),
    "hand_pe": MetricInfo("Hand PE", "cm"),
    "upper_pe": MetricInfo("Upper PE", "cm"),
    "lower_pe": MetricInfo("Lower PE", "cm"),
    "root_pe": MetricInfo("Root PE", "cm"),
    "jitter": MetricInfo("Jitter", "10² m/s³"),
    "upper_jitter": MetricInfo("Upper Jitter", "10² m/s³"),
    "lower_jitter": MetricInfo("Lower Jitter", "10² m/s³"),
    "gt_jitter": MetricInfo("GT Jitter", "10² m/s³"),
}
assert tuple(METRIC_INFO) == METRIC_KEYS


class Rot6dConversion(str, Enum):
    """How protocol 6D becomes a rotation inside a metric or before FK."""

    # Columns a, b, a x b, no re-orthonormalisation, then the reference axis-angle
    # (AGRoL's sixd2matrot + human_body_prior's matrot2aa): the protocol's MPJRE.
    reference = "reference"
    # Gram-Schmidt (geometry.rot6d_to_matrix): always a proper rotation.
    gram_schmidt = "gram_schmidt"


@dataclass(frozen=True)
class SumCount:
    """Per-sequence sum of the error terms (...,) and the number of terms per sequence."""

    total: torch.Tensor
    count: int

    def mean(self) -> torch.Tensor:
        return self.total / self.count


#: A per-sequence mean (...), or its SumCount when asked for one.
MetricValue = torch.Tensor | SumCount


def _reduce(errors: torch.Tensor, event_dims: int, sum_count: bool) -> MetricValue:
    """Mean (or sum and count) over the last ``event_dims`` dims (frames, joints, ...)."""
    dims = tuple(range(-event_dims, 0))
    if sum_count:
        return SumCount(total=errors.sum(dim=dims), count=math.prod(errors.shape[-event_dims:]))
    return errors.mean(dim=dims)


# --- Rotations ------------------------------------------------------------------------


def reference_matrix_to_axis_angle(matrix: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """(..., 3, 3) any 3x3 matrix -> (..., 3) axis-angle, exactly as the reference code.

    The published MPJRE numbers come from AGRoL's ``sixd2aa``: human_body_prior's
    ``matrot2aa``, i.e. torchgeometry's ``rotation_matrix_to_quaternion`` followed by
    ``quaternion_to_angle_axis``, applied to the *raw* matrix ``[a, b, a x b]``. For a
    rotation every method agrees; for a non-rotation the answer depends on which of
    Shepperd's four quaternion candidates is used, and torchgeometry picks it by a fixed
    rule (``R22 < eps``, then ``R00 > R11`` or ``R00 < -R11``), not by the largest
    diagonal as roma (Markley), scipy and pytorch3d do. So ``roma.rotmat_to_rotvec``
    gives other numbers on raw network output; this is an independent transcription of
    torchgeometry's rule. The quaternion is then read as the shortest arc: angle in
    [0, pi], ``2 atan2(|v|, w)`` along ``v`` (scale-free, so the non-unit candidate
    needs no normalising).
    """
    m = matrix
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # Shepperd's candidates (w, x, y, z), each proportional to q; the named entry is 4 q_i^2.
    q_x = torch.stack([m21 - m12, 1 + m00 - m11 - m22, m01 + m10, m02 + m20], dim=-1)
    q_y = torch.stack([m02 - m20, m01 + m10, 1 - m00 + m11 - m22, m12 + m21], dim=-1)
    q_z = torch.stack([m10 - m01, m02 + m20, m12 + m21, 1 - m00 - m11 + m22], dim=-1)
    q_w = torch.stack([1 + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01], dim=-1)
    # torchgeometry's choice; every chosen candidate has its named entry > 1 - eps > 0.
    low_z = (m22 < eps)[..., None]
    q = torch.where(
        low_z,
        torch.where((m00 > m11)[..., None], q_x, q_y),
        torch.where((m00 < -m11)[..., None], q_z, q_w),
    )  # (..., 4) w, x, y, z
    q = q / torch.linalg.vector_norm(q, dim=-1, keepdim=True)
    q = torch.where(q[..., :1] < 0, -q, q)  # shortest arc: w >= 0
    w, v = q[..., 0], q[..., 1:]
    sin_half = torch.linalg.vector_norm(v, dim=-1)
    angle = 2.0 * torch.atan2(sin_half, w)
    nonzero = sin_half > 0
    scale = torch.where(nonzero, angle / torch.where(nonzero, sin_half, torch.ones_like(sin_half)), 2.0)
    return v * scale[..., None]


def rot6d_to_axis_angle_reference(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 6) protocol 6D -> (..., 3) axis-angle the way MPJRE's reference code does."""
    return reference_matrix_to_axis_angle(rot6d_to_matrix_unnormalised(rot6d))


def _axis_angle(rot6d: torch.Tensor, conversion: Rot6dConversion) -> torch.Tensor:
    if Rot6dConversion(conversion) is Rot6dConversion.reference:
        return rot6d_to_axis_angle_reference(rot6d)
    return matrix_to_axis_angle(rot6d_to_matrix(rot6d))


def mpjre(
    pred_rot6d: torch.Tensor,
    gt_rot6d: torch.Tensor,
    *,
    joints: tuple[int, ...] = NON_ROOT_JOINTS,
    conversion: Rot6dConversion = Rot6dConversion.reference,
    sum_count: bool = False,
) -> MetricValue:
    """Mean per-joint rotation error in **degrees** (protocol MPJRE, not an angle).

    pred_rot6d, gt_rot6d: (..., T, 22, 6) local rotations (joint 0 = root orientation).
    Returns (...): mean over frames, ``joints`` (default 1..21) and the 3 axis-angle
    components of ``|wrap(aa_gt - aa_pred)|``, wrap into [-pi, pi] as AGRoL does
    (``d > pi -> d - 2 pi``, ``d < -pi -> d + 2 pi``), times 180/pi.
    """
    pred = _axis_angle(pred_rot6d[..., list(joints), :], conversion)  # (..., T, J, 3) rad
    gt = _axis_angle(gt_rot6d[..., list(joints), :], conversion)
    diff = gt - pred
    diff = torch.where(diff > math.pi, diff - 2 * math.pi, diff)
    diff = torch.where(diff < -math.pi, diff + 2 * math.pi, diff)
    return _reduce(diff.abs() * DEG_PER_RAD, 3, sum_count)


def geodesic_rotation_error(
    pred_rot6d: torch.Tensor,
    gt_rot6d: torch.Tensor,
    *,
    joints: tuple[int, ...] = NON_ROOT_JOINTS,
    sum_count: bool = False,
) -> MetricValue:
    """Mean geodesic angle between local rotations in **degrees** (not the protocol's MPJRE).

    pred_rot6d, gt_rot6d: (..., T, 22, 6); both made rotations by Gram-Schmidt.
    Returns (...): mean over frames and ``joints`` (default 1..21, as MPJRE) of the
    angle of ``R_pred^T R_gt``, in [0, 180].
    """
    pred = rot6d_to_matrix(pred_rot6d[..., list(joints), :])  # (..., T, J, 3, 3)
    gt = rot6d_to_matrix(gt_rot6d[..., list(joints), :])
    return _reduce(geodesic_angle(pred, gt) * DEG_PER_RAD, 2, sum_count)


# --- Positions ------------------------------------------------------------------------


def position_error(
    pred_positions: torch.Tensor,
    gt_positions: torch.Tensor,
    *,
    joints: tuple[int, ...] = ALL_JOINTS,
    sum_count: bool = False,
) -> MetricValue:
    """Mean Euclidean joint position error in **cm** over frames and ``joints``.

    pred_positions, gt_positions: (..., T, 22, 3) metres, world frame. Returns (...).
    """
    error = gt_positions[..., list(joints), :] - pred_positions[..., list(joints), :]  # (..., T, J, 3) m
    distance = torch.linalg.vector_norm(error, dim=-1)
    return _reduce(distance * CM_PER_M, 2, sum_count)  # (..., T, J) -> (...)


def mpjpe(pred_positions: torch.Tensor, gt_positions: torch.Tensor, *, sum_count: bool = False) -> MetricValue:
    """MPJPE in **cm**: position error over all 22 joints. (..., T, 22, 3) x 2 -> (...)."""
    return position_error(pred_positions, gt_positions, joints=ALL_JOINTS, sum_count=sum_count)


def hand_pe(pred_positions: torch.Tensor, gt_positions: torch.Tensor, *, sum_count: bool = False) -> MetricValue:
    """Hand PE in **cm**: position error over ``HANDS`` (the wrists). (..., T, 22, 3) x 2 -> (...)."""
    return position_error(pred_positions, gt_positions, joints=HANDS, sum_count=sum_count)


def upper_pe(pred_positions: torch.Tensor, gt_positions: torch.Tensor, *, sum_count: bool = False) -> MetricValue:
    """Upper PE in **cm**: position error over ``UPPER_BODY``. (..., T, 22, 3) x 2 -> (...)."""
    return position_error(pred_positions, gt_positions, joints=UPPER_BODY, sum_count=sum_count)


def lower_pe(pred_positions: torch.Tensor, gt_positions: torch.Tensor, *, sum_count: bool = False) -> MetricValue:
    """Lower PE in **cm**: position error over ``LOWER_BODY`` (pelvis included). -> (...)."""
    return position_error(pred_positions, gt_positions, joints=LOWER_BODY, sum_count=sum_count)


def root_pe(pred_positions: torch.Tensor, gt_positions: torch.Tensor, *, sum_count: bool = False) -> MetricValue:
    """Root PE in **cm**: position error of ``ROOT`` (the pelvis). (..., T, 22, 3) x 2 -> (...)."""
    return position_error(pred_positions, gt_positions, joints=ROOT, sum_count=sum_count)


def mpjve(
    pred_positions: torch.Tensor,
    gt_positions: torch.Tensor,
    *,
    fps: float = DEFAULT_FPS,
    joints: tuple[int, ...] = ALL_JOINTS,
    sum_count: bool = False,
) -> MetricValue:
    """MPJVE in **cm/s**: mean distance between velocities ``(p(t) - p(t-1)) * fps``.

    pred_positions, gt_positions: (..., T, 22, 3) metres. Mean over the T - 1
    velocities and ``joints``. Returns (...).
    """
    pred_velocity = torch.diff(pred_positions[..., list(joints), :], dim=-3) * fps  # (..., T-1, J, 3) m/s
    gt_velocity = torch.diff(gt_positions[..., list(joints), :], dim=-3) * fps
    distance = torch.linalg.vector_norm(gt_velocity - pred_velocity, dim=-1)
    return _reduce(distance * CM_PER_M, 2, sum_count)


def jitter(
    positions: torch.Tensor,
    *,
    fps: float = DEFAULT_FPS,
    joints: tuple[int, ...] = ALL_JOINTS,
    sum_count: bool = False,
) -> MetricValue:
    """Jitter in **10^2 m/s^3** of one motion (pass the *predicted* positions).

    positions: (..., T, 22, 3) metres. Mean over the T - 3 frames and ``joints`` of
    ``|p(t+3) - 3 p(t+2) + 3 p(t+1) - p(t)| * fps**3 / 100``. Returns (...).
    """
    third = torch.diff(positions[..., list(joints), :], n=3, dim=-3) * fps**3  # (..., T-3, J, 3) m/s^3
    return _reduce(torch.linalg.vector_norm(third, dim=-1) / JITTER_SCALE, 2, sum_count)


def upper_jitter(positions: torch.Tensor, *, fps: float = DEFAULT_FPS, sum_count: bool = False) -> MetricValue:
    """Jitter in **10^2 m/s^3** over ``UPPER_BODY``. (..., T, 22, 3) -> (...)."""
    return jitter(positions, fps=fps, joints=UPPER_BODY, sum_count=sum_count)


def lower_jitter(positions: torch.Tensor, *, fps: float = DEFAULT_FPS, sum_count: bool = False) -> MetricValue:
    """Jitter in **10^2 m/s^3** over ``LOWER_BODY``. (..., T, 22, 3) -> (...)."""
    return jitter(positions, fps=fps, joints=LOWER_BODY, sum_count=sum_count)


def gt_jitter(gt_positions: torch.Tensor, *, fps: float = DEFAULT_FPS, sum_count: bool = False) -> MetricValue:
    """The ground truth's own jitter in **10^2 m/s^3** (Table 1's GT row). -> (...)."""
    return jitter(gt_positions, fps=fps, joints=ALL_JOINTS, sum_count=sum_count)


# --- All of them ----------------------------------------------------------------------


def as_joint_rot6d(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 132) or (..., 22, 6) -> (..., 22, 6)."""
    if rot6d.shape[-1] == NUM_JOINTS * ROT6D_DIM:
        return rot6d.unflatten(-1, (NUM_JOINTS, ROT6D_DIM))
    if rot6d.shape[-2:] != (NUM_JOINTS, ROT6D_DIM):
        raise ValueError(f"expected (..., 22, 6) or (..., 132) rotations, got {tuple(rot6d.shape)}")
    return rot6d


def protocol_metric_tensors(
    pred_positions: torch.Tensor,
    gt_positions: torch.Tensor,
    pred_rot6d: torch.Tensor,
    gt_rot6d: torch.Tensor,
    fps: float = DEFAULT_FPS,
) -> dict[str, torch.Tensor]:
    """Every key of ``METRIC_KEYS`` as a (...) tensor, for (..., T, 22, 3) positions.

    Rotations are (..., T, 22, 6) or (..., T, 132). See :func:`protocol_metrics`.
    """
    if pred_positions.shape != gt_positions.shape or pred_positions.shape[-2:] != (NUM_JOINTS, 3):
        raise ValueError(
            f"positions must be (..., T, 22, 3) and alike, got {tuple(pred_positions.shape)} "
            f"and {tuple(gt_positions.shape)}"
        )
    pred_rot6d, gt_rot6d = as_joint_rot6d(pred_rot6d), as_joint_rot6d(gt_rot6d)
    if pred_rot6d.shape[:-2] != pred_positions.shape[:-2] or gt_rot6d.shape != pred_rot6d.shape:
        raise ValueError("rotations and positions disagree in their leading (..., T) shape")
    return {
        "mpjre": mpjre(pred_rot6d, gt_rot6d),
        "mpjpe": mpjpe(pred_positions, gt_positions),
        "mpjve": mpjve(pred_positions, gt_positions, fps=fps),
        "hand_pe": hand_pe(pred_positions, gt_positions),
        "upper_pe": upper_pe(pred_positions, gt_positions),
        "lower_pe": lower_pe(pred_positions, gt_positions),
        "root_pe": root_pe(pred_positions, gt_positions),
        "jitter": jitter(pred_positions, fps=fps),
        "upper_jitter": upper_jitter(pred_positions, fps=fps),
        "lower_jitter": lower_jitter(pred_positions, fps=fps),
        "gt_jitter": gt_jitter(gt_positions, fps=fps),
    }


def protocol_metrics(
    pred_positions: torch.Tensor,
    gt_positions: torch.Tensor,
    pred_rot6d: torch.Tensor,
    gt_rot6d: torch.Tensor,
    fps: float = 60,
) -> dict[str, float]:
    """All protocol metrics of ONE sequence, in the paper's units.

    Args:
        pred_positions, gt_positions: (T, 22, 3) metres, world frame, the prediction
            already head-aligned.
        pred_rot6d, gt_rot6d: (T, 22, 6) (or (T, 132)) protocol 6D local rotations,
            joint 0 = global root orientation.
        fps: frame rate of the sequence (the protocol's is 60).

    Returns:
        ``{key: value}`` for ``METRIC_KEYS``: mpjre (deg); mpjpe, hand_pe, upper_pe,
        lower_pe, root_pe (cm); mpjve (cm/s); jitter, upper_jitter, lower_jitter (of
        the prediction) and gt_jitter (10^2 m/s^3).
    """
    if pred_positions.dim() != 3:
        raise ValueError(f"protocol_metrics takes one sequence (T, 22, 3), got {tuple(pred_positions.shape)}")
    values = protocol_metric_tensors(pred_positions, gt_positions, pred_rot6d, gt_rot6d, fps=fps)
    return {key: float(values[key]) for key in METRIC_KEYS}

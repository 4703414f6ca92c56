"""Is this a person wearing a headset? The checks that catch a take read the wrong way.

A tracking file's numbers carry no unit and no axis convention, so a file written in
centimetres, with ``w, x, y, z`` quaternions, or in the other world convention reads
without a fault and gives a body that is silently wrong. Two facts of any real take
tell them apart (checked on the take in the model's world, after any calibration):

* the hands stay within an arm's reach of the head, and the head within a few metres
  of the floor (``REACH_M``, ``MAX_HEAD_HEIGHT_M``): a take outside them is refused,
  naming the ``--unit`` that brings it inside;
* a headset's "up" (the head's body-frame +Y) points near world up most of the time
  (``UP_CONE_DEG``): when it does not, and reading the quaternions in the other order
  (``--quat-order``) or the world in the other convention (``--convention``) makes it
  do so, the take is refused naming that option. A take no reading makes upright is
  let through (a device mounted another way needs ``--calibration``, not a guess).
"""

from __future__ import annotations

import math
from enum import Enum

import numpy as np
import torch

from .device import MIN_QUATERNION_NORM, Calibration, Convention, TrackingError, to_model_world

#: Head-to-hand distance of a person (metres): the median over a take lies inside.
REACH_M: tuple[float, float] = (0.05, 1.5)
#: A head further than this from the world's floor plane (metres, |z|) is not a person's.
MAX_HEAD_HEIGHT_M = 3.0
#: A headset counts as upright in a frame when its up axis is within this of world up.
UP_CONE_DEG = 60.0
#: Refused when fewer frames than this share are upright and another reading makes
#: at least ``FIXED_UPRIGHT_SHARE`` of them upright.
MIN_UPRIGHT_SHARE = 0.5
FIXED_UPRIGHT_SHARE = 0.8
#: The checks look at this many frames at most, evenly spaced (they are medians and shares).
SAMPLE_FRAMES = 2000
#: Units a tracking file may be in (``--unit``): metres per unit.
TRACKING_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
_UNIT_WORDS = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches"}


class QuatOrder(str, Enum):
    """How a file orders each quaternion's four numbers."""

    xyzw = "xyzw"  # the tracking formats' own (Unity, ROS, scipy)
    wxyz = "wxyz"  # scalar first (Eigen's constructor, MuJoCo, many CSV exports)


def to_xyzw(quaternions: np.ndarray, order: QuatOrder | str) -> np.ndarray:
    """(..., 4) quaternions in ``order`` -> (..., 4) x, y, z, w."""
    return np.roll(quaternions, -1, axis=-1) if QuatOrder(order) is QuatOrder.wxyz else quaternions


def check_unit_name(unit: str | None) -> float:
    """Metres per unit of a tracking file's ``--unit`` (None: metres); ``ValueError`` for another name."""
    if unit is None:
        return 1.0
    if unit not in TRACKING_UNITS:
        raise ValueError(f"--unit {unit!r}: a tracking file's unit is one of {', '.join(TRACKING_UNITS)}")
    return TRACKING_UNITS[unit]


def _sample(frames: int) -> np.ndarray:
    return np.unique(np.linspace(0, frames - 1, min(frames, SAMPLE_FRAMES)).round().astype(np.int64))


def check_scale(positions: torch.Tensor, source: str, unit: str | None = None) -> None:
    """(T, 3, 3) model-world metres (head, hands): one TrackingError line if no person is that size."""
    pos = positions[_sample(positions.shape[0])].double().numpy()  # (S, 3, 3)
    reach = float(np.median(np.linalg.norm(pos[:, 1:] - pos[:, :1], axis=-1)))
    height = float(np.median(np.abs(pos[:, 0, 2])))
    low, high = REACH_M
    if low <= reach <= high and height <= MAX_HEAD_HEIGHT_M:
        return
    declared = unit or "m"
    seen = (f"the hands are a median {reach:.3g} m from the head and the head {height:.3g} m from the floor "
            f"as {_UNIT_WORDS[declared]}")
    scale = TRACKING_UNITS[declared]
    for name, metres in TRACKING_UNITS.items():
        factor = metres / scale
        if name != declared and low <= reach * factor <= high and height * factor <= MAX_HEAD_HEIGHT_M:
            raise TrackingError(source, f"{seen}: not a person; the positions look like {_UNIT_WORDS[name]}: "
                                f"pass --unit {name}")
    raise TrackingError(source, f"{seen}: not a person, in any of {', '.join(TRACKING_UNITS)}; "
                        "check the position columns")


def upright_share(rotations: torch.Tensor) -> float:
    """(T, 3, 3) head orientations (model world) -> share of frames whose up (+Y) is within ``UP_CONE_DEG`` of +Z."""
    up_z = rotations[..., 2, 1]  # world z of the body-frame +Y axis
    return float((up_z >= math.cos(math.radians(UP_CONE_DEG))).double().mean())


def check_orientation(positions: np.ndarray, quaternions: np.ndarray, head_rotations: torch.Tensor, source: str,
                      convention: Convention, order: QuatOrder, calibration: Calibration | None = None) -> None:
    """Refuse a take whose headset is upright only when read another way, naming that way.

    positions (T, 3, 3), quaternions (T, 3, 4) as given (metres, x y z w after ``order``;
    NaN where lost); head_rotations (T', 3, 3) what the head's became in the model's world.
    """
    share = upright_share(head_rotations[_sample(head_rotations.shape[0])])
    if share >= MIN_UPRIGHT_SHARE:
        return
    rows = _sample(quaternions.shape[0])
    pos, quats = positions[rows, 0], quaternions[rows, 0]  # (S, 3), (S, 4) the head
    norms = np.linalg.norm(np.nan_to_num(quats), axis=-1)
    good = np.isfinite(pos).all(-1) & np.isfinite(quats).all(-1) & (norms > MIN_QUATERNION_NORM)  # not lost
    if not good.any():
        return
    pos = torch.from_numpy(np.ascontiguousarray(pos[good]))
    quats = quats[good] / norms[good, None]
    other = Convention.unity if Convention(convention) is Convention.amass else Convention.amass
    other_order = QuatOrder.wxyz if QuatOrder(order) is QuatOrder.xyzw else QuatOrder.xyzw
    # As the file was written in ``other_order``: undo this reading, apply that one.
    reordered = to_xyzw(np.roll(quats, 1, axis=-1) if QuatOrder(order) is QuatOrder.wxyz else quats, other_order)
    readings = {f"--quat-order {other_order.value}": (reordered, convention),
                f"--convention {other.value}": (quats, other),
                f"--quat-order {other_order.value} --convention {other.value}": (reordered, other)}
    best, best_share = None, 0.0
    for fix, (q, conv) in readings.items():
        p, r = to_model_world(pos, torch.from_numpy(np.ascontiguousarray(q)), conv)  # (S, 3), (S, 3, 3)
        if calibration is not None:
            p, r = calibration.apply(p[:, None].expand(-1, 3, -1), r[:, None].expand(-1, 3, -1, -1))
            r = r[:, 0]
        fixed = upright_share(r)
        if fixed > best_share:
            best, best_share = fix, fixed
    if best is not None and best_share >= FIXED_UPRIGHT_SHARE:
        raise TrackingError(source, f"the headset's up axis is within {UP_CONE_DEG:g} deg of world up in only "
                            f"{share:.0%} of the frames ({best_share:.0%} when read with {best}): the quaternion "
                            f"order or the axis convention is not the file's; pass {best}")


def check_body(tracking, positions: np.ndarray, quaternions: np.ndarray, convention: Convention | str,
               order: QuatOrder | str, calibration: Calibration | None = None, unit: str | None = None) -> None:
    """Both checks on a prepared ``tracking_io.Tracking`` and the numbers it came from (module doc)."""
    check_orientation(positions, quaternions, tracking.rotations[:, 0], tracking.source, Convention(convention),
                      QuatOrder(order), calibration)
    check_scale(tracking.positions, tracking.source, unit)

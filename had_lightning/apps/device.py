"""Device poses -> joint poses: the coordinate conventions and the per-tracker calibration.

The model reads, per tracker, the world position of a joint (head, left wrist, right
wrist) and that joint's global orientation, a joint's frame being SMPL's body frame (in
the rest T-pose: +Y up, +X the body's left, +Z forward), in a Z-up right-handed world
(AMASS, protocol.md). A device reports something else twice over: its world's axes
(:class:`Convention`) and its own axes and mounting (:class:`Calibration`).

* ``amass``: Z-up, right-handed, the model's own world: numbers are used as they are;
* ``unity``: Y-up, left-handed (x right, y up, z forward), and a device's local axes as a
  Unity camera's (x right, y up, z forward). With M = [[1,0,0],[0,0,1],[0,1,0]] (swap y, z):
  position ``p = (x, z, y)``; the same rotation in the right-handed axes is
  ``M R(q) M``, whose quaternion is ``(-qx, -qz, -qy, qw)``; then the body frame
  ``R = M R(q) M C`` with ``C = [[-1,0,0],[0,0,1],[0,1,0]]`` (SMPL's left, up, forward are
  the device's -x, y, z). :func:`to_unity` is the exact inverse.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import torch

from ..geometry import TRACKER_NAMES, matrix_to_quaternion, quaternion_to_matrix

NUM_TRACKERS = len(TRACKER_NAMES)
#: A quaternion shorter than this carries no orientation: the sample counts as lost.
MIN_QUATERNION_NORM = 1e-6
#: A calibration's quaternion must have unit length within this (it is written, not measured).
CALIBRATION_NORM_TOLERANCE = 0.01
#: A device sits centimetres from its joint: an offset beyond this (metres) is a unit fault.
MAX_CALIBRATION_OFFSET_M = 1.0
#: T-pose calibration needs the hands at least this far apart (metres, horizontally).
MIN_TPOSE_SPAN = 0.5

#: Unity's axes (x right, y up, z forward) -> the model's right-handed Z-up ones.
UNITY_TO_MODEL = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], dtype=torch.float64)
#: SMPL's body axes (left, up, forward) in a Unity device's axes after UNITY_TO_MODEL.
UNITY_DEVICE_TO_BODY = torch.tensor([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], dtype=torch.float64)


class Convention(str, Enum):
    amass = "amass"  # Z-up, right-handed: the model's world (AMASS, protocol.md)
    unity = "unity"  # Y-up, left-handed, device axes x right / y up / z forward (Unity, OpenXR in Unity)


class TrackingError(ValueError):
    """A tracking file that cannot be used. ``str()`` is one line naming the file and fault."""

    def __init__(self, source: str, fault: str) -> None:
        super().__init__(f"{source}: {fault}" if source else fault)
        self.source = source
        self.fault = fault


def from_unity(positions: torch.Tensor, quaternions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unity (..., 3) positions and (..., 4) quaternions -> model positions and (..., 3, 3) rotations."""
    m = UNITY_TO_MODEL.to(positions)
    pos = positions @ m.T  # (x, z, y)
    qx, qy, qz, qw = quaternions.unbind(-1)
    world = torch.stack([-qx, -qz, -qy, qw], dim=-1)  # the quaternion of M R(q) M
    return pos, quaternion_to_matrix(world) @ UNITY_DEVICE_TO_BODY.to(positions)


def to_unity(positions: torch.Tensor, rotations: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The inverse of :func:`from_unity`: model (..., 3), (..., 3, 3) -> Unity (..., 3), (..., 4)."""
    m = UNITY_TO_MODEL.to(positions)
    world = matrix_to_quaternion(rotations @ UNITY_DEVICE_TO_BODY.to(rotations).T)
    qx, qy, qz, qw = world.unbind(-1)
    return positions @ m.T, torch.stack([-qx, -qz, -qy, qw], dim=-1)


def to_model_world(positions: torch.Tensor, quaternions: torch.Tensor, convention: Convention
                   ) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 3) positions, (..., 4) unit quaternions in ``convention`` -> model (..., 3), (..., 3, 3)."""
    if Convention(convention) is Convention.unity:
        return from_unity(positions, quaternions)
    return positions, quaternion_to_matrix(quaternions)


# --- Calibration ----------------------------------------------------------------------


@dataclass
class Calibration:
    """Per-tracker fixes from a device's pose to the joint's: R_joint = R_device · rotations[k],
    p_joint = p_device + R_joint · offsets[k]. rotations (3, 3, 3); offsets (3, 3) metres, in
    the joint's own frame (a headset sits ~10 cm in front of the head joint)."""

    rotations: torch.Tensor
    offsets: torch.Tensor

    @classmethod
    def identity(cls) -> Calibration:
        return cls(torch.eye(3, dtype=torch.float64).repeat(NUM_TRACKERS, 1, 1), torch.zeros(NUM_TRACKERS, 3, dtype=torch.float64))

    def apply(self, positions: torch.Tensor, rotations: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(..., 3, 3) positions, (..., 3, 3, 3) rotations -> the calibrated pair."""
        rot = rotations @ self.rotations.to(rotations)
        pos = positions + (rot @ self.offsets.to(positions)[..., None])[..., 0]
        return pos, rot

    def to_json(self) -> dict:
        quats = matrix_to_quaternion(self.rotations)
        return {name: {"rotation": quats[k].tolist(), "offset": self.offsets[k].tolist()}
                for k, name in enumerate(TRACKER_NAMES)}

    @classmethod
    def from_json(cls, doc: dict, source: str = "") -> Calibration:
        """``{tracker: {"rotation": [x, y, z, w], "offset": [x, y, z]}}``; a missing entry is identity."""
        base = cls.identity()
        if not isinstance(doc, dict) or set(doc) - set(TRACKER_NAMES):
            raise TrackingError(source, f"a calibration is {{tracker: {{rotation, offset}}}} for {list(TRACKER_NAMES)}")
        for k, name in enumerate(TRACKER_NAMES):
            entry = doc.get(name, {})
            if not isinstance(entry, dict) or set(entry) - {"rotation", "offset"}:
                raise TrackingError(source, f"{name}: an entry is {{\"rotation\": [x, y, z, w], \"offset\": [x, y, z]}}")
            try:
                rotation = torch.tensor(entry.get("rotation", [0.0, 0.0, 0.0, 1.0]), dtype=torch.float64)
                offset = torch.tensor(entry.get("offset", [0.0, 0.0, 0.0]), dtype=torch.float64)
            except (TypeError, ValueError, RuntimeError):
                raise TrackingError(source, f"{name}: rotation must be 4 numbers, offset 3") from None
            if rotation.shape != (4,) or offset.shape != (3,):
                raise TrackingError(source, f"{name}: rotation must be 4 numbers, offset 3")
            if not bool(torch.isfinite(rotation).all() and torch.isfinite(offset).all()):
                raise TrackingError(source, f"{name}: rotation and offset must be finite numbers")
            norm = float(torch.linalg.norm(rotation))
            if abs(norm - 1.0) > CALIBRATION_NORM_TOLERANCE:
                raise TrackingError(source, f"{name}: rotation {rotation.tolist()} has length {norm:.3g}; "
                                    "a rotation is a unit quaternion x, y, z, w")
            if float(offset.abs().max()) > MAX_CALIBRATION_OFFSET_M:
                raise TrackingError(source, f"{name}: offset {offset.tolist()} is beyond +-{MAX_CALIBRATION_OFFSET_M:g} m "
                                    "(metres from the device to the joint expected)")
            base.rotations[k] = quaternion_to_matrix(rotation / norm)
            base.offsets[k] = offset
        return base


def load_calibration(path: str | Path) -> Calibration:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise TrackingError(str(path), f"cannot read the calibration ({err})") from None
    return Calibration.from_json(doc, str(path))


def standing_rotation(left: torch.Tensor) -> torch.Tensor:
    """(..., 3) the body's left in the world -> (..., 3, 3) the rotation of an upright body
    (SMPL frame: columns left, up, forward; up = world +Z; left made horizontal)."""
    up = torch.zeros_like(left)
    up[..., 2] = 1.0
    flat = left.clone()
    flat[..., 2] = 0.0
    flat = flat / torch.linalg.norm(flat, dim=-1, keepdim=True)
    forward = torch.linalg.cross(flat, up, dim=-1)  # X x Y = Z in SMPL's frame
    return torch.stack([flat, up, forward], dim=-1)


def tpose_calibration(positions: torch.Tensor, rotations: torch.Tensor) -> Calibration:
    """Rotations that make one T-pose frame's trackers read the T-pose's joint orientations.

    positions (3, 3), rotations (3, 3, 3) of the frame, model world. In SMPL's rest T-pose
    every joint has the root's orientation: upright, its left along the line from the right
    hand to the left hand. So the target is that one rotation G and the fix is R_k^T G.
    """
    left = positions[1] - positions[2]  # right hand -> left hand
    span = float(torch.linalg.norm(left[:2]))
    if span < MIN_TPOSE_SPAN:
        raise TrackingError("", f"the hands are {span:.2f} m apart in the calibration frame; a T-pose "
                            f"has them at least {MIN_TPOSE_SPAN} m apart (arms out to the sides)")
    target = standing_rotation(left)
    base = Calibration.identity()
    return Calibration(rotations=rotations.transpose(-1, -2) @ target, offsets=base.offsets)

"""Skeleton mappings: where each of the 22 target joints sits on a source skeleton.

A mapping (``mappings/*.yaml``, or a user's YAML of the same form) names, for each of the
22 target joints, the source joint it sits on, or a virtual point rigidly attached to a
source joint (``{between: [a, b], at: f}``: a fraction f along the rest bone a->b, moving
with a). It may also give joints' T-pose frames (``rest_frames:``, for a rig whose zero
pose is not its T-pose: ``retarget.apply_rest_frames``), the files' length unit
(``unit: cm``) and their world's up axis (``up_axis: z`` for a Z-up BVH; by default the
reader's: y for BVH and ASF). ``retarget`` applies one; ``infer_mapping`` finds the one a
file needs, or reads it from a skeleton nobody wrote one for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from ..geometry import JOINT_NAMES
from .motion import MocapError
from .units import UNITS


@dataclass(frozen=True)
class TargetPoint:
    """Where one target joint sits: on source joint ``attach``, or ``at`` along attach->towards."""

    attach: str
    towards: str | None = None
    at: float = 0.0


@dataclass(frozen=True)
class SkeletonMapping:
    name: str
    points: dict[str, TargetPoint]  # target joint name -> point
    # Source joint -> (3, 3) its frame in the standard T-pose: columns are the body-frame
    # (SMPL: +X left, +Y up, +Z forward) directions of its local x, y, z axes. Empty: the
    # source's zero pose is its T-pose (CMU). See ``apply_rest_frames``.
    rest_frames: dict[str, np.ndarray] = field(default_factory=dict)
    unit: str | None = None  # the files' length unit (``units.UNITS`` name), None: --unit / auto
    up_axis: str | None = None  # the files' world up axis ("y" or "z"), None: the reader's (SourceMotion.up_axis)

    @property
    def source_joints(self) -> set[str]:
        names = {p.attach for p in self.points.values()}
        names |= {p.towards for p in self.points.values() if p.towards}
        return names


def parse_mapping(data: dict, origin: str = "<mapping>") -> SkeletonMapping:
    joints = data.get("joints") if isinstance(data, dict) else None
    if not isinstance(joints, dict):
        raise MocapError(origin, "a skeleton mapping needs a 'joints:' table of the 22 target joints")
    missing = [n for n in JOINT_NAMES if n not in joints]
    unknown = [n for n in joints if n not in JOINT_NAMES]
    if missing or unknown:
        raise MocapError(origin, f"mapping must name exactly the 22 joints; missing {missing}, unknown {unknown}")
    points: dict[str, TargetPoint] = {}
    for target, spec in joints.items():
        if isinstance(spec, str):
            points[target] = TargetPoint(attach=spec)
        elif isinstance(spec, dict) and "between" in spec:
            a, b = spec["between"]
            points[target] = TargetPoint(attach=a, towards=b, at=float(spec.get("at", 0.5)))
        else:
            raise MocapError(origin, f"joint {target!r}: expected a source joint name or {{between: [a, b], at: f}}")
    unit = data.get("unit")
    if unit is not None:
        if str(unit) not in UNITS:
            raise MocapError(origin, f"unit: unknown unit {unit!r}; use one of {', '.join(UNITS)}")
        unit = str(unit)
    frames = {str(joint): _rest_frame(spec, origin, str(joint)) for joint, spec in (data.get("rest_frames") or {}).items()}
    up_axis = data.get("up_axis")
    if up_axis is not None and str(up_axis).lower() not in ("y", "z"):
        raise MocapError(origin, f"up_axis: {up_axis!r}; use y or z")
    return SkeletonMapping(name=str(data.get("name", Path(origin).stem)), points=points, rest_frames=frames, unit=unit,
                           up_axis=None if up_axis is None else str(up_axis).lower())


#: Words a ``rest_frames`` entry may use for a body-frame direction.
DIRECTION_WORDS: dict[str, tuple[float, float, float]] = {
    "left": (1.0, 0.0, 0.0), "right": (-1.0, 0.0, 0.0), "up": (0.0, 1.0, 0.0), "down": (0.0, -1.0, 0.0),
    "forward": (0.0, 0.0, 1.0), "back": (0.0, 0.0, -1.0),
}


def _rest_frame(spec, origin: str, joint: str) -> np.ndarray:
    """``[x_dir, y_dir, z_dir]`` (words or 3-vectors) -> (3, 3) rotation with those columns."""
    where = f"rest_frames: {joint}"
    if not isinstance(spec, (list, tuple)) or len(spec) != 3:
        raise MocapError(origin, f"{where}: expected the T-pose directions of the local [x, y, z] axes")
    columns = []
    for item in spec:
        if isinstance(item, str):
            if item not in DIRECTION_WORDS:
                raise MocapError(origin, f"{where}: unknown direction {item!r}; use {', '.join(DIRECTION_WORDS)} or [x, y, z]")
            columns.append(DIRECTION_WORDS[item])
        else:
            try:
                columns.append(tuple(float(v) for v in item))
            except (TypeError, ValueError):
                raise MocapError(origin, f"{where}: {item!r} is neither a direction word nor [x, y, z]") from None
    frame = np.array(columns, dtype=np.float64).T  # (3, 3), columns = local axes
    if frame.shape != (3, 3) or not np.isfinite(frame).all():
        raise MocapError(origin, f"{where}: each direction needs three finite numbers")
    if not np.allclose(frame.T @ frame, np.eye(3), atol=1e-6) or np.linalg.det(frame) < 0:
        raise MocapError(origin, f"{where}: the three directions must be orthonormal and right-handed")
    return frame


def load_mapping(name_or_path: str | Path) -> SkeletonMapping:
    """A bundled mapping by name (``daz``, ``mb``, ``max``, ``asf``, ``amass``) or a YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.exists():
        return parse_mapping(yaml.safe_load(path.read_text()), str(path))
    try:
        text = resources.files(__package__).joinpath(f"mappings/{name_or_path}.yaml").read_text()
    except FileNotFoundError:
        raise MocapError(str(name_or_path), f"no such skeleton mapping (bundled: {', '.join(BUNDLED_MAPPINGS)})") from None
    return parse_mapping(yaml.safe_load(text), f"{name_or_path}.yaml")


BUNDLED_MAPPINGS = ("daz", "mb", "max", "asf", "amass", "bandai2")


def mapping_dict(mapping: SkeletonMapping) -> dict:
    """The YAML form ``parse_mapping`` reads back into the same mapping."""
    joints = {name: (p.attach if p.towards is None else {"between": [p.attach, p.towards], "at": p.at})
              for name, p in mapping.points.items()}
    data: dict = {"name": mapping.name, "joints": joints}
    if mapping.unit:
        data["unit"] = mapping.unit
    if mapping.up_axis:
        data["up_axis"] = mapping.up_axis
    if mapping.rest_frames:
        words = {direction: word for word, direction in DIRECTION_WORDS.items()}
        data["rest_frames"] = {
            joint: [words.get(tuple(float(v) for v in column), [float(v) for v in column]) for column in frame.T]
            for joint, frame in mapping.rest_frames.items()}
    return data

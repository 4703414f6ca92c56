"""Read Biovision Hierarchy (``.bvh``) files into a ``SourceMotion``.

What the reader accepts, and what it turns into a ``MocapError`` (``str()`` is one
line: the file, then the fault):

* any rotation channel order per joint, read from its ``CHANNELS`` line
  (``Zrotation Xrotation Yrotation`` means ``R = Rz @ Rx @ Ry``: intrinsic, the first
  listed axis outermost), with or without position channels;
* position channels on the root: ``root_translation = (OFFSET + channels) * scale``;
* position channels on any other joint only when they hold one value for the whole
  take (some exporters write the bone's translation on every joint): that value is
  added to the joint's OFFSET, by the same rule as the root's. ``SourceMotion`` has
  no per-frame translation below the root, so moving ones are a fault;
* ``End Site`` blocks become joints named ``<parent>_end`` with identity rotation;
* any length unit: ``unit_scale`` metres per file unit, or guessed from the rest
  pose's height (``guess_unit_scale``).

The MOTION block is converted to numbers in one numpy call (``np.loadtxt``; a slower
Python pass runs only to name the bad frame of a broken file); a 4 MB Daz file reads
in about 0.1 s.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path

import numpy as np
import torch

from ..geometry.rotations import euler_to_matrix
from .motion import MocapError, SourceMotion, SourceSkeleton

#: Metres per file unit of the length units BVH files come in, in the order tried.
#: CMU's own unit is ASF's: ``length 0.45`` in an ASF means 1 unit = 1/0.45 inch.
METRES_PER_UNIT: dict[str, float] = {
    "metres": 1.0,
    "centimetres": 0.01,
    "millimetres": 0.001,
    "inches": 0.0254,
    "CMU units": 0.0254 / 0.45,
}
#: An adult's rest-pose height (lowest to highest joint along the up axis) in metres;
#: the ranges this gives for the units above do not overlap, so at most one fits.
PLAUSIBLE_HEIGHT_M: tuple[float, float] = (1.2, 2.2)
#: Headers print Frame Time to about six digits (0.0083333), so 1 / Frame Time lands a
#: little off the rate the file was made at; within this relative distance of a whole
#: number we take the whole number. 29.97 fps (NTSC) is 1e-3 from 30 and stays.
FPS_ROUNDING_TOLERANCE: float = 2e-4
#: Non-root position channels that vary less than this (file units) count as constant.
CONSTANT_TOLERANCE: float = 1e-6
UP_AXIS = "y"  # every BVH we know of (CMU, Daz, MotionBuilder, 3ds Max) is Y-up
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
_CHANNEL = re.compile(r"^([XYZ])(position|rotation)$", re.IGNORECASE)
_MOTION = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)
_HEADER = re.compile(r"\s*Frames:\s*(\S+)\s+Frame\s+Time:\s*(\S+)[^\n]*")


@dataclass
class _Joint:
    """One ``ROOT``/``JOINT``/``End Site`` block as written in the file."""

    name: str
    parent: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) file units
    channels: list[str] = field(default_factory=list)  # e.g. ["Zrotation", "Xrotation", ...]
    first_column: int = 0  # column of its first channel in a MOTION row
    is_end_site: bool = False


def read_bvh(
    path: str | Path, fps: float | None = None, unit_scale: float | None = None, skeleton_kind: str = ""
) -> SourceMotion:
    """Read a BVH file.

    Args:
        path: the ``.bvh`` file.
        fps: frame rate; None takes ``1 / Frame Time`` from the header, rounded to a
            whole number when within ``FPS_ROUNDING_TOLERANCE`` (then a non-positive
            frame time is a fault; with ``fps`` given the header's is not used).
        unit_scale: metres per file unit (0.01 for centimetres); None guesses it from
            the rest-pose height, see ``guess_unit_scale``.
        skeleton_kind: stored on the result; it names the retarget mapping.

    Returns:
        ``SourceMotion`` with ``local_rotations`` (T, J, 3, 3) float64 and
        ``root_translation`` (T, 3) metres; offsets in metres in the file's own (Y-up)
        axes, ``up_axis="y"``.
    """
    path_str = str(path)
    text = _read_text(path_str)
    motion_line = _MOTION.search(text)
    if motion_line is None:
        raise MocapError(path_str, "truncated: no MOTION section after the HIERARCHY")
    joints = _parse_hierarchy(text[: motion_line.start()].split(), path_str)
    num_columns = _assign_columns(joints)
    values, frame_time = _parse_motion(text[motion_line.end() :], num_columns, len(joints), path_str)  # (T, C)

    if fps is None:
        if not frame_time > 0:
            raise MocapError(path_str, f"non-positive Frame Time {frame_time:g}")
        fps = _rate_from_frame_time(frame_time)
    elif not fps > 0:
        raise MocapError(path_str, f"non-positive fps {fps:g} given")

    offsets = np.stack([joint.offset for joint in joints])  # (J, 3) file units
    root_position = _root_position(joints[0], values)  # (T, 3) file units
    offsets = offsets + _constant_joint_positions(joints, values, path_str)
    if unit_scale is None:
        unit_scale = guess_unit_scale(offsets, [joint.parent for joint in joints], path_str)
    elif not unit_scale > 0:
        raise MocapError(path_str, f"non-positive unit_scale {unit_scale:g} given")

    skeleton = SourceSkeleton(
        names=[joint.name for joint in joints],
        parents=[joint.parent for joint in joints],
        offsets=offsets * unit_scale,
    )
    return SourceMotion(
        skeleton=skeleton,
        local_rotations=_local_rotations(joints, values),
        root_translation=root_position * unit_scale,
        fps=float(fps),
        up_axis=UP_AXIS,
        source_path=path_str,
        skeleton_kind=skeleton_kind,
    )


def guess_unit_scale(offsets: np.ndarray, parents: list[int], path: str = "") -> float:
    """Metres per file unit, from the rest pose's height.

    The height is the spread of the rest-pose joints (End Sites included) along Y, the
    up axis: about 1.5-2.0 in metres, 150-200 in centimetres, 25-35 in CMU units (a
    T-pose measures from toe tip to head top, a little under standing height). The
    first unit of ``METRES_PER_UNIT`` that puts it inside ``PLAUSIBLE_HEIGHT_M`` wins;
    none fits (a child, a hand rig) -> ``MocapError``, pass ``unit_scale`` instead.

    Args:
        offsets: (J, 3) rest offsets in file units, root entry its rest position.
        parents: parent per joint, parents first.
    """
    positions = np.zeros_like(offsets)  # (J, 3) rest positions
    for j, parent in enumerate(parents):
        positions[j] = offsets[j] if parent < 0 else positions[parent] + offsets[j]
    height = float(np.ptp(positions[:, _AXIS_INDEX[UP_AXIS.upper()]]))
    low, high = PLAUSIBLE_HEIGHT_M
    for scale in METRES_PER_UNIT.values():
        if low <= height * scale <= high:
            return scale
    raise MocapError(path, f"cannot guess the length unit from a rest height of {height:g} file units; pass unit_scale")


def _rate_from_frame_time(frame_time: float) -> float:
    """Frames per second from a header's seconds per frame, undoing its print rounding."""
    fps = 1.0 / frame_time
    whole = round(fps)
    return float(whole) if whole > 0 and abs(fps - whole) <= FPS_ROUNDING_TOLERANCE * fps else fps


def _read_text(path: str) -> str:
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise MocapError(path, f"cannot read the file ({error.strerror})") from error
    if not text.strip():
        raise MocapError(path, "empty file")
    return text


def _parse_hierarchy(tokens: list[str], path: str) -> list[_Joint]:
    """Whitespace tokens of the HIERARCHY section -> joints, parents before children."""
    if not tokens or tokens[0] != "HIERARCHY":
        raise MocapError(path, "not a BVH file: it does not start with HIERARCHY")
    joints: list[_Joint] = []
    open_blocks: list[int] = []  # joint indices whose "{" is not closed yet
    names: set[str] = set()
    i = 1

    def take(count: int) -> list[str]:
        nonlocal i
        if i + count > len(tokens):
            raise MocapError(path, "truncated: the HIERARCHY ends in the middle of a joint")
        taken = tokens[i : i + count]
        i += count
        return taken

    while i < len(tokens):
        (keyword,) = take(1)
        if keyword in ("ROOT", "JOINT", "End"):
            if keyword == "ROOT" and joints:
                raise MocapError(path, "more than one ROOT; only single-skeleton files are supported")
            if keyword != "ROOT" and not open_blocks:
                raise MocapError(path, f"{keyword} outside the ROOT block")
            if open_blocks and joints[open_blocks[-1]].is_end_site:
                raise MocapError(path, "a joint inside an End Site")
            if keyword == "End":
                if take(1) != ["Site"]:
                    raise MocapError(path, "expected 'End Site'")
                name = _end_site_name(joints[open_blocks[-1]].name, names)
            else:
                words: list[str] = []
                while (word := take(1)[0]) != "{":  # names may contain spaces
                    words.append(word)
                i -= 1
                name = " ".join(words)
            if take(1) != ["{"]:
                raise MocapError(path, f"expected '{{' after {keyword} {name}")
            names.add(name)
            joints.append(_Joint(name, open_blocks[-1] if open_blocks else -1, is_end_site=keyword == "End"))
            open_blocks.append(len(joints) - 1)
        elif keyword == "}":
            if not open_blocks:
                raise MocapError(path, "unbalanced '}' in the HIERARCHY")
            open_blocks.pop()
        elif keyword == "OFFSET" and open_blocks:
            joints[open_blocks[-1]].offset = _floats(take(3), path, "OFFSET")
        elif keyword == "CHANNELS" and open_blocks:
            joint = joints[open_blocks[-1]]
            (count,) = take(1)
            if not count.isdigit():
                raise MocapError(path, f"joint {joint.name}: bad CHANNELS count {count!r}")
            joint.channels = take(int(count))
            _check_channels(joint, path)
        else:
            raise MocapError(path, f"unexpected {keyword!r} in the HIERARCHY")
    if open_blocks:
        raise MocapError(path, f"truncated: {len(open_blocks)} joint block(s) not closed before MOTION")
    if not joints:
        raise MocapError(path, "no ROOT joint in the HIERARCHY")
    return joints


def _end_site_name(parent_name: str, taken: set[str]) -> str:
    name, suffix = f"{parent_name}_end", 1
    while name in taken:  # a second End Site under one joint, or a joint already so named
        suffix += 1
        name = f"{parent_name}_end{suffix}"
    return name


def _floats(tokens: list[str], path: str, what: str) -> np.ndarray:
    try:
        values = np.array([float(token) for token in tokens])
    except ValueError as error:
        raise MocapError(path, f"non-numeric {what} {' '.join(tokens)!r}") from error
    if not np.isfinite(values).all():
        raise MocapError(path, f"non-finite {what} {' '.join(tokens)!r}")
    return values


def _check_channels(joint: _Joint, path: str) -> None:
    if joint.is_end_site:
        raise MocapError(path, f"End Site of {joint.name} has CHANNELS")
    seen = set()
    for channel in joint.channels:
        match = _CHANNEL.match(channel)
        if match is None:
            raise MocapError(path, f"joint {joint.name}: unknown channel {channel!r}")
        key = (match.group(1).upper(), match.group(2).lower())
        if key in seen:
            raise MocapError(path, f"joint {joint.name}: channel {channel} listed twice")
        seen.add(key)


def _assign_columns(joints: list[_Joint]) -> int:
    """Give each joint the column of its first channel; returns the channels per frame."""
    column = 0
    for joint in joints:
        joint.first_column = column
        column += len(joint.channels)
    return column


def _parse_motion(body: str, num_columns: int, num_joints: int, path: str) -> tuple[np.ndarray, float]:
    """Text after ``MOTION`` -> values (T, C) and the header's frame time in seconds."""
    header = _HEADER.match(body)
    if header is None:
        raise MocapError(path, "truncated or malformed: MOTION has no 'Frames:' and 'Frame Time:' lines")
    try:
        num_frames, frame_time = int(header.group(1)), float(header.group(2))
    except ValueError as error:
        frames, seconds = header.group(1), header.group(2)
        raise MocapError(path, f"bad MOTION header 'Frames: {frames}', 'Frame Time: {seconds}'") from error
    data = body[header.end() :]
    if not data.strip():
        raise MocapError(path, f"no frames of motion (header says {num_frames})")
    values = _fast_table(data)
    if values is None or values.shape[1] != num_columns:
        values = _checked_table(data, num_columns, num_joints, path)  # raises, saying where
    if values.shape[0] != num_frames:
        raise MocapError(path, f"header says Frames: {num_frames} but the data has {values.shape[0]} frames")
    finite = np.isfinite(values)
    if not finite.all():
        frame, column = np.argwhere(~finite)[0]
        raise MocapError(path, f"non-finite value {values[frame, column]} in frame {frame}, column {column}")
    return values, frame_time


def _fast_table(data: str) -> np.ndarray | None:
    """Whitespace-separated rows -> (T, C) by numpy's C parser; None if rows are ragged or not numbers."""
    try:
        return np.loadtxt(io.StringIO(data), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None


def _checked_table(data: str, num_columns: int, num_joints: int, path: str) -> np.ndarray:
    """The slow reading of the rows, which names the first bad frame."""
    rows = [row for row in (line.split() for line in data.split("\n")) if row]
    for frame, row in enumerate(rows):
        if len(row) == num_columns:
            continue
        if frame == len(rows) - 1 and len(row) < num_columns:
            raise MocapError(path, f"truncated: last frame ({frame}) has {len(row)} of {num_columns} values")
        raise MocapError(
            path, f"frame {frame} has {len(row)} values, expected {num_columns} (the channels of {num_joints} joints)"
        )
    try:
        values = np.array(list(chain.from_iterable(rows)), dtype=np.float64)  # (T * C,)
    except ValueError as error:
        raise MocapError(path, f"non-numeric value in MOTION ({error})") from error
    return values.reshape(len(rows), num_columns)  # (T, C)


def _position_columns(joint: _Joint) -> dict[int, int]:
    """Axis index (0, 1, 2) -> MOTION column, for the joint's position channels."""
    return {
        _AXIS_INDEX[channel[0].upper()]: joint.first_column + k
        for k, channel in enumerate(joint.channels)
        if channel[1:].lower() == "position"
    }


def _root_position(root: _Joint, values: np.ndarray) -> np.ndarray:
    """(T, 3) root position in file units: OFFSET plus its position channels."""
    position = np.broadcast_to(root.offset, (values.shape[0], 3)).copy()
    for axis, column in _position_columns(root).items():
        position[:, axis] += values[:, column]
    return position


def _constant_joint_positions(joints: list[_Joint], values: np.ndarray, path: str) -> np.ndarray:
    """(J, 3) constant non-root position channels, to add to the offsets; moving ones fail."""
    extra = np.zeros((len(joints), 3))
    for j, joint in enumerate(joints[1:], start=1):
        for axis, column in _position_columns(joint).items():
            channel = values[:, column]
            if np.ptp(channel) > CONSTANT_TOLERANCE:
                raise MocapError(
                    path,
                    f"joint {joint.name} has moving position channels; only the root may translate",
                )
            extra[j, axis] = channel[0]
    return extra


def _local_rotations(joints: list[_Joint], values: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) float64 from the rotation channels, one Euler call per axis order."""
    num_frames = values.shape[0]
    rotations = np.broadcast_to(np.eye(3), (num_frames, len(joints), 3, 3)).copy()
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, joint in enumerate(joints):
        order = "".join(c[0].upper() for c in joint.channels if c[1:].lower() == "rotation")
        if order:  # End Sites and channel-less joints keep the identity
            columns = [joint.first_column + k for k, c in enumerate(joint.channels) if c[1:].lower() == "rotation"]
            indices, column_lists = by_order.setdefault(order, ([], []))
            indices.append(j)
            column_lists.append(columns)
    for order, (indices, column_lists) in by_order.items():
        angles = torch.from_numpy(values[:, np.array(column_lists)])  # (T, J_order, len(order)) degrees
        rotations[:, indices] = euler_to_matrix(angles, order, degrees=True).numpy()
    return rotations

"""Read Biovision Hierarchy (``.bvh``) files into a ``SourceMotion``.

What the reader accepts, and what it turns into a ``MocapError`` (``str()`` is one
line: the file, then the fault):

* any rotation channel order per joint, read from its ``CHANNELS`` line
  (``Zrotation Xrotation Yrotation`` means ``R = Rz @ Rx @ Ry``: intrinsic, the first
  listed axis outermost), with or without position channels;
* position channels *replace* the joint's OFFSET on their axes (as MotionBuilder and
  Blender read them): the root's are its world position per frame; on any other joint
  a value constant over the take (studio exports, bandai2's among them, write the
  bone's translation on every joint) becomes the joint's offset, and a moving one is
  that joint's local translation in each frame (``SourceMotion.joint_offsets``; some
  Bandai-Namco clips move ``Hips`` below a ``joint_Root`` this way);
* a dummy root (all of its channels zero over the take, one child joint: bandai2's
  ``joint_Root``) is folded away and its child, the pelvis, becomes the root;
* ``End Site`` blocks become joints named ``<parent>_end`` with identity rotation;
* any length unit: ``unit_scale`` metres per file unit, or ``unit`` (``auto`` guesses
  from the posed body, a name is checked against it: see ``units``);
* values that are not finite, or absurd (``MAX_ABS_DEGREES``, ``MAX_ABS_POSITION``), are
  refused naming the frame and the column.

The MOTION block is converted to numbers in one numpy call (``np.loadtxt``; a slower
Python pass runs only to name the bad frame of a broken file); a 4 MB Daz file reads
in about 0.1 s. Euler angles -> matrices stays in torch (``geometry.euler_to_matrix``):
``scipy.spatial.transform.Rotation.from_euler(...).as_matrix()`` gives the same
matrices (to 7e-16) but measured 3.4x slower on 179 k rotations (0.18 s against 0.05 s).
"""

from __future__ import annotations

import io
import re
from itertools import chain
from pathlib import Path

import numpy as np

from . import units
from .bvh_channels import (  # noqa: F401 (the limits are re-exported)
    CONSTANT_TOLERANCE,
    MAX_ABS_DEGREES,
    MAX_ABS_POSITION,
    _check_magnitudes,
    _joint_offsets,
    _fold_dummy_root,
    _Joint,
    _local_rotations,
    _root_position,
)
from .motion import MocapError, SourceMotion, SourceSkeleton
from .units import UNIT_WORDS, UNITS, scaled

#: Metres per file unit by long name (the short names ``--unit`` takes are ``units.UNITS``).
METRES_PER_UNIT: dict[str, float] = {UNIT_WORDS[name]: scale for name, scale in UNITS.items()}
#: Headers print Frame Time to about six digits (0.0083333), so 1 / Frame Time lands a
#: little off the rate the file was made at; within this relative distance of a whole
#: number we take the whole number. 29.97 fps (NTSC) is 1e-3 from 30 and stays.
FPS_ROUNDING_TOLERANCE: float = 2e-4
UP_AXIS = "y"  # every BVH we know of (CMU, Daz, MotionBuilder, 3ds Max) is Y-up
_CHANNEL = re.compile(r"^([XYZ])(position|rotation)$", re.IGNORECASE)
_MOTION = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)
_HEADER = re.compile(r"\s*Frames:\s*(\S+)\s+Frame\s+Time:\s*(\S+)[^\n]*")


def read_bvh(
    path: str | Path,
    fps: float | None = None,
    unit_scale: float | None = None,
    skeleton_kind: str = "",
    unit: str | None = "auto",
    text: str | None = None,
) -> SourceMotion:
    """Read a BVH file.

    Args:
        path: the ``.bvh`` file (with ``text`` given, only its name in messages: a zip member).
        fps: frame rate; None takes ``1 / Frame Time`` from the header, rounded to a
            whole number when within ``FPS_ROUNDING_TOLERANCE`` (then a non-positive
            frame time is a fault; with ``fps`` given the header's is not used).
        unit_scale: metres per file unit (0.01 for centimetres), taken as given; it wins
            over ``unit``.
        skeleton_kind: stored on the result; it names the retarget mapping.
        unit: ``auto`` (guessed from the posed body), a name of ``units.UNITS`` (checked
            against the body), or None to leave every length in file units.
        text: the file's content, when it does not come from ``path`` on disk.

    Returns:
        ``SourceMotion`` with ``local_rotations`` (T, J, 3, 3) float64 and
        ``root_translation`` (T, 3) metres; offsets in metres in the file's own (Y-up)
        axes, ``up_axis="y"``.
    """
    path_str = str(path)
    text = _read_text(path_str) if text is None else _checked_text(text, path_str)
    motion_line = _MOTION.search(text)
    if motion_line is None:
        raise MocapError(path_str, "truncated: no MOTION section after the HIERARCHY")
    joints = _parse_hierarchy(text[: motion_line.start()].split(), path_str)
    num_columns = _assign_columns(joints)
    values, frame_time = _parse_motion(text[motion_line.end() :], num_columns, len(joints), path_str)  # (T, C)
    _check_magnitudes(joints, values, path_str)

    if fps is None:
        if not frame_time > 0:
            raise MocapError(path_str, f"non-positive Frame Time {frame_time:g}")
        fps = _rate_from_frame_time(frame_time)
    elif not fps > 0:
        raise MocapError(path_str, f"non-positive fps {fps:g} given")

    rotations = _local_rotations(joints, values)  # (T, J, 3, 3)
    joints, rotations = _fold_dummy_root(joints, values, rotations)
    offsets, moving = _joint_offsets(joints, values)  # (J, 3), (T, J, 3) or None; file units
    motion = SourceMotion(
        skeleton=SourceSkeleton(names=[j.name for j in joints], parents=[j.parent for j in joints], offsets=offsets),
        local_rotations=rotations,
        root_translation=_root_position(joints[0], values),  # (T, 3) file units
        fps=float(fps),
        up_axis=UP_AXIS,
        source_path=path_str,
        skeleton_kind=skeleton_kind,
        joint_offsets=moving,
    )
    if unit_scale is not None:
        if not unit_scale > 0:
            raise MocapError(path_str, f"non-positive unit_scale {unit_scale:g} given")
        return scaled(motion, unit_scale)
    if unit is None:
        return motion
    return scaled(motion, units.unit_scale(motion, unit, path_str))


def guess_unit_scale(offsets: np.ndarray, parents: list[int], path: str = "") -> float:
    """Metres per file unit of an *upright* rest pose (offsets (J, 3) file units, parents first).

    The reader does not use this (it judges the posed body, ``units.body_height``); it
    is for skeletons without motion, such as a rest pose written by ``apps.bvh_writer``.
    """
    rest = SourceMotion(
        skeleton=SourceSkeleton(names=[str(j) for j in range(len(parents))], parents=list(parents), offsets=offsets),
        local_rotations=np.broadcast_to(np.eye(3), (1, len(parents), 3, 3)).copy(),
        root_translation=offsets[:1].copy(),
        fps=1.0,
        up_axis=UP_AXIS,
    )
    return units.unit_scale(rest, "auto", path)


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
    return _checked_text(text, path)


def _checked_text(text: str, path: str) -> str:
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

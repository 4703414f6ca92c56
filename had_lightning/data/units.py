"""Length units of motion files: the names ``--unit`` takes, and the guess from the body.

A BVH file does not say its unit. ``auto`` judges it from the *posed* body, never from
the rest pose (a studio rest pose need not stand upright: bandai2's lies along the
joints' own axes): the body's height in a frame is the spread of its joints along the
up axis, and the take's height is the 90th percentile of that over the frames (an adult
stands, walks or reaches at least a tenth of the time; crouches and lying down do not
drag it down). The first unit that puts the height inside ``PLAUSIBLE_HEIGHT_M`` wins;
the range is narrower than the closest pair of units (inch vs CMU unit, 2.2x), so at
most one fits. A unit given by the user is checked against the wider ``POSSIBLE_HEIGHT_M``
(a 17 m or a 17 cm person is refused, naming the unit and the height that came out).
"""

from __future__ import annotations

import numpy as np

from .motion import MocapError, SourceMotion

#: ``--unit`` name -> metres per file unit. CMU's own unit is ASF's: ``length 0.45`` in
#: an ASF means 1 unit = 1/0.45 inch.
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "cmu": 0.0254 / 0.45}
UNIT_WORDS: dict[str, str] = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches", "cmu": "CMU units"}
#: What ``--unit`` accepts: a unit above or ``auto``.
UNIT_CHOICES: tuple[str, ...] = ("auto", *UNITS)
#: The guessed height (metres) must land here; 2.4 / 1.1 < 2.22, the inch : CMU-unit ratio.
PLAUSIBLE_HEIGHT_M: tuple[float, float] = (1.1, 2.4)
#: A user-given unit is refused when the body comes out outside this (metres).
POSSIBLE_HEIGHT_M: tuple[float, float] = (0.5, 3.0)
#: Height is measured on at most this many frames, evenly spaced (it is a percentile).
_HEIGHT_FRAMES = 600


def check_unit(unit: str, origin: str = "--unit") -> str:
    """``unit`` if it is a known name; a one-line ``ValueError`` naming ``origin`` otherwise."""
    if unit not in UNIT_CHOICES:
        raise ValueError(f"{origin}: unknown unit {unit!r}; use one of {', '.join(UNIT_CHOICES)}")
    return unit


def body_height(motion: SourceMotion) -> float:
    """The take's height in its file's units: 90th percentile over frames of the joints' up-axis spread."""
    from .source_fk import source_forward_kinematics

    step = max(1, motion.num_frames // _HEIGHT_FRAMES)
    sampled = SourceMotion(
        skeleton=motion.skeleton,
        local_rotations=motion.local_rotations[::step],
        root_translation=motion.root_translation[::step],
        fps=motion.fps,
        up_axis=motion.up_axis,
        joint_offsets=None if motion.joint_offsets is None else motion.joint_offsets[::step],
    )
    _, positions = source_forward_kinematics(sampled)  # (T', J, 3)
    up = "xyz".index(motion.up_axis.lower())
    spans = np.ptp(positions[..., up], axis=1)  # (T',)
    return float(np.percentile(spans, 90))


def unit_scale(motion: SourceMotion, unit: str, path: str, hint: str = "--unit", why: str | None = None) -> float:
    """Metres per file unit for a take read in file units (``motion`` not yet scaled).

    ``auto`` guesses from ``body_height``; a named unit is checked against it. Either
    failure is a ``MocapError`` naming the height and ``hint``, the option that fixes it;
    ``why`` says where a named unit came from (default: ``hint unit``).
    """
    height = body_height(motion)
    if unit == "auto":
        low, high = PLAUSIBLE_HEIGHT_M
        for name, scale in UNITS.items():
            if low <= height * scale <= high:
                return scale
        raise MocapError(
            path,
            f"cannot guess the length unit: the posed body is {height:.4g} file units tall, which is no adult "
            f"height ({low}-{high} m) in any of {', '.join(UNITS)}; pass {hint} NAME",
        )
    scale = UNITS[check_unit(unit, hint)]
    low, high = POSSIBLE_HEIGHT_M
    if not low <= height * scale <= high:
        raise MocapError(
            path,
            f"assumed {UNIT_WORDS[unit]} ({why or f'{hint} {unit}'}): the body comes out {_metres(height * scale)} tall, "
            f"not a person; pass the file's real unit with {hint}",
        )
    return scale


def scaled(motion: SourceMotion, scale: float) -> SourceMotion:
    """The take with every length multiplied by ``scale`` (file units -> metres)."""
    from dataclasses import replace

    skeleton = replace(motion.skeleton, offsets=motion.skeleton.offsets * scale)
    moving = None if motion.joint_offsets is None else motion.joint_offsets * scale
    return replace(motion, skeleton=skeleton, root_translation=motion.root_translation * scale, joint_offsets=moving)


def _metres(value: float) -> str:
    return f"{value * 100:.3g} cm" if value < 1.0 else f"{value:.3g} m"

"""BVH position channels on a joint below the root are its local translation (issue #24, item 7).

Some Bandai-Namco clips move ``Hips``, a child of a fixed ``joint_Root``, through its
position channels. The test builds that form from a real CMU take: a new root that holds
still (at a constant, non-zero place, so it is no dummy root to fold away) and ``Hips``
below it carrying the take's translation relative to it. The joints must land where the
original's do, and the converted take must be the original's: the output root
translation is still the pelvis's world position.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from had_lightning.data.bvh import read_bvh
from had_lightning.data.convert import ReaderOptions, convert_file
from had_lightning.data.source_fk import source_forward_kinematics

TAKE = "cmu/bvh/mb/02_01.bvh"
ROOT_AT = np.array([12.5, 3.0, -7.25])  # file units: where the fixed root stands (inside the body's span)


def _hips_below_a_fixed_root(text: str) -> str:
    """The same take with a ``joint_Root`` above ``Hips``; Hips' position channels hold ``position - ROOT_AT``."""
    head, body = text.split("MOTION", 1)
    match = re.search(r"ROOT\s+Hips\s*\{\s*OFFSET\s+(\S+)\s+(\S+)\s+(\S+)\s*CHANNELS\s+6\s+Xposition Yposition Zposition", head)
    assert match, "the take's root is Hips with X/Y/Z position channels first"
    assert not np.any([float(v) for v in match.groups()]), "Hips' channels replace its OFFSET, here zero"
    hierarchy = (head[: match.start()] + "ROOT joint_Root\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n"
                 + "JOINT" + head[match.start() + len("ROOT"):])
    hierarchy = hierarchy.rstrip() + "\n}\n"  # close joint_Root
    frames_line, time_line, *rows = body.strip().split("\n")
    out = []
    for row in rows:
        values = row.split()
        position = np.array([float(v) for v in values[:3]])
        local = position - ROOT_AT  # joint_Root does not turn: Hips' local translation is the difference
        out.append(" ".join([*(f"{v:.6f}" for v in ROOT_AT), *(f"{v:.6f}" for v in local), *values[3:]]))
    return hierarchy + "MOTION\n" + frames_line + "\n" + time_line + "\n" + "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def pair(mocap_root: Path, tmp_path_factory) -> tuple[Path, Path]:
    original = mocap_root / TAKE
    moved = tmp_path_factory.mktemp("bvh_pos") / "hips_below_root.bvh"
    moved.write_text(_hips_below_a_fixed_root(original.read_text()))
    return original, moved


def test_a_translated_child_joint_lands_where_the_original_root_did(pair: tuple[Path, Path]) -> None:
    original, moved = pair
    a, b = read_bvh(original, unit=None), read_bvh(moved, unit=None)  # file units, both
    assert b.skeleton.names[0] == "joint_Root" and b.skeleton.names[1:] == a.skeleton.names
    assert b.joint_offsets is not None and a.joint_offsets is None
    _, pos_a = source_forward_kinematics(a)  # (T, J, 3) file units
    _, pos_b = source_forward_kinematics(b)
    np.testing.assert_allclose(pos_b[:, 1:], pos_a, atol=1e-6)
    np.testing.assert_allclose(pos_b[:, 0], np.broadcast_to(ROOT_AT, pos_b[:, 0].shape), atol=1e-9)


def test_the_converted_take_is_the_originals(pair: tuple[Path, Path]) -> None:
    original, moved = pair
    a, b = convert_file(original, ReaderOptions()), convert_file(moved, ReaderOptions())
    assert b.meta["mapping"] == a.meta["mapping"] == "mb"
    np.testing.assert_allclose(b.root_translation, a.root_translation, atol=1e-6)  # the pelvis's world position
    np.testing.assert_allclose(b.local_rotations, a.local_rotations, atol=1e-6)
    np.testing.assert_allclose(b.offsets, a.offsets, atol=1e-6)

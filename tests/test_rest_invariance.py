"""The rotations an import gives do not depend on the rest frames the source chose.

A rig may put each joint's rest frame anywhere (bandai2's zero pose lies along the
joints' own axes); the same motion then has other channel values and offsets. The
property: turn every joint's rest frame of a real take by a random rotation (bone
offsets along other axes, the same motion), write that rig as BVH (an independent
writer: scipy's Euler angles), read it back with a mapping that declares the frames,
and every joint lands within 0.5 cm and every local rotation within 1 deg of the
original import, the leaves' twist (head, wrists, ankles, feet) included.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from had_lightning.data.bvh import read_bvh
from had_lightning.data.cache import ReaderOptions, convert_file
from had_lightning.data.motion import Motion22, SourceMotion
from had_lightning.data.infer_mapping import detect_mapping
from had_lightning.data.mapping import load_mapping
from had_lightning.data.retarget import T_POSE_DIRECTIONS, apply_rest_frames
from had_lightning.data.sources import MotionItem
from had_lightning.geometry import JOINT_NAMES, PARENTS, Joint

BANDAI2_CLIP = "data/dataset-2_wave-both-hands_feminine_010.bvh"
CMU_TAKE = "cmu/bvh/mb/02_01.bvh"  # MotionBuilder skeleton, CMU units, 343 frames at 120 fps
MAX_POSITION_M = 0.005
MAX_ROTATION_DEG = 1.0


def _bandai2(mocap_root: Path) -> MotionItem:
    return MotionItem(take="bandai2", path=mocap_root / "bandai2" / "data.zip", member=BANDAI2_CLIP)


def _source(item: MotionItem | Path) -> tuple[SourceMotion, dict]:
    """The take in file units (cm or CMU units), and its bundled mapping as YAML data."""
    if isinstance(item, MotionItem):
        raw = read_bvh(item.name, unit=None, text=item.read_bytes().decode())
    else:
        raw = read_bvh(item, unit=None)
    mapping = detect_mapping(raw)
    from importlib import resources

    data = yaml.safe_load(resources.files("had_lightning.data").joinpath(f"mappings/{mapping.name}.yaml").read_text())
    return raw, data


def _turned(raw: SourceMotion, frames: dict[str, np.ndarray], seed: int) -> tuple[SourceMotion, dict[str, np.ndarray]]:
    """The same motion on a rig whose every joint frame is turned by a random R_j.

    With F_j the joint's declared T-pose frame (identity if none), the new rig has
    G''_j = G'_j R_j, so L''_j = R_parent^T L'_j R_j, offset''_j = R_parent^T offset'_j,
    and its T-pose frames are F_j R_j. End Sites keep their parent's frame.
    """
    skel = raw.skeleton
    turns = Rotation.random(len(skel.names), random_state=seed).as_matrix()  # (J, 3, 3)
    declared = np.zeros((len(skel.names), 3, 3))
    for j, (name, parent) in enumerate(zip(skel.names, skel.parents)):
        if name.endswith("_end"):
            turns[j] = turns[parent]
        declared[j] = frames.get(name, np.eye(3) if parent < 0 else declared[parent])
    parent_turns = np.stack([np.eye(3) if p < 0 else turns[p] for p in skel.parents])
    local = np.swapaxes(parent_turns, -1, -2) @ raw.local_rotations @ turns
    offsets = np.einsum("jba,jb->ja", parent_turns, skel.offsets)
    root = skel.parents.index(-1)
    offsets[root] = skel.offsets[root]
    turned = SourceMotion(
        skeleton=type(skel)(names=skel.names, parents=skel.parents, offsets=offsets),
        local_rotations=local, root_translation=raw.root_translation, fps=raw.fps, up_axis=raw.up_axis,
    )
    new_frames = {name: declared[j] @ turns[j] for j, name in enumerate(skel.names) if not name.endswith("_end")}
    return turned, new_frames


def _write_bvh(path: Path, motion: SourceMotion) -> None:
    """A BVH of ``motion`` (file units as given), ZXY rotation channels on every joint."""
    skel = motion.skeleton
    children = {j: [c for c, p in enumerate(skel.parents) if p == j] for j in range(len(skel.names))}
    lines = ["HIERARCHY"]
    order: list[int] = []

    def block(j: int, depth: int) -> None:
        pad = "  " * depth
        end = skel.names[j].endswith("_end") and not children[j]
        head = "End Site" if end else ("ROOT " if skel.parents[j] < 0 else "JOINT ") + skel.names[j]
        lines.append(pad + head)
        lines.append(pad + "{")
        lines.append(pad + "  OFFSET " + " ".join(f"{v:.9f}" for v in skel.offsets[j]))
        if not end:
            position = "Xposition Yposition Zposition " if skel.parents[j] < 0 else ""
            lines.append(pad + f"  CHANNELS {6 if position else 3} {position}Zrotation Xrotation Yrotation")
            order.append(j)
        for c in children[j]:
            block(c, depth + 1)
        lines.append(pad + "}")

    block(skel.parents.index(-1), 0)
    angles = Rotation.from_matrix(motion.local_rotations[:, order].reshape(-1, 3, 3)).as_euler("ZXY", degrees=True)
    angles = angles.reshape(motion.num_frames, len(order) * 3)
    rows = np.concatenate([motion.root_translation, angles], axis=1)
    lines += ["MOTION", f"Frames: {motion.num_frames}", f"Frame Time: {1.0 / motion.fps:.9f}"]
    lines += [" ".join(f"{v:.9f}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")


def _mapping_yaml(path: Path, base: dict, frames: dict[str, np.ndarray], unit: str) -> Path:
    data = {"name": "turned", "unit": unit, "joints": base["joints"],
            "rest_frames": {name: [[float(v) for v in frame[:, k]] for k in range(3)] for name, frame in frames.items()}}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _positions(motion: Motion22) -> np.ndarray:
    """(T, 22, 3) world joints: FK of the take on its own skeleton."""
    import torch

    from had_lightning.geometry import forward_kinematics

    fk = forward_kinematics(torch.from_numpy(motion.local_rotations), torch.from_numpy(motion.offsets),
                            torch.from_numpy(motion.root_translation))
    return fk.positions.numpy()


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = (np.einsum("...ij,...ij->...", a, b) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _round_trip(tmp_path: Path, item, unit: str, seed: int) -> tuple[float, float, float]:
    raw, base = _source(item)
    frames = load_mapping(base["name"]).rest_frames
    original = convert_file(item, ReaderOptions())
    turned, new_frames = _turned(raw, frames, seed)
    bvh = tmp_path / "turned.bvh"
    _write_bvh(bvh, turned)
    mapping = _mapping_yaml(tmp_path / "turned.yaml", base, new_frames, unit)
    again = convert_file(bvh, ReaderOptions(mappings=[str(mapping)]))
    assert again.meta["mapping"] == "turned" and again.num_frames == original.num_frames
    position = float(np.abs(np.linalg.norm(_positions(again) - _positions(original), axis=-1)).max())
    rotation = float(_angle_deg(again.local_rotations, original.local_rotations).max())
    # Without the declared frames the same file gives other rotations: the property bites.
    undeclared = dict(base, name="undeclared", unit=unit)
    undeclared.pop("rest_frames", None)
    (tmp_path / "undeclared.yaml").write_text(yaml.safe_dump(undeclared, sort_keys=False))
    naive = convert_file(bvh, ReaderOptions(mappings=[str(tmp_path / "undeclared.yaml")]))
    naive_rotation = float(_angle_deg(naive.local_rotations, original.local_rotations).max())
    return position, rotation, naive_rotation


@pytest.mark.parametrize("seed", [0, 1])
def test_cmu_take_in_randomly_turned_rest_frames(mocap_root: Path, tmp_path: Path, seed: int) -> None:
    position, rotation, naive = _round_trip(tmp_path, mocap_root / CMU_TAKE, "cmu", seed)
    print(f"\nCMU {CMU_TAKE}, seed {seed}: max joint {position * 100:.2g} cm, max local rotation {rotation:.2g} deg "
          f"(undeclared frames: {naive:.0f} deg)")
    assert position < MAX_POSITION_M and rotation < MAX_ROTATION_DEG
    assert naive > 20.0


@pytest.mark.parametrize("seed", [0, 1])
def test_bandai2_clip_in_randomly_turned_rest_frames(mocap_root: Path, tmp_path: Path, seed: int) -> None:
    position, rotation, naive = _round_trip(tmp_path, _bandai2(mocap_root), "cm", seed)
    print(f"\nbandai2 {BANDAI2_CLIP}, seed {seed}: max joint {position * 100:.2g} cm, max local rotation "
          f"{rotation:.2g} deg (undeclared frames: {naive:.0f} deg)")
    assert position < MAX_POSITION_M and rotation < MAX_ROTATION_DEG
    assert naive > 20.0


def test_bandai2_declared_frames_turn_its_zero_pose_into_the_t_pose(mocap_root: Path) -> None:
    """The bandai2 mapping's rest_frames are right: the rig they give rests in the T-pose."""
    item = _bandai2(mocap_root)
    raw = read_bvh(item.name, unit=None, text=item.read_bytes().decode())
    mapping = load_mapping("bandai2")
    rig = apply_rest_frames(raw, mapping).skeleton
    names = rig.names
    for target, direction in T_POSE_DIRECTIONS.items():
        joint, parent = mapping.points[JOINT_NAMES[target]], mapping.points[JOINT_NAMES[PARENTS[target]]]
        if joint.towards or parent.towards or target in (Joint.l_foot, Joint.r_foot):
            continue  # the virtual spine3, and the toes (the standard has them tilted down)
        path, j = np.zeros(3), names.index(joint.attach)
        while names[j] != parent.attach:
            path, j = path + rig.offsets[j], rig.parents[j]
        cos = path @ np.array(direction) / np.linalg.norm(path) / np.linalg.norm(direction)
        assert np.degrees(np.arccos(min(cos, 1.0))) < 25.0, JOINT_NAMES[target]
    raw_legs = raw.skeleton.offsets[raw.skeleton.names.index("LowerLeg_L")]
    assert abs(raw_legs[0]) > 0.9 * np.linalg.norm(raw_legs)  # in the file the shin lies along +x

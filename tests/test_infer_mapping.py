"""A mapping read from a skeleton's names and tree (``data/infer_mapping.py``), on real takes.

The bundled skeletons must come out as their hand-written mappings; a real take renamed into
another studio's conventions (the files nobody wrote a mapping for) must convert to exactly
the motion the original gives; a rig turned to face -Z, or with a twist joint in its forearm,
too; a skeleton whose names say nothing, or whose zero pose does not stand, is refused.
"""

from __future__ import annotations

import re
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from had_lightning import cli
from had_lightning.data.asfamc import read_amc
from had_lightning.data.bvh import read_bvh
from had_lightning.data.cache import ReaderOptions, convert_file
from had_lightning.data.infer_mapping import INFERRED_NAME, _Tree, infer_mapping, infer_points, read_name
from had_lightning.data.mapping import BUNDLED_MAPPINGS, load_mapping, mapping_dict, parse_mapping
from had_lightning.data.motion import MocapError, SourceMotion, SourceSkeleton
from had_lightning.data.retarget import Y_UP_TO_Z_UP, retarget
from had_lightning.data.units import unit_scale

MB_TAKE = "cmu/bvh/mb/02_01.bvh"
_JOINT_LINE = re.compile(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", re.M)


def _bandai2_skeleton(mocap_root: Path) -> SourceSkeleton:
    with zipfile.ZipFile(mocap_root / "bandai2/data.zip") as z:
        name = next(m for m in z.namelist() if m.endswith(".bvh"))
        return read_bvh(name, text=z.read(name).decode(), unit="cm").skeleton


@pytest.mark.parametrize("mapping, read", [
    ("mb", lambda root: read_bvh(root / MB_TAKE).skeleton),
    ("max", lambda root: read_bvh(root / "cmu/bvh/max/131_03.bvh").skeleton),
    ("daz", lambda root: read_bvh(root / "cmu/bvh/daz/standard.bvh").skeleton),
    ("asf", lambda root: read_amc(root / "cmu/asfamc/01/01_01.amc").skeleton),
    ("bandai2", _bandai2_skeleton),
])
def test_the_bundled_skeletons_read_as_their_mappings(mocap_root: Path, mapping: str, read) -> None:
    skeleton = read(mocap_root)
    assert infer_points(_Tree(skeleton)) == load_mapping(mapping).points  # every joint, virtual points too
    if mapping == "bandai2":  # its zero pose lies along the joints' axes: only rest_frames can say its T-pose
        with pytest.raises(MocapError, match="unknown skeleton .*zero pose does not stand"):
            infer_mapping(skeleton)
    else:  # these stand in their zero pose, facing +Z: nothing to turn
        assert infer_mapping(skeleton).rest_frames == {}


# The MotionBuilder take's joints as other studios name them (end sites keep '<parent>_end').
MB_JOINTS = ["Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LowerBack", "Spine", "Spine1",
             "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase",
             "LeftHandIndex1", "LThumb"]
CONVENTIONS = {
    "mixamo": ["mixamorig:Hips", "mixamorig:LeftHipJoint", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg",
               "mixamorig:LeftFoot", "mixamorig:LeftToeBase", "mixamorig:Spine", "mixamorig:Spine1",
               "mixamorig:Spine2", "mixamorig:Neck", "mixamorig:Neck1", "mixamorig:Head", "mixamorig:LeftShoulder",
               "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand", "mixamorig:LeftHandMiddle1",
               "mixamorig:LeftHandIndex1", "mixamorig:LeftHandThumb1"],
    "unreal": ["pelvis", "pelvis_side_l", "thigh_l", "calf_l", "foot_l", "ball_l", "spine_01", "spine_02", "spine_03",
               "neck_01", "neck_02", "head", "clavicle_l", "upperarm_l", "lowerarm_l", "hand_l", "middle_metacarpal_l",
               "index_01_l", "thumb_01_l"],
    "xsens": ["Pelvis", "LeftPelvis", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe", "L5", "L3", "T8", "Neck",
              "Neck2", "Head", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand", "LeftCarpus",
              "LeftFirstFinger", "LeftThumb"],
    "optitrack": ["Hip", "LHipJ", "LThigh", "LShin", "LFoot", "LToe", "Ab", "Spine", "Chest", "Neck", "Neck2", "Head",
                  "LShoulder", "LUArm", "LFArm", "LHand", "LFingers", "LIndex1", "LThumb1"],
    # 3ds Max Biped: names with spaces, as its BVH export writes them
    "biped": ["Bip01 Pelvis", "Bip01 L HipJoint", "Bip01 L Thigh", "Bip01 L Calf", "Bip01 L Foot", "Bip01 L Toe0",
              "Bip01 Spine", "Bip01 Spine1", "Bip01 Spine2", "Bip01 Neck", "Bip01 Neck1", "Bip01 Head",
              "Bip01 L Clavicle", "Bip01 L UpperArm", "Bip01 L Forearm", "Bip01 L Hand", "Bip01 L Finger0",
              "Bip01 L Finger1", "Bip01 L Finger2"],
    # Kinect: side last, ShoulderLeft is the upper arm, WristLeft the wrist before HandLeft
    "kinect": ["SpineBase", "PelvisLeft", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft", "SpineLow", "SpineMid",
               "SpineShoulder", "Neck", "NeckUpper", "Head", "CollarLeft", "ShoulderLeft", "ElbowLeft", "WristLeft",
               "HandLeft", "HandTipLeft", "ThumbLeft"],
    # Rigify names the head spine.006: the head is the end of the chain above the chest
    "rigify": ["DEF-hips", "DEF-pelvis.L", "DEF-thigh.L", "DEF-shin.L", "DEF-foot.L", "DEF-toe.L", "DEF-spine.001",
               "DEF-spine.002", "DEF-spine.003", "DEF-spine.004", "DEF-spine.005", "DEF-spine.006", "DEF-shoulder.L",
               "DEF-upper_arm.L", "DEF-forearm.L", "DEF-hand.L", "DEF-palm.02.L", "DEF-f_index.01.L",
               "DEF-thumb.01.L"],
    # SMPL's own names, as AMASS-to-BVH converters write them: L_Shoulder is the upper arm,
    # L_Collar the clavicle, L_Hip the thigh, L_Foot the toes, L_Hand after the wrist
    "smpl": ["Pelvis", "L_HipJoint", "L_Hip", "L_Knee", "L_Ankle", "L_Foot", "Spine1", "Spine2", "Spine3", "Neck",
             "Neck1", "Head", "L_Collar", "L_Shoulder", "L_Elbow", "L_Wrist", "L_Hand", "L_Index1", "L_Thumb1"],
}


def _right(name: str, convention: str) -> str:
    """The right side's name of a left joint in a convention."""
    swaps = [("Left", "Right"), ("_L_", "_R_"), (" L ", " R "), (r"\.L", ".R"), ("_l$", "_r")]
    swaps += [("^L(?=[A-Z])", "R")] if convention in ("optitrack", "mb") else []
    swaps += [("^L_", "R_")] if convention == "smpl" else []
    for left, right in swaps:
        if re.search(left, name):
            return re.sub(left, right, name, count=1)
    return name


def _renamed(text: str, convention: str) -> str:
    table = dict(zip(MB_JOINTS, CONVENTIONS[convention]))
    for left, new in list(table.items()):
        if _right(left, "mb") != left:
            table[_right(left, "mb")] = _right(new, convention)
    names = _JOINT_LINE.findall(text)
    assert {n for _, n in names} == set(table), "every joint of the take is renamed"
    assert len(set(table.values())) == len(table)
    return _JOINT_LINE.sub(lambda m: m.group(1) + table[m.group(2)], text)


@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_other_studios_names_read_the_same_motion(mocap_root: Path, tmp_path: Path, convention: str) -> None:
    original = mocap_root / MB_TAKE
    renamed = tmp_path / f"{convention}.bvh"
    renamed.write_text(_renamed(original.read_text(), convention))
    expected = convert_file(original, ReaderOptions())
    names = set(read_bvh(renamed).skeleton.names)
    assert not any(load_mapping(m).source_joints <= names for m in BUNDLED_MAPPINGS)  # nobody wrote it a mapping
    got = convert_file(renamed, ReaderOptions())
    assert got.meta["mapping"] == INFERRED_NAME
    np.testing.assert_array_equal(got.local_rotations, expected.local_rotations)
    np.testing.assert_array_equal(got.root_translation, expected.root_translation)
    np.testing.assert_array_equal(got.offsets, expected.offsets)


@pytest.mark.parametrize("name, side, part", [
    ("mixamorig:LeftForeArm", "l", "forearm"), ("Bip01 R Thigh", "r", "thigh"), ("upperarm_l", "l", "upperarm"),
    ("lShldr", "l", "shldr"), ("LFArm", "l", "farm"), ("lhumerus", "l", "humerus"), ("Spine1", None, "spine"),
    ("DEF-forearm.R.001", "r", "forearm"), ("RightHandIndex1", "r", "handindex"), ("lowerback", None, "lowerback"),
    ("Hand_L", "l", "hand"), ("rtibia", "r", "tibia"), ("LeftUpLeg", "l", "upleg"), ("skull", None, "skull"),
])
def test_a_name_reads_as_side_and_part(name: str, side: str | None, part: str) -> None:
    assert read_name(name)[:2] == (side, part)


def _turned(motion: SourceMotion, frame: np.ndarray) -> SourceMotion:
    """The same world motion on a rig whose zero pose is turned by frame^T (facing -Z for a half turn):
    the inverse of ``retarget.apply_rest_frames`` with ``frame`` on every joint."""
    local = frame.T @ motion.local_rotations @ frame
    local[:, 0] = motion.local_rotations[:, 0] @ frame
    offsets = motion.skeleton.offsets @ frame  # each row: frame^T v
    offsets[0] = motion.skeleton.offsets[0]
    return replace(motion, skeleton=replace(motion.skeleton, offsets=offsets), local_rotations=local)


def test_a_rig_facing_minus_z_is_turned_by_its_root(mocap_root: Path) -> None:
    motion = read_bvh(mocap_root / MB_TAKE)
    half_turn = np.diag([-1.0, 1.0, -1.0])  # about Y
    turned = _turned(motion, half_turn)
    mapping = infer_mapping(turned.skeleton)
    assert set(mapping.rest_frames) == {"Hips"}
    np.testing.assert_array_equal(mapping.rest_frames["Hips"], half_turn)
    expected = retarget(motion, load_mapping("mb"))
    got = retarget(turned, mapping)
    np.testing.assert_allclose(got.local_rotations, expected.local_rotations, atol=1e-9)
    np.testing.assert_allclose(got.offsets, expected.offsets, atol=1e-9)
    np.testing.assert_allclose(got.root_translation, expected.root_translation, atol=1e-9)
    # Without the turn the same points give another body: the frame is what makes it right.
    unturned = retarget(turned, replace(mapping, rest_frames={}))
    assert np.abs(unturned.local_rotations - expected.local_rotations).max() > 0.5
    quarter = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # facing +X
    np.testing.assert_array_equal(infer_mapping(_turned(motion, quarter).skeleton).rest_frames["Hips"], quarter)


def test_a_z_up_file_is_stood_up_by_its_root(mocap_root: Path) -> None:
    motion = read_bvh(mocap_root / MB_TAKE, unit=None)  # file units: the unit is judged below
    turn = Y_UP_TO_Z_UP  # the same take written Z-up: every offset, rotation and the path turned
    z_up = replace(motion, skeleton=replace(motion.skeleton, offsets=motion.skeleton.offsets @ turn.T),
                   local_rotations=turn @ motion.local_rotations @ turn.T, root_translation=motion.root_translation @ turn.T)
    mapping = infer_mapping(z_up.skeleton)
    assert mapping.up_axis == "z" and mapping.points == load_mapping("mb").points
    np.testing.assert_array_equal(mapping.rest_frames["Hips"], turn.T)  # rows: left +X, up +Z, forward -Y
    assert unit_scale(replace(z_up, up_axis="z"), "auto", "z_up.bvh") == unit_scale(motion, "auto", "02_01.bvh")
    expected, got = retarget(motion, load_mapping("mb")), retarget(z_up, mapping)
    np.testing.assert_allclose(got.local_rotations, expected.local_rotations, atol=1e-9)
    np.testing.assert_allclose(got.root_translation, expected.root_translation, atol=1e-9)
    assert parse_mapping(mapping_dict(mapping)).up_axis == "z"


def _with_twist_joint(motion: SourceMotion, parent: str, child: str, name: str) -> SourceMotion:
    """A joint ``name`` half-way along the bone parent -> child, never rotating: the same world motion."""
    skel = motion.skeleton
    p, c = skel.names.index(parent), skel.names.index(child)
    at = p + 1  # right after its parent: parents still come before children
    old_to_new = [j if j < at else j + 1 for j in range(len(skel.names))]
    parents = [-1 if q < 0 else old_to_new[q] for q in skel.parents]
    parents[c] = at
    parents.insert(at, p)
    offsets = skel.offsets.copy()
    offsets[c] = skel.offsets[c] / 2
    offsets = np.insert(offsets, at, skel.offsets[c] / 2, axis=0)
    eye = np.broadcast_to(np.eye(3), (motion.num_frames, 1, 3, 3))
    local = np.concatenate([motion.local_rotations[:, :at], eye, motion.local_rotations[:, at:]], axis=1)
    names = skel.names[:at] + [name] + skel.names[at:]
    return replace(motion, skeleton=SourceSkeleton(names=names, parents=parents, offsets=offsets), local_rotations=local)


def test_a_twist_joint_in_the_forearm_is_stepped_over(mocap_root: Path) -> None:
    motion = read_bvh(mocap_root / MB_TAKE)
    twisted = _with_twist_joint(motion, "LeftForeArm", "LeftHand", "LeftForeArmTwist")
    mapping = infer_mapping(twisted.skeleton)
    assert mapping.points == load_mapping("mb").points  # the elbow is the forearm, not its twist helper
    expected, got = retarget(motion, load_mapping("mb")), retarget(twisted, mapping)
    np.testing.assert_allclose(got.local_rotations, expected.local_rotations, atol=1e-9)
    np.testing.assert_allclose(got.offsets, expected.offsets, atol=1e-12)


def test_what_cannot_be_read_is_refused_with_the_reason(mocap_root: Path) -> None:
    skel = read_bvh(mocap_root / MB_TAKE).skeleton
    opaque = replace(skel, names=[f"J{i:02d}" for i in range(len(skel.names))])
    with pytest.raises(MocapError, match="unknown skeleton .*no joint is named like a left wrist.*--mapping"):
        infer_mapping(opaque, "opaque.bvh")
    one_hand = replace(skel, names=[n.replace("RightHand", "RightPaw") for n in skel.names])
    with pytest.raises(MocapError, match="like a right wrist"):
        infer_mapping(one_hand)
    swapped = {"LeftHand": "RightHand", "RightHand": "LeftHand"}  # hands named for the other side
    crossed = replace(skel, names=[swapped.get(n, n) for n in skel.names])
    with pytest.raises(MocapError, match="left and right point opposite ways"):
        infer_mapping(crossed)
    lying = replace(skel, offsets=skel.offsets @ np.array([[0.0, -1, 0], [1.0, 0, 0], [0, 0, 1.0]]))  # head along +x
    with pytest.raises(MocapError, match="zero pose does not stand"):
        infer_mapping(lying)


def test_data_mapping_prints_yaml_that_reads_the_same(mocap_root: Path, tmp_path: Path, capsys) -> None:
    src = tmp_path / "src"
    src.mkdir()
    take = src / "unreal.bvh"
    take.write_text(_renamed((mocap_root / MB_TAKE).read_text(), "unreal"))
    out = tmp_path / "unreal.yaml"
    assert cli.main(["data", "mapping", str(take), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == out.read_text() and printed.startswith(f"# {take}: inferred from its joint names")
    data = yaml.safe_load(printed)
    assert data["joints"]["l_elbow"] == "lowerarm_l" and data["joints"]["spine1"] == "spine_01"
    assert parse_mapping(data).points == infer_mapping(read_bvh(take).skeleton).points
    # Edited and passed back with --mapping, it is the user's mapping: used as written.
    data["name"] = "my_rig"
    edited = tmp_path / "my_rig.yaml"
    edited.write_text(yaml.safe_dump(data))
    yours = convert_file(take, ReaderOptions(mappings=[str(edited)]))
    assert yours.meta["mapping"] == "my_rig"
    np.testing.assert_array_equal(yours.local_rotations, convert_file(take, ReaderOptions()).local_rotations)
    assert cli.main(["data", "mapping", str(take), "--mapping", str(edited)]) == 0
    assert "your mapping" in capsys.readouterr().out
    # A turned rig's frame goes out as words and comes back as the same matrix.
    frames = {"Hips": np.diag([-1.0, 1.0, -1.0])}
    mapping = replace(load_mapping("mb"), rest_frames=frames)
    written = mapping_dict(mapping)
    assert written["rest_frames"] == {"Hips": ["right", "up", "back"]}
    np.testing.assert_array_equal(parse_mapping(written).rest_frames["Hips"], frames["Hips"])
    # prepare says which takes it read with an inferred mapping.
    code = cli.main(["data", "prepare", "--source", str(src), "--out", str(tmp_path / "cache"), "--all-split", "train",
                     "--quiet"])
    err = capsys.readouterr().err
    assert code == 0 and "1 take(s) on a skeleton no mapping names" in err and "data mapping FILE" in err
    assert cli.main(["data", "mapping", str(tmp_path / "missing.bvh")]) == 2

"""The mocap readers on the real CMU files and on tiny hand-made ones.

Each test here is built to catch a specific wrong reader: a swapped Euler order, a
wrong unit, an ASF rotation read in the BVH sense, a lost End Site, a wrong frame rate.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import torch

from had_lightning.data.amass import read_amass, read_smplh_rest_joints
from had_lightning.data.asfamc import CMU_AMC_FPS, read_amc, read_asf
from had_lightning.data.bvh import METRES_PER_UNIT, read_bvh
from had_lightning.data.source_fk import source_forward_kinematics
from had_lightning.geometry import JOINT_NAMES, PARENTS, axis_angle_to_matrix

CMU_UNIT_M = METRES_PER_UNIT["CMU units"]  # 0.056444 m
CM = 0.01
#: MotionBuilder BVH joint <-> ASF joint (the joint at the ASF bone's start).
MB_TO_ASF_LOWER = {
    "Hips": "root", "LeftUpLeg": "lfemur", "LeftLeg": "ltibia", "LeftFoot": "lfoot", "LeftToeBase": "ltoes",
    "RightUpLeg": "rfemur", "RightLeg": "rtibia", "RightFoot": "rfoot", "RightToeBase": "rtoes",
    "Spine": "upperback", "Spine1": "thorax",
}
MB_TO_ASF_UPPER = {
    "Head": "head", "LeftArm": "lhumerus", "LeftForeArm": "lradius", "LeftHand": "lwrist",
    "RightArm": "rhumerus", "RightForeArm": "rradius", "RightHand": "rwrist",
}
HEAD = {"asf": "head", "mb": "Head", "max": "Head", "daz": "head"}
FEET = {
    "asf": ("lfoot", "rfoot", "ltoes", "rtoes", "ltoes_end", "rtoes_end"),
    "mb": ("LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase", "LeftToeBase_end", "RightToeBase_end"),
    "max": ("LeftAnkle", "RightAnkle", "LeftToe", "RightToe", "LeftToe_end", "RightToe_end"),
    "daz": ("lFoot", "rFoot", "lFoot_end", "rFoot_end"),
}
#: CMU conversions open with a synthetic reference frame and Daz files blend out of it
#: over ~5 frames; the floor and head checks start after them.
LEAD_IN_FRAMES = 10
EARLY_FRAMES = 120  # one second at 120 fps: the floor estimate of the sinking check
Y = 1  # the up axis of every CMU file


def _read(mocap_root: Path, relative: str):
    path = mocap_root / "cmu" / relative
    return read_amc(path) if path.suffix == ".amc" else read_bvh(path)


def _kind(relative: str) -> str:
    return "asf" if relative.endswith(".amc") else relative.split("/")[1]


# --- (a) the same take in two formats --------------------------------------------------


def test_mb_bvh_and_asf_amc_of_one_take_agree(mocap_root: Path) -> None:
    bvh = read_bvh(mocap_root / "cmu/bvh/mb/01_01.bvh")
    amc = read_amc(mocap_root / "cmu/asfamc/01/01_01.amc")
    bvh_rot, bvh_pos = source_forward_kinematics(bvh)
    _, amc_pos = source_forward_kinematics(amc)
    lower_b = [bvh.skeleton.index(n) for n in MB_TO_ASF_LOWER]
    lower_a = [amc.skeleton.index(n) for n in MB_TO_ASF_LOWER.values()]

    def lower_error(shift: int) -> float:  # BVH frame t + shift <-> AMC frame t
        t = np.arange(max(0, -shift), min(amc.num_frames, bvh.num_frames - shift))
        return float(np.linalg.norm(bvh_pos[t + shift][:, lower_b] - amc_pos[t][:, lower_a], axis=-1).mean())

    shift = min(range(-2, 3), key=lower_error)
    # The BVH has one frame more: frame 0 is a synthetic T-pose, frame k is AMC frame k.
    assert (bvh.num_frames, amc.num_frames, shift) == (2752, 2751, 1)
    b, a = bvh_pos[shift:], amc_pos  # (2751, J, 3) each
    lower = np.linalg.norm(b[:, lower_b] - a[:, lower_a], axis=-1)
    # The MB conversion drops ASF's thorax bone (its Neck and shoulders sit at thorax
    # *start*, offset 0): everything above is 2.06 units = 11.7 cm short. Put the bone back.
    asf = read_asf(mocap_root / "cmu/asfamc/01/01.asf")
    thorax = asf.bone("thorax").vector * asf.metres_per_unit  # (3,) m, rest, global axes
    spine1 = bvh_rot[shift:, bvh.skeleton.index("Spine1")]  # (T, 3, 3) = ASF thorax's G
    upper_b = [bvh.skeleton.index(n) for n in MB_TO_ASF_UPPER]
    upper_a = [amc.skeleton.index(n) for n in MB_TO_ASF_UPPER.values()]
    raw_upper = np.linalg.norm(b[:, upper_b] - a[:, upper_a], axis=-1)
    fixed = b[:, upper_b] + np.einsum("tij,j->ti", spine1, thorax)[:, None]
    upper = np.linalg.norm(fixed - a[:, upper_a], axis=-1)
    print(
        f"\nMB vs ASF 01_01 (BVH frame k = AMC frame k, k >= 1): lower body + spine mean "
        f"{lower.mean() / CM:.5f} cm, max {lower.max() / CM:.5f} cm; upper body with thorax "
        f"restored mean {upper.mean() / CM:.5f} cm, max {upper.max() / CM:.5f} cm; as written "
        f"{raw_upper.mean() / CM:.3f} cm"
    )
    assert lower.mean() < 0.1 * CM and lower.max() < 0.5 * CM
    assert upper.mean() < 0.1 * CM and upper.max() < 0.5 * CM
    np.testing.assert_allclose(raw_upper, np.linalg.norm(thorax), atol=1e-4)


# --- (b) rigid bones -------------------------------------------------------------------


@pytest.mark.parametrize(
    "relative", ["bvh/mb/01_01.bvh", "bvh/max/131_01.bvh", "bvh/daz/salsa/01.bvh", "asfamc/02/02_01.amc"]
)
def test_bone_lengths_are_constant(mocap_root: Path, relative: str) -> None:
    motion = _read(mocap_root, relative)
    _, positions = source_forward_kinematics(motion)
    parents = np.array(motion.skeleton.parents)
    child = np.flatnonzero(parents >= 0)
    lengths = np.linalg.norm(positions[:, child] - positions[:, parents[child]], axis=-1)  # (T, J-1)
    rest = np.linalg.norm(motion.skeleton.offsets[child], axis=-1)  # (J-1,)
    np.testing.assert_allclose(lengths, np.broadcast_to(rest, lengths.shape), rtol=0, atol=1e-6)


# --- (c), (d) a person standing on a floor -----------------------------------------------


def _foot_heights(motion, kind: str) -> np.ndarray:
    """(T,) height of the lowest foot joint in each frame, metres."""
    _, positions = source_forward_kinematics(motion)
    feet = [motion.skeleton.index(n) for n in FEET[kind]]
    return positions[:, feet, Y].min(axis=1)


@pytest.mark.parametrize("relative", ["asfamc/02/02_01.amc", "bvh/mb/02_01.bvh", "bvh/daz/salsa/04.bvh"])
def test_head_height_of_a_standing_person(mocap_root: Path, relative: str) -> None:
    motion = _read(mocap_root, relative)
    kind = _kind(relative)
    _, positions = source_forward_kinematics(motion)
    floor = _foot_heights(motion, kind)[LEAD_IN_FRAMES:].min()
    head = positions[LEAD_IN_FRAMES:, motion.skeleton.index(HEAD[kind]), Y] - floor
    assert 1.4 < np.median(head) < 1.9, np.median(head)


@pytest.mark.parametrize(
    "relative", ["asfamc/02/02_01.amc", "bvh/mb/02_01.bvh", "bvh/max/131_03.bvh", "bvh/daz/salsa/14.bvh"]
)
def test_feet_do_not_sink_below_the_floor(mocap_root: Path, relative: str) -> None:
    feet = _foot_heights(_read(mocap_root, relative), _kind(relative))[LEAD_IN_FRAMES:]
    floor = feet[:EARLY_FRAMES].min()
    assert feet.min() > floor - 0.05, floor - feet.min()


# --- (e) Euler order from the file -------------------------------------------------------


def _rx(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
0 0 0 0 0 0 0 0 0
10 20 30 30 45 60 15 25 35
"""


def test_channel_order_is_read_per_joint(tmp_path: Path) -> None:
    path = tmp_path / "tiny.bvh"
    path.write_text(TINY_BVH)
    motion = read_bvh(path, unit_scale=1.0)
    assert motion.skeleton.names == ["Hips", "Chest", "Chest_end"]
    assert motion.skeleton.parents == [-1, 0, 1]
    assert motion.fps == 25.0 and motion.up_axis == "y"
    hips = _rz(30) @ _rx(45) @ _ry(60)  # Zrotation Xrotation Yrotation, first listed outermost
    chest = _ry(15) @ _rx(25) @ _rz(35)
    np.testing.assert_allclose(motion.local_rotations[1, 0], hips, atol=1e-12)
    np.testing.assert_allclose(motion.local_rotations[1, 1], chest, atol=1e-12)
    np.testing.assert_allclose(motion.local_rotations[:, 2], np.broadcast_to(np.eye(3), (2, 3, 3)))
    np.testing.assert_allclose(motion.local_rotations[0], np.broadcast_to(np.eye(3), (3, 3, 3)))
    # The position channels replace the root's OFFSET (1 2 3), as MotionBuilder and Blender read them.
    np.testing.assert_allclose(motion.root_translation, [[0, 0, 0], [10, 20, 30]])
    _, positions = source_forward_kinematics(motion)
    np.testing.assert_allclose(positions[0], [[0, 0, 0], [0, 10, 0], [0, 15, 0]])
    end = np.array([10, 20, 30]) + hips @ [0, 10, 0] + hips @ chest @ [0, 5, 0]
    np.testing.assert_allclose(positions[1, 2], end, atol=1e-12)
    assert not np.allclose(hips, _rz(30) @ _ry(60) @ _rx(45))  # the order is not a no-op here


def test_constant_position_channels_below_the_root_replace_the_offset(tmp_path: Path) -> None:
    text = TINY_BVH.replace(
        "CHANNELS 3 Yrotation Xrotation Zrotation", "CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation"
    )
    text = text.replace("0 0 0 0 0 0 0 0 0\n", "0 0 0 0 0 0 1 0 0 0 0 0\n").replace("30 45 60 15", "30 45 60 1 0 0 15")
    path = tmp_path / "positions.bvh"
    path.write_text(text)
    motion = read_bvh(path, unit_scale=0.5)
    np.testing.assert_allclose(motion.skeleton.offsets[1], [0.5, 0, 0])  # channels (1, 0, 0), not OFFSET 0 10 0


# --- (f) the Daz files: centimetres, ZXY, End Sites, header rates --------------------------


@pytest.mark.parametrize(("relative", "fps"), [("bvh/daz/salsa/01.bvh", 60.0), ("bvh/daz/indian/04.bvh", 120.0)])
def test_daz_files_read_in_metres_at_their_header_rate(mocap_root: Path, relative: str, fps: float) -> None:
    path = mocap_root / "cmu" / relative
    start, start_cpu = time.perf_counter(), time.process_time()
    motion = read_bvh(path, skeleton_kind="daz")
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - start_cpu
    print(
        f"\n{relative}: {path.stat().st_size / 1e6:.1f} MB, {motion.num_frames} frames read in "
        f"{seconds * 1000:.0f} ms ({cpu_seconds * 1000:.0f} ms CPU)"
    )
    assert motion.fps == fps and motion.skeleton_kind == "daz" and motion.up_axis == "y"
    names = motion.skeleton.names
    daz_joints = {"hip", "abdomen", "chest", "neck", "head", "lShldr", "lForeArm", "lHand", "lThigh", "lShin", "lFoot"}
    assert daz_joints <= set(names)
    assert {"lFoot_end", "rFoot_end", "leftEye_end"} <= set(names)
    # centimetres guessed: the thigh is about 40 cm long, in metres
    assert 0.3 < np.linalg.norm(motion.skeleton.offsets[names.index("lShin")]) < 0.55
    # Zrotation Xrotation Yrotation on lShldr: compare with the raw numbers of frame 1
    text = path.read_text()
    channels_before = _channel_count_before(text, "lShldr")
    first_frame = text.split("Frame Time:")[1].splitlines()[2].split()
    z, x, y = (float(v) for v in first_frame[channels_before : channels_before + 3])
    np.testing.assert_allclose(motion.local_rotations[1, names.index("lShldr")], _rz(z) @ _rx(x) @ _ry(y), atol=1e-12)
    assert read_bvh(path, fps=30.0).fps == 30.0


def _channel_count_before(text: str, joint: str) -> int:
    """Columns in a MOTION row before ``joint``'s channels (hierarchy order)."""
    count = 0
    for line in text.split("MOTION")[0].splitlines():
        words = line.split()
        if words[:2] == ["JOINT", joint]:
            return count
        if words and words[0] == "CHANNELS":
            count += int(words[1])
    raise AssertionError(joint)


@pytest.mark.parametrize(
    ("relative", "scale"),
    [("bvh/mb/02_01.bvh", CMU_UNIT_M), ("bvh/max/131_01.bvh", CMU_UNIT_M), ("bvh/daz/standard.bvh", 0.01)],
)
def test_length_unit_is_guessed_from_the_rest_height(mocap_root: Path, relative: str, scale: float) -> None:
    guessed = read_bvh(mocap_root / "cmu" / relative)
    given = read_bvh(mocap_root / "cmu" / relative, unit_scale=scale)
    np.testing.assert_allclose(guessed.skeleton.offsets, given.skeleton.offsets)
    np.testing.assert_allclose(guessed.root_translation, given.root_translation)


def test_unit_guess_in_metres(tmp_path: Path) -> None:
    scaled = TINY_BVH.replace("OFFSET 0 10 0", "OFFSET 0 1.0 0").replace("OFFSET 0 5 0", "OFFSET 0 0.7 0")
    (tmp_path / "m.bvh").write_text(scaled)
    assert read_bvh(tmp_path / "m.bvh").skeleton.offsets[1, 1] == pytest.approx(1.0)


# --- ASF/AMC ------------------------------------------------------------------------------


def test_asf_skeleton_of_subject_01(mocap_root: Path) -> None:
    asf = read_asf(mocap_root / "cmu/asfamc/01/01.asf")
    assert len(asf.bones) == 30
    assert asf.metres_per_unit == pytest.approx(0.0254 / 0.45)
    assert asf.bone("lfemur").dof == ("rx", "ry", "rz") and asf.bone("lwrist").dof == ("ry",)
    assert asf.root_order == ("tx", "ty", "tz", "rx", "ry", "rz")


def test_zero_dofs_reproduce_the_asf_rest_pose(mocap_root: Path, tmp_path: Path) -> None:
    asf = read_asf(mocap_root / "cmu/asfamc/01/01.asf")
    lines = ["1", "root 0 0 0 0 0 0"] + [f"{b.name}" + " 0" * len(b.dof) for b in asf.bones if b.dof]
    (tmp_path / "rest.amc").write_text("\n".join([":FULLY-SPECIFIED", ":DEGREES", *lines]) + "\n")
    motion = read_amc(tmp_path / "rest.amc", asf)
    assert motion.fps == CMU_AMC_FPS and motion.skeleton_kind == "asf"
    identity = np.broadcast_to(np.eye(3), motion.local_rotations[0].shape)
    np.testing.assert_allclose(motion.local_rotations[0], identity, atol=1e-12)
    _, positions = source_forward_kinematics(motion)
    # bone end = bone start + direction * length, walking the ASF hierarchy
    ends = {"root": np.zeros(3)}
    for bone in asf.bones:
        ends[bone.name] = ends[bone.parent] + bone.vector * asf.metres_per_unit
    names = motion.skeleton.names
    for bone in asf.bones:
        np.testing.assert_allclose(positions[0, names.index(bone.name)], ends[bone.parent], atol=1e-12)
    np.testing.assert_allclose(positions[0, names.index("ltoes_end")], ends["ltoes"], atol=1e-12)


def test_amc_finds_its_asf_beside_it(mocap_root: Path) -> None:
    path = mocap_root / "cmu/asfamc/02/02_01.amc"
    start = time.perf_counter()
    beside = read_amc(path)
    print(f"\n02_01.amc: {beside.num_frames} frames in {(time.perf_counter() - start) * 1000:.0f} ms")
    given = read_amc(path, mocap_root / "cmu/asfamc/02/02.asf", fps=60.0)
    np.testing.assert_array_equal(beside.local_rotations, given.local_rotations)
    assert beside.fps == 120.0 and given.fps == 60.0
    assert beside.skeleton.names[0] == "root" and len(beside.skeleton.names) == 38


# --- (g) AMASS -----------------------------------------------------------------------------


def _smplh_parents() -> np.ndarray:
    """SMPL's 22 body parents, then 2 x 5 fingers of 3 joints hung off the wrists (52)."""
    hands = []
    for k in range(30):
        wrist = 20 if k < 15 else 21  # l_wrist, r_wrist
        hands.append(wrist if k % 3 == 0 else 22 + k - 1)
    parents = np.array(list(PARENTS) + hands, dtype=np.int64)
    parents[0] = 2**32 - 1  # how the real files store the root's missing parent
    return parents.astype(np.uint32)


def write_tiny_smplh(path: Path, rng: np.random.Generator, parents: np.ndarray | None = None) -> dict:
    vertices, joints = 40, 52
    regressor = rng.random((joints, vertices))
    regressor /= regressor.sum(axis=1, keepdims=True)  # each joint a convex mix of vertices
    model = {
        "v_template": rng.normal(scale=0.5, size=(vertices, 3)),
        "J_regressor": regressor,
        "kintree_table": np.stack([_smplh_parents() if parents is None else parents, np.arange(joints)]),
        "f": np.zeros((1, 3), dtype=np.int64),
    }
    np.savez(path, **model)
    return model


def test_amass_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    model = write_tiny_smplh(tmp_path / "model.npz", rng)
    rest = read_smplh_rest_joints(tmp_path / "model.npz")
    np.testing.assert_allclose(rest, model["J_regressor"][:22] @ model["v_template"])

    frames = 5
    poses = rng.normal(scale=0.4, size=(frames, 156))
    trans = rng.normal(size=(frames, 3))
    np.savez(tmp_path / "take_poses.npz", poses=poses, trans=trans, mocap_framerate=np.array(60.0), betas=np.zeros(16))
    motion = read_amass(tmp_path / "take_poses.npz", rest)
    assert motion.fps == 60.0 and motion.up_axis == "z" and motion.skeleton_kind == "amass"
    assert motion.skeleton.names == list(JOINT_NAMES) and motion.skeleton.parents == list(PARENTS)
    expected = axis_angle_to_matrix(torch.from_numpy(poses[:, :66].reshape(frames, 22, 3))).numpy()
    np.testing.assert_allclose(motion.local_rotations, expected)
    global_rot, positions = source_forward_kinematics(motion)
    # SMPL: pelvis = rest pelvis + trans; a joint under a rotated root only
    np.testing.assert_allclose(positions[:, 0], rest[0] + trans, atol=1e-12)
    np.testing.assert_allclose(positions[0, 1], rest[0] + trans[0] + expected[0, 0] @ (rest[1] - rest[0]), atol=1e-12)
    # and with every rotation zero the rest joints come back, shifted by trans
    np.savez(tmp_path / "rest_poses.npz", poses=np.zeros((2, 156)), trans=trans[:2], mocap_framerate=np.array(120.0))
    _, rest_positions = source_forward_kinematics(read_amass(tmp_path / "rest_poses.npz", rest, fps=30.0))
    np.testing.assert_allclose(rest_positions, rest[None] + trans[:2, None], atol=1e-12)
    assert read_amass(tmp_path / "rest_poses.npz", rest, fps=30.0).fps == 30.0


def test_smplh_model_with_a_sparse_regressor(tmp_path: Path) -> None:
    scipy_sparse = pytest.importorskip("scipy.sparse")
    rng = np.random.default_rng(1)
    model = write_tiny_smplh(tmp_path / "dense.npz", rng)
    sparse = dict(model, J_regressor=np.array(scipy_sparse.csc_matrix(model["J_regressor"]), dtype=object))
    np.savez(tmp_path / "sparse.npz", **sparse)
    dense = read_smplh_rest_joints(tmp_path / "dense.npz")
    np.testing.assert_allclose(read_smplh_rest_joints(tmp_path / "sparse.npz"), dense)


def test_amass_smplx_rate_key_and_extra_arrays(tmp_path: Path) -> None:
    # The SMPL-X release names the rate mocap_frame_rate; an object array we never read
    # (some files pickle their metadata) must not stop the read.
    path = tmp_path / "smplx_take_stageii.npz"
    meta = np.array({"a": 1}, dtype=object)
    np.savez(path, poses=np.zeros((3, 165)), trans=np.zeros((3, 3)), mocap_frame_rate=np.array(120.0), meta=meta)
    assert read_amass(path, np.zeros((22, 3))).fps == 120.0

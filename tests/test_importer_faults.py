"""Every broken input raises ``MocapError`` with one line naming the file and the fault."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from had_lightning.data.amass import read_amass, read_smplh_rest_joints
from had_lightning.data.asfamc import read_amc, read_asf
from had_lightning.data.bvh import read_bvh
from had_lightning.data.motion import MocapError

GOOD_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 100 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 70 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 5 0 0 0 10 0
2 90 0 10 0 0 0 20 0
"""


def _fault(path: Path, read) -> str:
    """Run ``read`` and return its one-line ``MocapError`` message, checking it names ``path``."""
    with pytest.raises(MocapError) as caught:
        read(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(str(path)) and caught.value.path == str(path)
    return message


def _bvh(tmp_path: Path, text: str, name: str = "broken.bvh") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_good_bvh_reads(tmp_path: Path) -> None:
    motion = read_bvh(_bvh(tmp_path, GOOD_BVH, "good.bvh"))  # cm guessed from the 1.7 m height
    assert motion.num_frames == 3 and motion.fps == 30.0
    np.testing.assert_allclose(motion.skeleton.offsets[1], [0, 1.0, 0])


@pytest.mark.parametrize(
    ("text", "fault"),
    [
        ("", "empty file"),
        ("  \n\n", "empty file"),
        (GOOD_BVH[: GOOD_BVH.index("End Site")], "truncated: no MOTION"),
        (GOOD_BVH.split("MOTION")[0] + "MOTION\n", "truncated or malformed: MOTION has no 'Frames:'"),
        (GOOD_BVH.replace("  }\n}\nMOTION", "MOTION"), "truncated: 2 joint block(s) not closed"),
        (GOOD_BVH[:-8], "truncated: last frame (2) has 6 of 9 values"),
        (GOOD_BVH.replace("1 90 0 5 0 0 0 10 0", "1 90 0 5 0 0 0 10 0 4 4"), "frame 1 has 11 values, expected 9"),
        (GOOD_BVH.replace("Frames: 3", "Frames: 4"), "header says Frames: 4 but the data has 3 frames"),
        (GOOD_BVH.replace("1 90 0 5", "1 nan 0 5"), "non-finite value nan in frame 1"),
        (GOOD_BVH.replace("2 90 0 10", "2 90 inf 10"), "non-finite value inf in frame 2"),
        (GOOD_BVH.replace("1 90 0 5", "1 9o 0 5"), "non-numeric value"),
        (GOOD_BVH.replace("Frame Time: 0.0333333", "Frame Time: 0"), "non-positive Frame Time 0"),
        (GOOD_BVH.replace("Frame Time: 0.0333333", "Frame Time: -0.01"), "non-positive Frame Time -0.01"),
        (GOOD_BVH.replace("Xrotation Yrotation\n    End", "Xrotation Wrotation\n    End"), "unknown channel 'Wrotation'"),
        (GOOD_BVH.replace("ROOT Hips", "ROOTS Hips"), "unexpected 'ROOTS'"),
        ("HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.01\n", "no ROOT joint"),
    ],
)
def test_broken_bvh(tmp_path: Path, text: str, fault: str) -> None:
    assert fault in _fault(_bvh(tmp_path, text), read_bvh)


def test_moving_position_channels_below_the_root(tmp_path: Path) -> None:
    """BVH allows position channels on any joint: a moving one is that joint's local translation (issue #24)."""
    from had_lightning.data.source_fk import source_forward_kinematics

    text = GOOD_BVH.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Xposition Zrotation")
    for old, new in ((" 0 0 0 0\n", " 0 0 0 0 0\n"), (" 0 10 0\n", " 3 0 10 0\n"), (" 0 20 0\n", " 6 0 20 0\n")):
        text = text.replace(old, new)  # Chest's X position: 0, 3, 6
    moving, plain = read_bvh(_bvh(tmp_path, text), unit=None), read_bvh(_bvh(tmp_path, GOOD_BVH, "plain.bvh"), unit=None)
    np.testing.assert_allclose(moving.joint_offsets[:, 1], [[0, 100, 0], [3, 100, 0], [6, 100, 0]])
    rotations, at = source_forward_kinematics(plain)
    _, moved = source_forward_kinematics(moving)
    shift = np.array([[0.0, 0, 0], [3, 0, 0], [6, 0, 0]])  # (T, 3) Chest's translation beyond its OFFSET, Hips' axes
    np.testing.assert_allclose(moved[:, 1] - at[:, 1], (rotations[:, 0] @ shift[..., None])[..., 0], atol=1e-12)


def test_unit_that_cannot_be_guessed(tmp_path: Path) -> None:
    text = GOOD_BVH.replace("OFFSET 0 100 0", "OFFSET 0 10 0").replace("OFFSET 0 70 0", "OFFSET 0 7 0")
    message = _fault(_bvh(tmp_path, text), read_bvh)
    assert "cannot guess the length unit: the posed body is 16.97 file units tall" in message and "pass --unit" in message


@pytest.mark.parametrize(
    ("scale", "unit", "fault"),
    [
        (10.0, "cm", "assumed centimetres (--unit cm): the body comes out 17 m tall, not a person"),
        (0.1, "cm", "assumed centimetres (--unit cm): the body comes out 17 cm tall, not a person"),
        (1.0, "m", "assumed metres (--unit m): the body comes out 170 m tall"),
        (1.0, "in", "assumed inches (--unit in): the body comes out 4.31 m tall"),
    ],
)
def test_a_unit_that_contradicts_the_body(tmp_path: Path, scale: float, unit: str, fault: str) -> None:
    text = GOOD_BVH.replace("OFFSET 0 100 0", f"OFFSET 0 {100 * scale:g} 0").replace("OFFSET 0 70 0", f"OFFSET 0 {70 * scale:g} 0")
    message = _fault(_bvh(tmp_path, text), lambda p: read_bvh(p, unit=unit))
    assert fault in message and message.endswith("pass the file's real unit with --unit")


def test_the_unit_is_judged_from_the_posed_body_not_the_rest(tmp_path: Path) -> None:
    """A rest pose lying along +x (bandai2's kind) is 0 tall; the take stands 1.7 m (cm)."""
    lying = GOOD_BVH.replace("OFFSET 0 100 0", "OFFSET 100 0 0").replace("OFFSET 0 70 0", "OFFSET 70 0 0")
    lying = lying.replace("0 90 0 0 0 0", "0 90 0 90 0 0").replace("1 90 0 5 0 0", "1 90 0 90 0 0")
    lying = lying.replace("2 90 0 10 0 0", "2 90 0 90 0 0")  # Zrotation 90: the chain stands up
    motion = read_bvh(_bvh(tmp_path, lying, "lying.bvh"))
    np.testing.assert_allclose(motion.skeleton.offsets[1], [1.0, 0, 0])  # centimetres
    with pytest.raises(MocapError, match="assumed millimetres"):
        read_bvh(tmp_path / "lying.bvh", unit="mm")


@pytest.mark.parametrize(
    ("old", "new", "fault"),
    [
        ("1 90 0 5 0 0", "1 90 0 1e308 0 0", "absurd value 1e+308 in frame 1, column 3 (Hips Zrotation)"),
        ("2 90 0 10", "2 1e308 0 10", "absurd value 1e+308 in frame 2, column 1 (Hips Yposition)"),
        ("0 10 0\n", "0 -3e7 0\n", "absurd value -3e+07 in frame 1, column 7 (Chest Xrotation)"),
    ],
)
def test_absurd_values_are_refused(tmp_path: Path, old: str, new: str, fault: str) -> None:
    assert fault in _fault(_bvh(tmp_path, GOOD_BVH.replace(old, new, 1)), read_bvh)


STUDIO_BVH = """HIERARCHY
ROOT joint_Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Hips
  {
    OFFSET 5 90 -400
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    JOINT Chest
    {
      OFFSET 0 100 0
      CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 70 0
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 90 0 0 0 0 0 100 0 0 0 0
0 0 0 0 0 0 1 90 0 5 0 0 0 100.0000004 0 0 10 0
0 0 0 0 0 0 2 90 0 10 0 0 0 100 0 0 20 0
"""


def test_a_studio_file_reads_like_the_plain_one(tmp_path: Path) -> None:
    """Position channels on every joint, an all-zero dummy root above the pelvis (bandai2's form)."""
    studio = read_bvh(_bvh(tmp_path, STUDIO_BVH, "studio.bvh"))
    plain = read_bvh(_bvh(tmp_path, GOOD_BVH, "good.bvh"))
    assert studio.skeleton.names == ["Hips", "Chest", "Chest_end"] and studio.skeleton.parents == [-1, 0, 1]
    np.testing.assert_allclose(studio.local_rotations, plain.local_rotations, atol=1e-12)
    np.testing.assert_allclose(studio.root_translation, plain.root_translation, atol=1e-12)  # the channels, not OFFSET
    np.testing.assert_allclose(studio.skeleton.offsets[1:], plain.skeleton.offsets[1:], atol=1e-8)
    # A joint whose position channels move is translated by them in each frame (issue #24).
    moving = read_bvh(_bvh(tmp_path, STUDIO_BVH.replace("0 100.0000004 0", "0 112.5 0"), "moving.bvh"), unit=None)
    np.testing.assert_allclose(moving.joint_offsets[:, 1, 1], [100, 112.5, 100])
    # A root that moves is no dummy: it stays, and its child's moving position is its translation.
    kept = read_bvh(_bvh(tmp_path, STUDIO_BVH.replace("0 0 0 0 0 0 1 90", "0 0 0 0 3 0 1 90"), "kept.bvh"), unit=None)
    assert kept.skeleton.names[:2] == ["joint_Root", "Hips"]
    np.testing.assert_allclose(kept.joint_offsets[:, 1], [[0, 90, 0], [1, 90, 0], [2, 90, 0]])


def test_missing_file(tmp_path: Path) -> None:
    assert "cannot read the file" in _fault(tmp_path / "nothing.bvh", read_bvh)


def test_real_file_cut_in_half(mocap_root: Path, tmp_path: Path) -> None:
    text = (mocap_root / "cmu/bvh/mb/02_01.bvh").read_text()
    cut = _bvh(tmp_path, text[: len(text) // 2], "02_01_cut.bvh")
    assert "truncated: last frame" in _fault(cut, read_bvh)
    at_a_line = _bvh(tmp_path, text[: text.rindex("\n", 0, len(text) // 2) + 1], "02_01_lines.bvh")
    assert "header says Frames: 343 but the data has" in _fault(at_a_line, read_bvh)


# --- ASF / AMC ------------------------------------------------------------------------

TINY_ASF = """:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name spine
     direction 0 1 0
     length 10
     axis 0 0 0 XYZ
    dof rx ry rz
    limits (-20.0 45.0)
           (-30.0 30.0)
           (-30.0 30.0)
  end
  begin
     id 2
     name neck
     direction 0 1 0
     length 5
     axis 0 0 0 XYZ
    dof rx
  end
:hierarchy
  begin
    root spine
    spine neck
  end
"""
TINY_AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 0 17 0 0 0 0
spine 1 2 3
neck 4
2
root 0 17 0 0 90 0
spine 1 2 3
neck 5
"""


def _asfamc(tmp_path: Path, amc: str = TINY_AMC, asf: str | None = TINY_ASF, stem: str = "07_01") -> Path:
    if asf is not None:
        (tmp_path / f"{stem.split('_')[0]}.asf").write_text(asf)
    path = tmp_path / f"{stem}.amc"
    path.write_text(amc)
    return path


def test_the_good_amc_reads(tmp_path: Path) -> None:
    motion = read_amc(_asfamc(tmp_path))
    assert motion.skeleton.names == ["root", "spine", "neck", "neck_end"]
    np.testing.assert_allclose(motion.root_translation[:, 1], 17 * 0.0254 / 0.45)


@pytest.mark.parametrize(
    ("amc", "fault"),
    [
        (TINY_AMC.replace("neck 4", "nek 4"), "frame 1: bone 'nek' is not in the ASF skeleton 07.asf"),
        (TINY_AMC.replace("spine 1 2 3\nneck 5", "spine 1 2\nneck 5"), "frame 2: bone spine has 2 values, expected 3"),
        (TINY_AMC.replace("neck 5", "neck nan"), "non-finite value for bone neck in frame 2"),
        (TINY_AMC.replace("neck 5", "neck five"), "bone neck: non-numeric value"),
        (TINY_AMC.replace("\nneck 5", ""), "truncated: bone neck: frame 2 lacks it"),
        (TINY_AMC.replace("2\nroot", "3\nroot"), "frame numbers jump from 1 to 3"),
        (":FULLY-SPECIFIED\n:DEGREES\n", "no frames of motion"),
        ("", "empty file"),
        ("spine 1 2 3\n" + TINY_AMC, "before the first frame number"),
    ],
)
def test_broken_amc(tmp_path: Path, amc: str, fault: str) -> None:
    assert fault in _fault(_asfamc(tmp_path, amc), read_amc)


def test_amc_without_asf(tmp_path: Path) -> None:
    message = _fault(_asfamc(tmp_path, asf=None), read_amc)
    assert "no ASF skeleton found" in message and "07.asf" in message


@pytest.mark.parametrize(
    ("asf", "fault"),
    [
        (TINY_ASF.replace("dof rx\n", "dof rx tx\n"), "bone neck has translation dof tx"),
        (TINY_ASF.replace("    spine neck\n", ""), "bone(s) ['neck'] are not in the :hierarchy"),
        (TINY_ASF.replace("angle deg", "angle grad"), "unknown :units angle 'grad'"),
        (TINY_ASF.replace("     length 5\n", ""), "bone neck: missing or bad direction/length/axis"),
        (TINY_ASF[: TINY_ASF.index("  end\n  begin\n     id 2")], "truncated: a :bonedata block has no end"),
        (TINY_ASF[: TINY_ASF.index(":hierarchy")], "no :hierarchy line for the root"),
    ],
)
def test_broken_asf(tmp_path: Path, asf: str, fault: str) -> None:
    path = tmp_path / "07.asf"
    path.write_text(asf)
    assert fault in _fault(path, read_asf)


def test_asf_faults_surface_through_read_amc(tmp_path: Path) -> None:
    amc = _asfamc(tmp_path, asf=TINY_ASF.replace("dof rx\n", "dof rx ty\n"))
    with pytest.raises(MocapError, match="07.asf: bone neck has translation dof ty"):
        read_amc(amc)


def test_length_dof_is_read_and_ignored(tmp_path: Path) -> None:
    amc_text = TINY_AMC.replace("neck 4", "neck 4 9").replace("neck 5", "neck 5 9")
    amc = _asfamc(tmp_path, amc_text, TINY_ASF.replace("dof rx\n", "dof rx l\n"))
    assert read_amc(amc).num_frames == 2


# --- AMASS ----------------------------------------------------------------------------


def test_amass_shape_file_is_skipped(tmp_path: Path) -> None:
    path = tmp_path / "shape.npz"
    np.savez(path, betas=np.zeros(16), gender=np.array("male"))
    assert "no mocap_framerate: skipped as a shape file" in _fault(path, lambda p: read_amass(p, np.zeros((22, 3))))


@pytest.mark.parametrize(
    ("arrays", "fault"),
    [
        ({"poses": np.zeros((4, 30)), "trans": np.zeros((4, 3))}, "poses has shape (4, 30)"),
        ({"poses": np.zeros((4, 156)), "trans": np.zeros((3, 3))}, "trans has shape (3, 3), expected (4, 3)"),
        ({"poses": np.full((4, 156), np.nan), "trans": np.zeros((4, 3))}, "non-finite value in poses or trans"),
        ({"trans": np.zeros((4, 3))}, "no 'poses' array"),
    ],
)
def test_broken_amass(tmp_path: Path, arrays: dict, fault: str) -> None:
    path = tmp_path / "take_poses.npz"
    np.savez(path, mocap_framerate=np.array(120.0), **arrays)
    assert fault in _fault(path, lambda p: read_amass(p, np.zeros((22, 3))))


def test_amass_non_positive_framerate(tmp_path: Path) -> None:
    path = tmp_path / "take_poses.npz"
    np.savez(path, poses=np.zeros((2, 156)), trans=np.zeros((2, 3)), mocap_framerate=np.array(0.0))
    assert "non-positive frame rate 0" in _fault(path, lambda p: read_amass(p, np.zeros((22, 3))))


def test_smplh_model_with_the_wrong_tree(tmp_path: Path) -> None:
    path = tmp_path / "model.npz"
    rng = np.random.default_rng(0)
    parents = np.arange(-1, 51)  # a chain, not SMPL's tree
    kintree = np.stack([parents, np.arange(52)])
    np.savez(path, v_template=rng.normal(size=(30, 3)), J_regressor=rng.random((52, 30)), kintree_table=kintree)
    assert "kintree parents" in _fault(path, read_smplh_rest_joints)


def test_smplh_model_missing_a_key(tmp_path: Path) -> None:
    path = tmp_path / "model.npz"
    np.savez(path, v_template=np.zeros((30, 3)))
    assert "not an SMPL-H model: no 'J_regressor'" in _fault(path, read_smplh_rest_joints)


# --- data prepare / data info: every input that stops them ends in one line, exit 2 -----------


def _zip(path: Path, members: dict[str, str]) -> Path:
    import zipfile

    with zipfile.ZipFile(path, "w") as z:
        for name, text in members.items():
            z.writestr(name, text)
    return path


def _cli_case(name: str, t: Path) -> tuple[list[str], str]:
    """(argv, the words the one error line must hold) of one fault case; files made under ``t``."""
    out = ["--out", str(t / "cache")]
    good = t / "good"
    good.mkdir()
    (good / "walk.bvh").write_text(GOOD_BVH)
    if name == "corrupt_zip":
        (t / "takes.zip").write_bytes(b"PK\x03\x04 this is not an archive" * 10)
        return ["data", "prepare", "--source", str(t / "takes.zip"), *out], f"{t / 'takes.zip'}: not a readable zip archive"
    if name == "zip_without_mocap":
        _zip(t / "docs.zip", {"README.txt": "no motion here", "labels/walk.json": "{}"})
        return ["data", "prepare", "--source", str(t / "docs.zip"), *out], "the zip holds no motion files (.bvh, .amc, .npz) among its 2 member(s)"
    if name == "unknown_unit":
        return ["data", "prepare", "--source", str(good), "--unit", "furlong", *out], "--unit: unknown unit 'furlong'; use one of auto, m, cm, mm, in, cmu"
    if name == "missing_source":
        return ["data", "prepare", "--source", str(t / "nowhere"), *out], f"{t / 'nowhere'}: source does not exist; pass --source"
    if name == "empty_source":
        return ["data", "prepare", "--source", "", *out], "--source: an empty path was given; pass --source"
    if name == "folder_without_mocap":
        (t / "empty").mkdir()
        return ["data", "prepare", "--source", str(t / "empty"), *out], f"{t / 'empty'}: no motion files"
    if name == "split_not_yaml":
        (t / "split.yaml").write_text("train: [a, b\nval: c\n")
        return ["data", "prepare", "--source", str(good), "--split", str(t / "split.yaml"), *out], f"{t / 'split.yaml'}: not valid YAML at line"
    if name == "split_a_list":
        (t / "split.yaml").write_text("- train\n- test\n")
        return ["data", "prepare", "--source", str(good), "--split", str(t / "split.yaml"), *out], "a split file is a mapping"
    if name == "split_unknown_key":
        (t / "split.yaml").write_text("default: train\ntset: [walk]\n")
        return ["data", "prepare", "--source", str(good), "--split", str(t / "split.yaml"), *out], "unknown key(s) ['tset']"
    if name == "split_missing":
        return ["data", "prepare", "--source", str(good), "--split", str(t / "no.yaml"), *out], f"{t / 'no.yaml'}: cannot read the split file"
    if name == "output_under_a_file":
        (t / "file").write_text("x")
        # --all-split: the default split's ids name no take of this source, which is refused first (issue #24)
        return ["data", "prepare", "--source", str(good), "--all-split", "train", "--out", str(t / "file" / "cache")], \
            f"{t / 'file' / 'cache'}: cannot write the cache folder"
    if name == "negative_fps":
        return ["data", "prepare", "--source", str(good), "--fps", "-30", *out], "--fps: must be a positive number"
    if name == "bad_all_split":
        return ["data", "prepare", "--source", str(good), "--all-split", "tests", *out], "--all-split: must be one of train, val, test"
    if name == "bad_mapping":
        (t / "map.yaml").write_text("name: x\njoints: {pelvis: Hips}\n")
        return ["data", "prepare", "--source", str(good), "--mapping", str(t / "map.yaml"), *out], "mapping must name exactly the 22 joints"
    if name in ("info_corrupt_manifest", "info_foreign_manifest"):
        (t / "cache").mkdir()
        (t / "cache" / "manifest.json").write_text("{not json" if name == "info_corrupt_manifest" else '{"takes": 3}')
        return ["data", "info", "--cache", str(t / "cache")], f"{t / 'cache' / 'manifest.json'}: not a"
    raise AssertionError(name)


CLI_CASES = [
    "corrupt_zip", "zip_without_mocap", "unknown_unit", "missing_source", "empty_source", "folder_without_mocap",
    "split_not_yaml", "split_a_list", "split_unknown_key", "split_missing", "output_under_a_file", "negative_fps",
    "bad_all_split", "bad_mapping", "info_corrupt_manifest", "info_foreign_manifest",
]


@pytest.mark.parametrize("case", CLI_CASES)
def test_data_command_faults_end_in_one_line(case: str, tmp_path: Path, capsys) -> None:
    from had_lightning import cli

    argv, words = _cli_case(case, tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    code = cli.main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert words in lines[0], lines[0]
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before  # nothing (half-)written


def test_a_read_only_cache_folder(tmp_path: Path, capsys) -> None:
    """chmod 555: refused before any conversion (skipped as root, who may write anyway)."""
    import os

    from had_lightning import cli

    if os.geteuid() == 0:
        pytest.skip("root writes into a read-only folder; output_under_a_file covers the refusal")
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "walk.bvh").write_text(GOOD_BVH)
    (tmp_path / "cache").mkdir(mode=0o555)
    code = cli.main(["data", "prepare", "--source", str(tmp_path / "src"), "--out", str(tmp_path / "cache")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "cannot write the cache folder" in err[0]

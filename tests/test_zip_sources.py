"""Zip archives as sources (bandai2's form), read in place; the CMU + bandai2 default and its splits."""

from __future__ import annotations

import re
import shutil
import zipfile
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from had_lightning import cli
from had_lightning.data.cache import ReaderOptions, convert_file, load_manifest, prepare
from had_lightning.data.motion import MocapError, Motion22
from had_lightning.data.sources import MotionItem, discover
from had_lightning.data.splits import SIDES, load_split
from had_lightning.geometry import Joint, forward_kinematics

REPO = Path(__file__).resolve().parents[1]
SPLITS = REPO / "configs" / "data" / "splits"
#: Three real clips: a 1.3 s one (shorter than a 196-frame window at 60 fps), two longer.
CLIPS = ("data/dataset-2_raise-up-both-hands_active_001.bvh", "data/dataset-2_walk_normal_001.bvh",
         "data/dataset-2_run_elderly_003.bvh")
SPLIT_ALL_TRAIN = "default: train\n"


@pytest.fixture(scope="module")
def bandai2_zip(mocap_root: Path) -> Path:
    return mocap_root / "bandai2" / "data.zip"


def _small_zip(bandai2_zip: Path, folder: Path, extra: dict[str, str] | None = None, clips=CLIPS) -> Path:
    """``folder/b2/data.zip`` holding real bandai2 members (and ``extra`` ones)."""
    path = folder / "b2" / "data.zip"
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(bandai2_zip) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name in clips:
            z.writestr(name, src.read(name))
        for name, text in (extra or {}).items():
            z.writestr(name, text)
    return path


def _split(folder: Path, text: str = SPLIT_ALL_TRAIN):
    (folder / "split.yaml").write_text(text)
    return load_split(folder / "split.yaml")


def _positions(motion: Motion22) -> np.ndarray:
    import torch

    return forward_kinematics(torch.from_numpy(motion.local_rotations), torch.from_numpy(motion.offsets),
                              torch.from_numpy(motion.root_translation)).positions.numpy()


def test_zip_members_have_stable_ids_from_the_folder_or_the_zip(bandai2_zip: Path, tmp_path: Path) -> None:
    archive = _small_zip(bandai2_zip, tmp_path)
    expected = sorted("b2/" + c[: -len(".bvh")] for c in CLIPS)
    assert [i.take for i in discover([tmp_path])] == expected
    assert [i.take for i in discover([archive])] == expected
    item = discover([archive])[0]
    assert item.name == f"{archive}:{item.member}" and item.suffix == ".bvh"


def test_bandai2_clips_convert_to_plausible_bodies(bandai2_zip: Path) -> None:
    """Real clips through the whole converter: dummy root folded, cm, its rest frames, 30 -> 60 fps."""
    for clip in CLIPS:
        item = MotionItem(take="x", path=bandai2_zip, member=clip)
        with zipfile.ZipFile(bandai2_zip) as z:
            frames = int(re.search(r"Frames:\s*(\d+)", z.read(clip).decode()).group(1))
        motion = convert_file(item, ReaderOptions())
        assert motion.meta["mapping"] == "bandai2" and motion.meta["source_fps"] == 30.0
        assert motion.num_frames == 2 * frames - 1
        pos = _positions(motion)  # (T, 22, 3) Z-up metres
        floor = pos[..., 2].min(axis=1)
        assert np.abs(floor - np.median(floor)).max() < 0.15, clip  # feet stay on one floor
        pelvis = pos[:, Joint.pelvis, 2] - floor
        head = pos[:, Joint.head, 2] - floor
        assert 0.7 < np.median(pelvis) < 1.05 and 1.3 < np.median(head) < 1.75, clip
        # The T-pose rest: arms out along +-X, legs down, as for every source.
        elbow, knee = motion.offsets[Joint.l_elbow], motion.offsets[Joint.l_knee]
        assert elbow[0] > 0.99 * np.linalg.norm(elbow) and -knee[1] > 0.99 * np.linalg.norm(knee)
        assert 0.2 < elbow[0] < 0.35 and 0.35 < -knee[1] < 0.5


def test_a_zip_is_reused_by_member_crc_not_by_its_mtime(bandai2_zip: Path, tmp_path: Path) -> None:
    archive = _small_zip(bandai2_zip, tmp_path / "src")
    split, out = _split(tmp_path), tmp_path / "cache"
    first = prepare([tmp_path / "src"], out, split, progress=False)
    assert first.converted == 3 and not first.failed
    manifest = load_manifest(out)
    assert {e["source"] for e in manifest["takes"]} == {"b2"}
    assert all(e["source_file"].startswith(f"{archive}:data/") for e in manifest["takes"])
    _small_zip(bandai2_zip, tmp_path / "src")  # rewritten: new mtime, same members
    again = prepare([tmp_path / "src"], out, split, progress=False)
    assert (again.converted, again.reused) == (0, 3)
    with zipfile.ZipFile(bandai2_zip) as z:
        edited = z.read(CLIPS[1]).decode().replace("Frame Time:\t0.0333333", "Frame Time:\t0.0166667")
    with zipfile.ZipFile(archive, "w") as z:
        for name in CLIPS:
            z.writestr(name, edited if name == CLIPS[1] else zipfile.ZipFile(bandai2_zip).read(name))
    changed = prepare([tmp_path / "src"], out, split, progress=False)
    assert (changed.converted, changed.reused) == (1, 2)
    entry = next(e for e in load_manifest(out)["takes"] if e["take"].endswith("walk_normal_001"))
    assert entry["source_fps"] == 60.0


def test_a_member_that_fails_is_skipped_and_listed(bandai2_zip: Path, tmp_path: Path, capsys) -> None:
    with zipfile.ZipFile(bandai2_zip) as z:
        text = z.read(CLIPS[1]).decode()
    broken = text[: len(text) // 2]
    far = re.sub(r"(MOTION\s+Frames:\s*\d+\s+Frame Time:\s*\S+\s+)(\S+ \S+ \S+ \S+ \S+ \S+ )(\S+)",
                 lambda m: m.group(1) + m.group(2) + "3e6", text)  # the pelvis 30 km along x in frame 0
    archive = _small_zip(bandai2_zip, tmp_path / "src", {"data/broken.bvh": broken, "data/far.bvh": far,
                                                         "notes/readme.txt": "not motion"})
    # --all-split: cmu_bandai2.yaml names no take of this zip (its ids are b2/...), which is refused (issue #24)
    code = cli.main(["data", "prepare", "--source", str(archive), "--out", str(tmp_path / "cache"), "--quiet",
                     "--all-split", "train"])
    err = capsys.readouterr().err
    assert code == 0
    assert f"{archive}:data/broken.bvh: truncated: last frame" in err
    assert f"{archive}:data/far.bvh: the root travels 3e+04 m from the origin" in err
    manifest = load_manifest(tmp_path / "cache")
    assert sorted(e["take"] for e in manifest["takes"] if e["file"]) == sorted("b2/" + c[:-4] for c in CLIPS)
    assert not any("far" in p.name or "broken" in p.name for p in (tmp_path / "cache").rglob("*"))
    assert all(np.isfinite(np.load(tmp_path / "cache" / e["file"])["root_translation"]).all()
               for e in manifest["takes"] if e["file"])


def test_mixed_frame_rates_in_one_zip_are_converted_and_reported(bandai2_zip: Path, tmp_path: Path, capsys) -> None:
    with zipfile.ZipFile(bandai2_zip) as z:
        fast = z.read(CLIPS[2]).decode().replace("Frame Time:\t0.0333333", "Frame Time:\t0.00833333")
    archive = _small_zip(bandai2_zip, tmp_path / "src", {"data/fast.bvh": fast})
    code = cli.main(["data", "prepare", "--source", str(archive), "--out", str(tmp_path / "cache"), "--quiet",
                     "--all-split", "test"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0
    assert err == [f"warning: {archive}: members at mixed frame rates (3 at 30 fps, 1 at 120 fps); each was "
                   "resampled to 60 fps from its own header rate (pass --fps to override them all)"]
    manifest = load_manifest(tmp_path / "cache")
    assert {e["split"] for e in manifest["takes"]} == {"test"} and not (tmp_path / "cache" / "skeleton.npz").exists()


def test_a_unit_that_contradicts_a_studio_body(bandai2_zip: Path) -> None:
    item = MotionItem(take="x", path=bandai2_zip, member=CLIPS[1])
    with pytest.raises(MocapError, match=r"assumed metres \(--unit m\): the body comes out 1\d\d m tall"):
        convert_file(item, ReaderOptions(unit="m"))
    assert convert_file(item, ReaderOptions(unit="cm")).num_frames == convert_file(item, ReaderOptions()).num_frames


def test_asf_amc_inside_a_zip_equal_the_files_on_disk(mocap_root: Path, tmp_path: Path) -> None:
    folder = mocap_root / "cmu/asfamc/02"
    with zipfile.ZipFile(tmp_path / "cmu.zip", "w") as z:
        for name in ("02.asf", "02_01.amc"):
            z.write(folder / name, f"asfamc/02/{name}")
    (item,) = discover([tmp_path / "cmu.zip"])
    assert item.take == f"{tmp_path.name}/asfamc/02/02_01"
    zipped, on_disk = convert_file(item, ReaderOptions()), convert_file(folder / "02_01.amc", ReaderOptions())
    np.testing.assert_array_equal(zipped.local_rotations, on_disk.local_rotations)
    np.testing.assert_array_equal(zipped.root_translation, on_disk.root_translation)


def test_the_mocap_root_holds_both_sources_and_the_splits_cover_them(mocap_root: Path) -> None:
    items = discover([mocap_root])
    by_source = Counter(i.take.split("/", 1)[0] for i in items)
    assert by_source["bandai2"] == 2902 and by_source["cmu"] >= 70
    ids = [i.take for i in items]
    bundled = load_split(SPLITS / "bundled.yaml")
    assert all(bundled.leaves_out(t) for t in ids if t.startswith("bandai2/"))
    assert not any(bundled.leaves_out(t) for t in ids if t.startswith("cmu/"))
    default = load_split(SPLITS / "cmu_bandai2.yaml")
    for take in ids:  # CMU keeps its bundled side
        if take.startswith("cmu/"):
            assert default.side(take) == bundled.side(take), take
    groups: dict[str, Counter] = {}
    for take in ids:
        match = re.match(r"bandai2/data/dataset-2_(.+)_([a-z]+)_(\d+)$", take)
        if match:
            groups.setdefault(f"{match[1]} {match[2]}", Counter())[default.side(take)] += 1
    assert len(groups) == 70 and all(set(c) == set(SIDES) for c in groups.values())
    cross = {name: load_split(SPLITS / f"{name}.yaml") for name in ("cmu_to_bandai2", "bandai2_to_cmu")}
    for take in ids:
        side = default.side(take)
        home, away = ("cmu_to_bandai2", "bandai2_to_cmu") if take.startswith("cmu/") else ("bandai2_to_cmu", "cmu_to_bandai2")
        # train/val at home as in the default; the test takes only in the other direction's test
        assert cross[home].side(take) == (side if side != "test" else "excluded"), take
        assert cross[away].side(take) == ("test" if side == "test" else "excluded"), take


def test_the_split_files_are_what_their_generator_writes(mocap_root: Path, tmp_path: Path) -> None:
    """The committed split files equal a fresh run of make_cmu_bandai2.py (the rule in their header)."""
    import importlib.util

    shutil.copyfile(SPLITS / "bundled.yaml", tmp_path / "bundled.yaml")
    spec = importlib.util.spec_from_file_location("make_cmu_bandai2", SPLITS / "make_cmu_bandai2.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.HERE = tmp_path
    module.main(mocap_root)
    for name in ("cmu_bandai2", "cmu_to_bandai2", "bandai2_to_cmu"):
        assert (tmp_path / f"{name}.yaml").read_text() == (SPLITS / f"{name}.yaml").read_text(), name
        assert yaml.safe_load((SPLITS / f"{name}.yaml").read_text())


def test_a_clip_shorter_than_a_window_is_scored(bandai2_zip: Path) -> None:
    """The protocol's front padding: a 75-frame clip gets a full row, and a perfect predictor scores 0."""
    import torch

    from had_lightning.data.features import sequence_features
    from had_lightning.evaluation.loop import evaluate

    motion = convert_file(MotionItem(take="x", path=bandai2_zip, member=CLIPS[0]), ReaderOptions())
    offsets = torch.from_numpy(motion.offsets)
    seq = sequence_features("short", torch.from_numpy(motion.local_rotations), torch.from_numpy(motion.root_translation), offsets)
    assert seq.num_frames < 196
    truth = torch.cat([seq.rot6d[:1].expand(196 - seq.num_frames, -1), seq.rot6d])  # the padded window's target

    def perfect(sparse: torch.Tensor) -> torch.Tensor:  # (B, 196, 54) -> (B, 196, 132)
        return truth.expand(sparse.shape[0], -1, -1).to(sparse)

    result = evaluate(perfect, [seq], offsets, window=196)
    assert result.num_sequences == 1 and result.per_sequence["short"]["mpjpe"] < 1e-4  # cm
    shifted = evaluate(lambda s: torch.roll(perfect(s), 1, dims=1), [seq], offsets, window=196)
    assert shifted.per_sequence["short"]["mpjpe"] > 0.1  # cm: the score reads the real frames

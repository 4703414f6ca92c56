"""The data pipeline (retarget -> 60 fps -> protocol features -> cache) on the real bundled data.

Each test is built to catch a specific wrong pipeline: a split that leaks, a lost or
extra frame, a wrong up axis, velocities in the wrong unit, a cache that is half
written after an interruption, a bad file that stops the whole run.
"""

from __future__ import annotations

import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from scipy.spatial.transform import Rotation

from had_lightning import cli
from had_lightning.data import cache as cache_module
from had_lightning.data.asfamc import read_amc
from had_lightning.data.bvh import read_bvh
from had_lightning.data.cache import ReaderOptions, convert_file, load_manifest, prepare
from had_lightning.data.dataset import CropDataset, MotionCache, SkeletonPolicy
from had_lightning.data.motion import MocapError, Motion22
from had_lightning.data.resample import joint_jumps, resample
from had_lightning.data.mapping import load_mapping
from had_lightning.data.retarget import retarget
from had_lightning.data.splits import EXCLUDED, SIDES, load_split
from had_lightning.geometry import JOINT_NAMES, NUM_JOINTS, PARENTS, TRACKERS, Joint, forward_kinematics

REPO = Path(__file__).resolve().parents[1]
BUNDLED_SPLIT = REPO / "configs" / "data" / "splits" / "bundled.yaml"
AMASS_CMU_LISTS = REPO.parent / "shared" / "reference" / "amass-splits" / "CMU"
CM = 0.01
WALK = "cmu/asfamc/02/02_01"  # subject 02 walking, 343 frames at 120 fps
#: The protocol's tracker names (protocol.md, "Input"): head, left hand, right hand.
TRACKER_NAMES = ("head", "l_wrist", "r_wrist")


def _descendants(joint: int) -> tuple[int, ...]:
    """Every joint below ``joint`` in the 22-joint tree (parents come first)."""
    below: list[int] = []
    for j, parent in enumerate(PARENTS):
        if parent == joint or parent in below:
            below.append(j)
    return tuple(below)


#: Joints that hang from the neck and collars: above ASF's thorax bone (spine3 -> neck).
ABOVE_THORAX = _descendants(Joint.spine3)


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    """Tiny tensors only here: one thread is as fast, and far faster on a busy machine."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def _entry(manifest: dict, take: str) -> dict:
    return next(e for e in manifest["takes"] if e["take"] == take)


@pytest.fixture(scope="module")
def manifest(prepared_cache: Path) -> dict:
    return load_manifest(prepared_cache)


@pytest.fixture(scope="module")
def canonical(prepared_cache: Path) -> MotionCache:
    return MotionCache(prepared_cache)


@pytest.fixture(scope="module")
def per_sequence(prepared_cache: Path) -> MotionCache:
    return MotionCache(prepared_cache, SkeletonPolicy.per_sequence)


# --- numpy references, written independently of the package --------------------------------


def _np_rot6d_to_matrix(x: np.ndarray) -> np.ndarray:
    """(..., 6) first two columns -> (..., 3, 3) by Gram-Schmidt."""
    a, b = x[..., 0:3], x[..., 3:6]
    c0 = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - (c0 * b).sum(-1, keepdims=True) * c0
    c1 = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([c0, c1, np.cross(c0, c1)], axis=-1)


def _np_matrix_to_rot6d(r: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): column 0, then column 1 (protocol.md, "Input")."""
    return np.concatenate([r[..., :, 0], r[..., :, 1]], axis=-1)


def _np_fk(local: np.ndarray, offsets: np.ndarray, trans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 22, 3, 3) local, (22, 3) offsets, (T, 3) root -> global rotations, positions."""
    rot = np.zeros_like(local)
    pos = np.zeros(local.shape[:2] + (3,))
    for j, parent in enumerate(PARENTS):
        if parent < 0:
            rot[:, j], pos[:, j] = local[:, j], offsets[j] + trans
        else:
            rot[:, j] = rot[:, parent] @ local[:, j]
            pos[:, j] = pos[:, parent] + np.einsum("tab,b->ta", rot[:, parent], offsets[j])
    return rot, pos


def _fk(motion: Motion22, offsets: np.ndarray) -> np.ndarray:
    """(T, 22, 3) world positions of a Motion22 through ``offsets``."""
    return forward_kinematics(
        torch.from_numpy(motion.local_rotations), torch.from_numpy(np.asarray(offsets, dtype=np.float64)),
        torch.from_numpy(motion.root_translation),
    ).positions.numpy()


# --- the manifest of the bundled data -----------------------------------------------------


def test_manifest_minutes_and_split_shares(manifest: dict) -> None:
    usable = [e for e in manifest["takes"] if e["file"] and e["split"] in SIDES]
    minutes = {side: sum(e["minutes"] for e in usable if e["split"] == side) for side in SIDES}
    total = sum(minutes.values())
    share = {side: minutes[side] / total for side in SIDES}
    print(f"\nbundled: {len(usable)} takes, {total:.2f} min; " + ", ".join(f"{s} {100 * share[s]:.1f}%" for s in SIDES))
    assert 29.0 < total < 31.5  # data README: "about 30 minutes"
    assert 0.07 < share["val"] < 0.13 and 0.07 < share["test"] < 0.13
    assert 0.74 < share["train"] < 0.86
    assert not [e["error"] for e in manifest["takes"] if e["error"]]  # every bundled file converts
    for e in usable:
        assert e["frames"] >= 2 and e["minutes"] == pytest.approx(e["frames"] / 60 / 60)


def test_excluded_takes_are_excluded_with_their_reason(manifest: dict) -> None:
    reasons = yaml.safe_load(BUNDLED_SPLIT.read_text())["exclude"]
    assert len(reasons) >= 4
    for take, reason in reasons.items():
        entry = _entry(manifest, take)
        assert entry["split"] == EXCLUDED and entry["note"] == reason and not entry["file"], take
    excluded = {e["take"] for e in manifest["takes"] if e["split"] == EXCLUDED}
    assert excluded == set(reasons)


def test_salsa_partners_share_a_side(manifest: dict) -> None:
    side = {e["take"]: e["split"] for e in manifest["takes"]}
    pairs = [(f"cmu/bvh/daz/salsa/{n:02d}", f"cmu/bvh/daz/salsa/{n + 15:02d}") for n in range(1, 16)]
    pairs = [(a, b) for a, b in pairs if a in side and b in side]
    assert len(pairs) >= 13  # 08/23 are missing from the bundled data
    assert {side[a] for a, _ in pairs} >= {"train", "val", "test"}  # the pairs are spread, not all in one
    for a, b in pairs:
        assert side[a] == side[b], (a, side[a], b, side[b])


def _amass_id(take: str) -> str | None:
    """``cmu/asfamc/01/01_02`` or ``cmu/bvh/max/131_01`` -> ``CMU/01/01_02_poses.npz``."""
    match = re.fullmatch(r"(\d+)_(\d+)", take.rsplit("/", 1)[-1])
    return f"CMU/{match.group(1)}/{match.group(0)}_poses.npz" if match else None


def test_amass_protocol_lists_keep_their_side(manifest: dict) -> None:
    listed = {}
    for side in ("train", "test"):
        for line in (AMASS_CMU_LISTS / f"{side}_split.txt").read_text().split():
            listed[line.strip()] = side
    checked = []
    for e in manifest["takes"]:
        amass = _amass_id(e["take"])
        if e["split"] == EXCLUDED or amass not in listed:
            continue
        assert e["split"] == listed[amass], (e["take"], e["split"], amass, listed[amass])
        checked.append(e["take"])
    assert "cmu/asfamc/01/01_02" in checked and "cmu/bvh/max/131_01" in checked
    assert len(checked) >= 20, checked


def test_no_take_starts_with_a_synthetic_frame(prepared_cache: Path, manifest: dict) -> None:
    # Data README: CMU conversions may open with a synthetic pose (the Daz files with a
    # reference pose elsewhere in the room, then a blend); its jump to the motion is far
    # larger than anything the take does later (measured before the lead-in was dropped:
    # 42-180 deg against a 99th percentile of 7-90 deg; now at most 18 deg, in 02_03).
    for e in manifest["takes"]:
        if not e["file"]:
            continue
        with np.load(prepared_cache / e["file"]) as z:
            local = _np_rot6d_to_matrix(z["local_rot6d"].astype(np.float64))
        jumps = joint_jumps(local)  # (T - 1,) degrees per frame at 60 fps
        assert jumps[:5].max() <= max(20.0, np.percentile(jumps, 99)), (e["take"], jumps[:5].round(1))


# --- the same take in two formats ---------------------------------------------------------


def test_mb_bvh_and_asf_amc_of_one_take_agree_after_conversion(mocap_root: Path) -> None:
    mb_path, asf_path = mocap_root / "cmu/bvh/mb/01_01.bvh", mocap_root / "cmu/asfamc/01/01_01.amc"
    mb, asf = convert_file(mb_path, ReaderOptions()), convert_file(asf_path, ReaderOptions())
    # The MB file has one synthetic frame more (2752 vs 2751 at 120 fps); only it is dropped.
    mb_raw, asf_raw = retarget(read_bvh(mb_path)), retarget(read_amc(asf_path))
    assert (mb_raw.num_frames, asf_raw.num_frames) == (2752, 2751)
    assert mb.num_frames == asf.num_frames == 1376 and mb.fps == asf.fps == 60.0
    np.testing.assert_array_equal(mb.local_rotations, mb_raw.local_rotations[1::2])
    np.testing.assert_array_equal(asf.local_rotations, asf_raw.local_rotations[::2])

    # One skeleton for both (the protocol's rule): the ASF take's own.
    a, b = _fk(asf, asf.offsets), _fk(mb, asf.offsets)
    error = np.linalg.norm(a - b, axis=-1)  # (T, 22) metres
    # Each file's own skeleton: the MotionBuilder conversion has no thorax bone (its Neck
    # and shoulders sit on Spine1 with offset 0), so everything above the thorax is one
    # ASF thorax bone (2.06 CMU units) short. A documented fact of the data, asserted so
    # that a change which silently "fixes" it (or breaks the lower body) is noticed.
    own = np.linalg.norm(a - _fk(mb, mb.offsets), axis=-1)
    thorax = np.linalg.norm(asf.offsets[Joint.neck])
    lower = [j for j in range(NUM_JOINTS) if j not in ABOVE_THORAX]
    print(
        f"\nMB 01_01 vs ASF 01_01 after convert_file, {asf.num_frames} frames at 60 fps: one skeleton "
        f"mean {error.mean() / CM:.5f} cm, max {error.max() / CM:.5f} cm; own skeletons: above the thorax "
        f"{own[:, ABOVE_THORAX].mean() / CM:.3f} cm (ASF thorax {thorax / CM:.3f} cm), below "
        f"{own[:, lower].max() / CM:.5f} cm max"
    )
    # Not zero: the rest alignment to the standard T-pose turns ASF's spine3 by its thorax
    # bone's ~2 deg lean, which the MB skeleton (no thorax bone) cannot have.
    assert error.mean() < 0.5 * CM and error.max() < 1.0 * CM
    assert 11.0 * CM < thorax < 12.5 * CM and np.linalg.norm(mb.offsets[Joint.neck]) < 1e-4
    np.testing.assert_allclose(own[:, ABOVE_THORAX], thorax, atol=0.05 * CM)
    assert own[:, lower].max() < 0.1 * CM


# --- physical sanity of the canonical-skeleton positions ----------------------------------


def _heights(cache: MotionCache, manifest: dict, take: str) -> tuple[np.ndarray, np.ndarray]:
    """(T, 22, 3) positions and (T, 22) heights above the floor (5th pct. of the lowest joint)."""
    positions = cache.features(_entry(manifest, take)).positions.double().numpy()
    z = positions[..., 2]  # world is Z-up
    return positions, z - np.percentile(z.min(axis=1), 5)


@pytest.mark.parametrize("take", [WALK, "cmu/bvh/daz/salsa/14", "cmu/bvh/max/131_03"])
@pytest.mark.parametrize("policy", ["canonical", "per_sequence"])
def test_a_person_upright_on_a_floor_with_rigid_bones(request, manifest: dict, take: str, policy: str) -> None:
    cache = request.getfixturevalue(policy)
    positions, height = _heights(cache, manifest, take)
    # Feet do not sink more than a few cm below the floor.
    assert height.min() > -0.03, height.min()
    # Z-up: the head is above the pelvis (a Y-up world would put it level with it).
    up = positions[:, Joint.head] - positions[:, Joint.pelvis]
    assert (up[:, 2] > 0.3).mean() > 0.99
    assert np.median(np.linalg.norm(up[:, :2], axis=-1)) < 0.2
    # Bone lengths are the skeleton's, in every frame (FK output).
    offsets = cache.skeleton_for(take).numpy()
    for j, parent in enumerate(PARENTS):
        if parent >= 0:
            length = np.linalg.norm(positions[:, j] - positions[:, parent], axis=-1)
            np.testing.assert_allclose(length, np.linalg.norm(offsets[j]), atol=1e-5, err_msg=JOINT_NAMES[j])


def _head_height_check(cache: MotionCache, manifest: dict) -> None:
    _, height = _heights(cache, manifest, WALK)
    head = height[:, Joint.head]
    print(f"\n{WALK} ({cache.policy.value}): head {head.min():.3f}..{head.max():.3f} m above the floor, "
          f"median {np.median(head):.3f}")
    assert 1.4 < head.min() and head.max() < 1.9


def test_head_height_of_a_walk_per_sequence(per_sequence: MotionCache, manifest: dict) -> None:
    _head_height_check(per_sequence, manifest)


def test_head_height_of_a_walk_canonical(canonical: MotionCache, manifest: dict) -> None:
    # The canonical body is the mean training skeleton, mostly the small standardised Daz
    # one (1.53 m tall), so the walking head rides lower than on the subject's own body:
    # measured 1.40..1.47 m, median 1.44 (per-sequence 1.43..1.51 m). Before every source's
    # rest was turned into one T-pose (retarget.T_POSE_DIRECTIONS) it was 1.35..1.42 m.
    _, height = _heights(canonical, manifest, WALK)
    head = height[:, Joint.head]
    assert 1.4 < np.median(head) < 1.9 and head.min() > 1.35 and head.max() < 1.9


@pytest.mark.parametrize(
    "take", [WALK, "cmu/bvh/max/131_01"]
)
def test_arms_hang_in_a_walk_on_the_canonical_skeleton(canonical: MotionCache, manifest: dict, take: str) -> None:
    positions, _ = _heights(canonical, manifest, take)
    for shoulder, wrist in ((Joint.l_shoulder, Joint.l_wrist), (Joint.r_shoulder, Joint.r_wrist)):
        drop = positions[:, shoulder, 2] - positions[:, wrist, 2]
        # Per-sequence both takes hang their hands 0.15-0.45 m below the shoulders (median).
        assert np.median(drop) > 0.1, (JOINT_NAMES[wrist], np.median(drop))


# --- the protocol features, rebuilt by hand ------------------------------------------------


@pytest.mark.parametrize("take", [WALK, "cmu/bvh/daz/salsa/03"])
def test_features_match_an_independent_construction(
    prepared_cache: Path, canonical: MotionCache, manifest: dict, take: str
) -> None:
    entry = _entry(manifest, take)
    features = canonical.features(entry)
    with np.load(prepared_cache / entry["file"]) as z:
        local = _np_rot6d_to_matrix(z["local_rot6d"].astype(np.float64))  # (T, 22, 3, 3)
        trans = z["root_translation"].astype(np.float64)
    with np.load(prepared_cache / "skeleton.npz") as z:
        offsets = z["offsets"].astype(np.float64)
    frames = local.shape[0]
    rot, pos = _np_fk(local, offsets, trans)
    trackers = [JOINT_NAMES.index(name) for name in TRACKER_NAMES]
    assert tuple(trackers) == TRACKERS

    assert features.num_frames == frames - 1  # frame 0 has no velocity and is dropped
    assert features.sparse.shape == (frames - 1, 54)
    assert features.rot6d.shape == (frames - 1, 132)
    assert features.positions.shape == (frames - 1, 22, 3)

    r, p = rot[:, trackers], pos[:, trackers]  # (T, 3, 3, 3), (T, 3, 3)
    groups = {
        "orientation": _np_matrix_to_rot6d(r[1:]).reshape(frames - 1, 18),
        "orientation velocity": _np_matrix_to_rot6d(np.swapaxes(r[:-1], -1, -2) @ r[1:]).reshape(frames - 1, 18),
        "position": p[1:].reshape(frames - 1, 9),
        "velocity": (p[1:] - p[:-1]).reshape(frames - 1, 9),  # metres per frame, not x fps
    }
    sparse = features.sparse.double().numpy()
    columns, start = {}, 0
    for name, expected in groups.items():  # quantity first, then tracker (head, left, right)
        columns[name] = slice(start, start + expected.shape[1])
        np.testing.assert_allclose(sparse[:, columns[name]], expected, atol=2e-5, err_msg=name)
        start += expected.shape[1]
    assert start == 54
    tracker_positions = features.positions.double().numpy()[:, TRACKERS].reshape(-1, 9)
    np.testing.assert_allclose(sparse[:, columns["position"]], tracker_positions, atol=1e-6)
    # Per-frame velocities of a person: well under 5 cm per frame (x 60 would be ~1 m).
    assert np.median(np.abs(sparse[:, columns["velocity"]])) < 0.05
    target = _np_matrix_to_rot6d(local[1:]).reshape(frames - 1, 132)  # joint-major 6D
    np.testing.assert_allclose(features.rot6d.double().numpy(), target, atol=1e-5)
    np.testing.assert_allclose(features.positions.double().numpy(), pos[1:], atol=2e-5)


# --- resampling ----------------------------------------------------------------------------


def _random_motion(frames: int, fps: float, seed: int = 0, max_step_deg: float = 60.0) -> Motion22:
    """A Motion22 whose consecutive rotations differ by less than ``max_step_deg``."""
    rng = np.random.default_rng(seed)
    start = Rotation.random(NUM_JOINTS, random_state=seed)
    rotations = [start]
    for _ in range(frames - 1):
        axis = rng.normal(size=(NUM_JOINTS, 3))
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        step = np.radians(rng.uniform(1.0, max_step_deg, size=(NUM_JOINTS, 1)))
        rotations.append(Rotation.from_rotvec(axis * step) * rotations[-1])
    local = np.stack([r.as_matrix() for r in rotations])  # (T, 22, 3, 3)
    return Motion22(local, rng.normal(size=(frames, 3)), rng.normal(size=(NUM_JOINTS, 3)) * 0.1, fps, "synthetic.bvh")


def test_120_fps_keeps_every_second_frame_exactly() -> None:
    motion = _random_motion(9, 120.0)
    out = resample(motion)
    assert out.fps == 60.0 and out.num_frames == 5
    np.testing.assert_array_equal(out.local_rotations, motion.local_rotations[::2])
    np.testing.assert_array_equal(out.root_translation, motion.root_translation[::2])
    # A header's rounded Frame Time (0.0083333 s) is still 120 fps.
    assert resample(_random_motion(9, 1 / 0.0083333)).num_frames == 5


def test_30_fps_is_slerped_to_the_geodesic_midpoints() -> None:
    motion = _random_motion(4, 30.0, seed=1)
    out = resample(motion)
    assert out.fps == 60.0 and out.num_frames == 7
    np.testing.assert_allclose(out.local_rotations[::2], motion.local_rotations, atol=1e-9)
    np.testing.assert_allclose(out.root_translation[::2], motion.root_translation, atol=1e-12)
    a, b = motion.local_rotations[:-1], motion.local_rotations[1:]  # (3, 22, 3, 3)
    half = Rotation.from_rotvec(0.5 * Rotation.from_matrix((np.swapaxes(a, -1, -2) @ b).reshape(-1, 3, 3)).as_rotvec())
    midpoint = a @ half.as_matrix().reshape(a.shape)  # a exp(log(a^T b) / 2)
    np.testing.assert_allclose(out.local_rotations[1::2], midpoint, atol=1e-9)
    trans = motion.root_translation
    np.testing.assert_allclose(out.root_translation[1::2], (trans[:-1] + trans[1:]) / 2, atol=1e-12)


def test_a_10_fps_motion_cannot_be_resampled() -> None:
    with pytest.raises(MocapError) as caught:
        resample(_random_motion(5, 10.0))
    message = str(caught.value)
    assert "\n" not in message and message.startswith("synthetic.bvh: ") and "10 fps" in message


def test_fps_override_changes_the_frame_count(mocap_root: Path) -> None:
    path = mocap_root / "cmu/asfamc/02/02_01.amc"  # 343 frames, no synthetic lead-in
    assert convert_file(path, ReaderOptions()).num_frames == 172  # 120 fps: every second frame
    as_60 = convert_file(path, ReaderOptions(fps=60.0))
    assert as_60.num_frames == 343 and as_60.meta["source_fps"] == 60.0  # 60 fps: all frames kept
    assert convert_file(path, ReaderOptions(fps=30.0)).num_frames == 2 * 342 + 1  # 30 fps: slerped


# --- the cache: reuse and interruption -----------------------------------------------------


def test_rerunning_prepare_reuses_every_entry(prepared_cache: Path, mocap_root: Path, tmp_path: Path) -> None:
    copy = tmp_path / "cache"
    shutil.copytree(prepared_cache, copy)
    before = load_manifest(copy)
    written = {p: p.stat().st_mtime_ns for p in (copy / "sequences").rglob("*.npz")}
    start = time.perf_counter()
    report = prepare([mocap_root], copy, load_split(BUNDLED_SPLIT), progress=False)
    seconds = time.perf_counter() - start
    print(f"\nprepare on an unchanged cache: {report.reused} reused in {seconds:.2f} s")
    assert report.converted == 0 and report.reused == len(report.usable) and not report.failed
    # Reuse writes no take again (no wall-clock bound: other jobs stretch it on a shared machine).
    assert written and {p: p.stat().st_mtime_ns for p in written} == written
    assert load_manifest(copy)["takes"] == before["takes"]


class _Crash(KeyboardInterrupt):
    """An interruption in the middle of writing a file."""


def test_an_interrupted_write_leaves_no_partial_file(mocap_root: Path, tmp_path: Path, monkeypatch) -> None:
    src, out = tmp_path / "src" / "02", tmp_path / "cache"
    src.mkdir(parents=True)
    for name in ("02.asf", "02_01.amc"):
        shutil.copyfile(mocap_root / "cmu/asfamc/02" / name, src / name)
    split = load_split(_write_split(tmp_path))
    assert prepare([src.parent], out, split, progress=False).converted == 1
    manifest_before = (out / "manifest.json").read_bytes()
    shared_before = {n: (out / n).read_bytes() for n in ("skeleton.npz", "stats.npz")}

    shutil.copyfile(mocap_root / "cmu/asfamc/02/02_03.amc", src / "02_03.amc")
    real_savez = np.savez

    def savez_that_dies(file, **arrays):
        if "02_03" in getattr(file, "name", ""):
            file.write(b"PK\x03\x04 half an archive")
            raise _Crash
        real_savez(file, **arrays)

    monkeypatch.setattr(cache_module.np, "savez", savez_that_dies)
    with pytest.raises(_Crash):
        prepare([src.parent], out, split, progress=False)
    left = sorted(p.name for p in out.rglob("*"))
    assert left == ["02__02_01.npz", "manifest.json", "sequences", "skeleton.npz", "stats.npz"], left
    assert (out / "manifest.json").read_bytes() == manifest_before
    assert {n: (out / n).read_bytes() for n in shared_before} == shared_before

    monkeypatch.setattr(cache_module.np, "savez", real_savez)
    report = prepare([src.parent], out, split, progress=False)
    assert (report.converted, report.reused) == (1, 1)
    assert MotionCache(out).takes("train")[1]["take"] == "02/02_03"


# --- bad input: skipped with one line each, good files still convert -----------------------


def _write_split(folder: Path) -> Path:
    path = folder / "split.yaml"
    path.write_text("default: train\n")
    return path


def _opaque_joints(bvh_text: str) -> str:
    """Every joint named J00, J01, ...: no mapping fits it and none can be read from the names."""
    numbers = iter(range(1000))
    return re.sub(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", lambda m: f"{m.group(1)}J{next(numbers):02d}", bvh_text, flags=re.M)


def _motion_rows(text: str) -> tuple[str, list[str]]:
    head, body = text.split("Frame Time:", 1)
    frame_time, *rows = body.split("\n")
    return head + "Frame Time:" + frame_time, rows


def _tiny_smplh(path: Path) -> None:
    """An SMPL-H-like model whose 22 'vertices' are its rest joints."""
    rng = np.random.default_rng(0)
    joints = np.zeros((NUM_JOINTS, 3))
    for j, parent in enumerate(PARENTS):
        if parent >= 0:
            joints[j] = joints[parent] + rng.normal(scale=0.1, size=3)
    kintree = np.stack([np.array(PARENTS, dtype=np.int64), np.arange(NUM_JOINTS)])
    np.savez(path, v_template=joints, J_regressor=np.eye(NUM_JOINTS), kintree_table=kintree)


def _bad_inputs(src: Path, mocap_root: Path) -> dict[str, str]:
    """Write good and broken files under ``src``; returns {broken relative path: fault}."""
    text = (mocap_root / "cmu/bvh/mb/02_01.bvh").read_text()
    header, rows = _motion_rows(text)
    (src / "good.bvh").write_text(text)
    (src / "empty.bvh").write_text("")
    (src / "truncated.bvh").write_text(text[: len(text) // 2])
    extra = list(rows)
    extra[5] += " 0.0"
    (src / "channels.bvh").write_text("\n".join([header, *extra]))
    nan = list(rows)
    nan[3] = re.sub(r"^(\S+ \S+) \S+", r"\1 nan", nan[3].strip())
    (src / "nan.bvh").write_text("\n".join([header, *nan]))
    (src / "unknown.bvh").write_text(_opaque_joints(text))
    (src / "ten_fps.bvh").write_text(re.sub(r"Frame Time:\s*\S+", "Frame Time: 0.1", text))
    (src / "orphan").mkdir()
    shutil.copyfile(mocap_root / "cmu/asfamc/02/02_01.amc", src / "orphan" / "02_01.amc")
    np.savez(src / "shape.npz", betas=np.zeros(16), gender=np.array("male"))
    rng = np.random.default_rng(1)
    poses = np.cumsum(rng.normal(scale=0.01, size=(30, 156)), axis=0)  # smooth: no synthetic lead-in
    np.savez(src / "take_poses.npz", poses=poses, trans=np.cumsum(rng.normal(scale=0.01, size=(30, 3)), axis=0),
             mocap_framerate=np.array(60.0))
    return {
        "empty.bvh": "empty file",
        "truncated.bvh": "truncated",
        "channels.bvh": "frame 5 has",
        "nan.bvh": "non-finite value nan in frame 3",
        "unknown.bvh": "unknown skeleton",
        "ten_fps.bvh": "frame rate 10 fps cannot be resampled",
        "orphan/02_01.amc": "no ASF skeleton found",
        "shape.npz": "no mocap_framerate",
    }


def test_bad_files_are_skipped_with_one_line_each(mocap_root: Path, tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    faults = _bad_inputs(src, mocap_root)
    _tiny_smplh(tmp_path / "smplh.npz")
    report = prepare([src], tmp_path / "cache", load_split(_write_split(tmp_path)),
                     ReaderOptions(smplh_model=str(tmp_path / "smplh.npz")), progress=False)
    failed = {Path(e.source_file).relative_to(src.resolve()).as_posix(): e.error for e in report.failed}
    assert set(failed) == set(faults)
    for name, fault in faults.items():
        message = failed[name]
        assert "\n" not in message and message.startswith(str(src / name) + ": "), message
        assert fault in message, message
    assert sorted(e.take for e in report.usable) == ["good", "take_poses"]
    assert {e.mapping for e in report.usable} == {"mb", "amass"}
    # Without --smplh an AMASS file fails with that reason, the BVH still converts.
    alone = tmp_path / "amass_only"
    alone.mkdir()
    shutil.copyfile(src / "take_poses.npz", alone / "take_poses.npz")
    shutil.copyfile(src / "good.bvh", alone / "good.bvh")
    report = prepare([alone], tmp_path / "cache2", load_split(_write_split(tmp_path)), progress=False)
    assert [e.take for e in report.usable] == ["good"]
    needs_model = f"{alone / 'take_poses.npz'}: an AMASS file needs the SMPL-H model: pass --smplh PATH"
    assert [e.error for e in report.failed] == [needs_model]


def test_cli_prepare_exit_codes_and_info(mocap_root: Path, tmp_path: Path, capsys) -> None:
    text = (mocap_root / "cmu/bvh/mb/02_01.bvh").read_text()
    bad, mixed = tmp_path / "bad", tmp_path / "mixed"
    for folder in (bad, mixed):
        folder.mkdir()
        (folder / "empty.bvh").write_text("")
    (bad / "unknown.bvh").write_text(_opaque_joints(text))
    (mixed / "good.bvh").write_text(text)
    split = str(_write_split(tmp_path))

    def run(*args: str) -> tuple[int, str, str]:
        code = cli.main(["data", *args])
        out, err = capsys.readouterr()
        return code, out, err

    code, _, err = run("prepare", "--source", str(bad), "--out", str(tmp_path / "c_bad"), "--split", split, "--quiet")
    assert code != 0 and "error: nothing converted" in err
    assert f"{bad / 'empty.bvh'}: empty file" in err and f"{bad / 'unknown.bvh'}: unknown skeleton" in err
    out_dir = str(tmp_path / "c_mixed")
    code, _, err = run("prepare", "--source", str(mixed), "--out", out_dir, "--split", split, "--quiet", "--strict")
    assert code != 0 and f"{mixed / 'empty.bvh'}: empty file" in err
    code, out, err = run("prepare", "--source", str(mixed), "--out", out_dir, "--split", split, "--quiet")
    assert code == 0 and "converted 0, reused 1, failed 1" in out
    code, out, _ = run("info", "--cache", out_dir)
    assert code == 0 and "| source | train | val | test | total |" in out
    assert "| mb | 1 seq," in out and "failed: 1" in out and "split by minutes: train 100%" in out
    code, _, err = run("info", "--cache", str(tmp_path / "nothing"))
    assert code != 0 and err.startswith("error: no dataset cache")


# --- a user's skeleton mapping ----------------------------------------------------------


def test_a_user_yaml_mapping_for_renamed_joints(mocap_root: Path, tmp_path: Path) -> None:
    original = mocap_root / "cmu/bvh/mb/02_01.bvh"
    src = tmp_path / "src"
    src.mkdir()
    renamed = src / "renamed.bvh"
    text = original.read_text()
    renamed.write_text(_opaque_joints(text))
    opaque = dict(zip(re.findall(r"^\s*(?:ROOT|JOINT)\s+(\S+)", text, flags=re.M),
                      re.findall(r"^\s*(?:ROOT|JOINT)\s+(\S+)", renamed.read_text(), flags=re.M)))
    bundled = yaml.safe_load((Path(cache_module.__file__).parent / "mappings" / "mb.yaml").read_text())
    mapping = tmp_path / "renamed_mb.yaml"
    mapping.write_text(yaml.safe_dump({"name": "renamed_mb", "joints": {k: opaque[v] for k, v in bundled["joints"].items()}}))

    with pytest.raises(MocapError, match="unknown skeleton"):
        convert_file(renamed, ReaderOptions())
    expected = convert_file(original, ReaderOptions())
    direct = convert_file(renamed, ReaderOptions(mappings=[str(mapping)]))
    assert direct.meta["mapping"] == "renamed_mb" and load_mapping(mapping).name == "renamed_mb"
    np.testing.assert_array_equal(direct.local_rotations, expected.local_rotations)
    np.testing.assert_array_equal(direct.root_translation, expected.root_translation)
    np.testing.assert_array_equal(direct.offsets, expected.offsets)

    options = ReaderOptions(mappings=[str(mapping)])
    out = tmp_path / "cache"
    report = prepare([src], out, load_split(_write_split(tmp_path)), options, progress=False)
    (entry,) = report.usable
    assert entry.mapping == "renamed_mb" and entry.frames == expected.num_frames
    with np.load(out / entry.file) as z:
        stored = _np_rot6d_to_matrix(z["local_rot6d"].astype(np.float64))
        np.testing.assert_allclose(stored, expected.local_rotations, atol=1e-6)
        np.testing.assert_allclose(z["root_translation"], expected.root_translation, atol=1e-6)
    # Editing the mapping file makes the next prepare convert again.
    assert prepare([src], out, load_split(_write_split(tmp_path)), options, progress=False).reused == 1
    mapping.write_text(mapping.read_text().replace(f"head: {opaque['Head']}", f"head: {opaque['Neck1']}"))
    assert prepare([src], out, load_split(_write_split(tmp_path)), options, progress=False).converted == 1


# --- skeleton policy and training crops ----------------------------------------------------


def test_per_sequence_positions_use_the_takes_own_offsets(
    prepared_cache: Path, canonical: MotionCache, per_sequence: MotionCache, manifest: dict
) -> None:
    entry = _entry(manifest, WALK)
    with np.load(prepared_cache / entry["file"]) as z:
        local = _np_rot6d_to_matrix(z["local_rot6d"].astype(np.float64))
        trans, own = z["root_translation"].astype(np.float64), z["offsets"].astype(np.float64)
    _, expected = _np_fk(local, own, trans)
    positions = per_sequence.features(entry).positions.double().numpy()
    np.testing.assert_allclose(positions, expected[1:], atol=2e-5)
    np.testing.assert_allclose(per_sequence.skeleton_for(WALK).numpy(), own)
    np.testing.assert_allclose(canonical.skeleton_for(WALK).numpy(), canonical.offsets.numpy())
    difference = np.linalg.norm(canonical.features(entry).positions.double().numpy() - positions, axis=-1)
    assert difference.mean() > 2 * CM  # subject 02 is not the mean body
    # The sparse input's head differs too: both truth and input come from one skeleton.
    assert not torch.allclose(canonical.features(entry).sparse, per_sequence.features(entry).sparse)


def test_crops_are_a_pure_function_of_seed_epoch_and_index(canonical: MotionCache, manifest: dict) -> None:
    window = 196
    takes = ["cmu/asfamc/02/02_01", "cmu/asfamc/02/02_03", "cmu/asfamc/02/02_05", "cmu/asfamc/01/01_14"]
    sequences = [canonical.features(_entry(manifest, t)) for t in takes]
    assert sequences[0].num_frames < window and sequences[1].num_frames < window
    data = CropDataset(sequences, window=window, samples_per_epoch=64, seed=7)
    assert [s.name for s in data.sequences] == takes and data.num_short == 2  # short takes are kept
    assert len(data) == 64
    frames = np.array([s.num_frames for s in sequences], dtype=np.float64)
    crops = np.where(frames >= window, frames - window + 1, frames)  # a short take counts as T crops
    np.testing.assert_allclose(data._weights, crops / crops.sum())

    def same(a: dict, b: dict) -> bool:
        return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)

    first = [data[i] for i in range(64)]
    again = CropDataset(sequences, window=window, samples_per_epoch=64, seed=7)
    assert all(same(data[i], first[i]) for i in reversed(range(16)))  # order and instance do not matter
    assert all(same(again[i], first[i]) for i in range(16))
    data.set_epoch(1)
    assert sum(same(data[i], first[i]) for i in range(16)) <= 1
    data.set_epoch(0)
    assert same(data[3], first[3])

    seen = set()
    for item in first:
        assert item["sparse"].shape == (window, 54) and item["motion"].shape == (window, 132)
        assert item["positions"].shape == (window, 22, 3)
        k, start = _locate(item["sparse"], data.sequences)
        seq = data.sequences[k]
        if seq.num_frames >= window:  # a real window of one take: sparse, motion and positions at one start
            rows = torch.arange(start, start + window)
        else:  # the whole take, front-padded with its first frame (the protocol's evaluation padding)
            assert start == 0
            rows = (torch.arange(window) - (window - seq.num_frames)).clamp_min(0)
            assert torch.equal(item["sparse"][: window - seq.num_frames + 1], seq.sparse[:1].expand(window - seq.num_frames + 1, -1))
        for key, values in (("sparse", seq.sparse), ("motion", seq.rot6d), ("positions", seq.positions)):
            assert torch.equal(values[rows], item[key]), key
        seen.add(k)
    assert seen == {0, 1, 2, 3}  # short and long takes are all drawn
    with pytest.raises(ValueError, match="no training take"):
        CropDataset([], window=window, samples_per_epoch=4)


def _locate(sparse: torch.Tensor, sequences) -> tuple[int, int]:
    """(take index, start frame) of the window ``sparse`` (N, 54) among ``sequences``; a
    front-padded crop of a short take is found at start 0 by its last rows."""
    for k, seq in enumerate(sequences):
        if seq.num_frames < len(sparse):
            if torch.equal(sparse[-seq.num_frames :], seq.sparse):
                return k, 0
            continue
        for start in torch.nonzero((seq.sparse == sparse[0]).all(-1)).flatten().tolist():
            if torch.equal(seq.sparse[start : start + len(sparse)], sparse):
                return k, start
    raise AssertionError("a crop that is no window of any take")

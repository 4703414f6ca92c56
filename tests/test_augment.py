"""Training-crop augmentation (data/augment.py) and source-balanced crops, on the bundled takes.

Each transform is checked against what it claims on real motion: made through FK, a
transformed crop's trackers, targets and positions stay consistent, and each one changes
what it says and nothing else. The switches are checked through the config and the data
module: a switch that is ignored leaves the batch as it was, and these tests fail.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from had_lightning.config import ConfigError, load_config
from had_lightning.data import augment as A
from had_lightning.data.dataset import CropDataset, MotionCache
from had_lightning.data.features import SPARSE_POSITION, SPARSE_VELOCITY
from had_lightning.geometry import TRACKERS, Joint


@pytest.fixture(scope="module")
def cache(prepared_cache) -> MotionCache:
    return MotionCache(prepared_cache)


@pytest.fixture(scope="module")
def take(cache):
    """The longest training take (a salsa, 2570 frames): real turns, steps and arm motion."""
    return max(cache.split_features("train"), key=lambda s: s.num_frames)


ROWS = slice(100, 297)  # 197 frames: a 196-frame sample and the frame before it


def _plain(cache, take) -> dict[str, torch.Tensor]:
    return A.clip_features(A.clip_from_features(take, cache.offsets, ROWS))


def test_a_crop_made_again_through_fk_is_the_cached_crop(cache, take):
    out = _plain(cache, take)
    rows = slice(ROWS.start + 1, ROWS.stop)
    assert torch.allclose(out["sparse"], take.sparse[rows], atol=1e-5)
    assert torch.allclose(out["motion"], take.rot6d[rows], atol=1e-5)
    assert torch.allclose(out["positions"], take.positions[rows], atol=1e-5)


def test_the_mirror_swaps_left_and_right_and_reflects_the_body(cache, take):
    plain = _plain(cache, take)
    clip = A.clip_from_features(take, cache.offsets, ROWS)
    mirrored = A.clip_features(A.mirror_clip(clip))
    w = A.reflection(A.WORLD_MIRROR_AXIS).float()
    expected = plain["positions"][:, A.mirror_permutation()] @ w.T  # the mirror image, joint for joint
    err = (mirrored["positions"] - expected).norm(dim=-1)
    # Through the canonical skeleton (the mean of real bodies, not exactly symmetric) the
    # mirrored pose lands within a few mm of the exact mirror image.
    assert err.mean() < 0.005 and err.max() < 0.015
    # The left-hand tracker is where the right hand's reflection is, and so on.
    pos = mirrored["sparse"][:, SPARSE_POSITION].unflatten(-1, (3, 3))
    assert torch.allclose(pos[:, 1], expected[:, Joint.l_wrist], atol=0.015)
    assert (pos[:, 1] - plain["positions"][:, Joint.l_wrist]).norm(dim=-1).mean() > 0.05  # it did move
    # Twice is the identity, to the bit.
    twice = A.clip_features(A.mirror_clip(A.mirror_clip(clip)))
    assert torch.allclose(twice["motion"], plain["motion"], atol=1e-6)
    assert A.mirror_permutation()[Joint.l_wrist] == Joint.r_wrist
    assert A.mirror_permutation()[Joint.head] == Joint.head


def test_a_turn_about_the_up_axis_keeps_the_body_and_moves_only_the_root_rotation(cache, take):
    plain = _plain(cache, take)
    clip = A.clip_from_features(take, cache.offsets, ROWS)
    turned = A.clip_features(A.turn_clip(clip, math.radians(90)))
    dist = lambda p: torch.cdist(p, p)  # noqa: E731
    assert torch.allclose(dist(turned["positions"]), dist(plain["positions"]), atol=1e-5)  # a rigid motion
    assert torch.allclose(turned["positions"][..., A.UP_AXIS], plain["positions"][..., A.UP_AXIS], atol=1e-6)
    root = slice(0, 6)  # the target's first joint is the root's global orientation
    assert not torch.allclose(turned["motion"][:, root], plain["motion"][:, root], atol=1e-2)
    assert torch.equal(turned["motion"][:, 6:], plain["motion"][:, 6:])
    # The horizontal head path turns by 90 degrees about the first pelvis.
    head = lambda f: f["sparse"][:, SPARSE_VELOCITY].unflatten(-1, (3, 3))[:, 0, :2]  # noqa: E731
    expected = head(plain) @ torch.tensor([[0.0, -1.0], [1.0, 0.0]]).T
    assert torch.allclose(head(turned), expected, atol=1e-5)


def test_a_larger_body_scales_the_trackers_and_keeps_the_target(cache, take):
    plain = _plain(cache, take)
    big = A.clip_features(A.scale_clip(A.clip_from_features(take, cache.offsets, ROWS), 1.15))
    assert torch.equal(big["motion"], plain["motion"])
    assert torch.allclose(big["positions"], 1.15 * plain["positions"], atol=1e-5)
    assert torch.allclose(big["offsets"], 1.15 * cache.offsets.float(), atol=1e-6)


def test_a_time_warp_plays_the_take_faster(cache, take):
    rng = np.random.default_rng(0)
    times = A.sample_times(take.num_frames, 197, 2.0, rng)
    assert torch.allclose(times[1:] - times[:-1], torch.full((196,), 2.0, dtype=torch.float64))
    start = int(times[0])
    fast = A.clip_features(A.resample_clip(A.clip_from_features(take, cache.offsets), times))
    # At twice the speed on whole frames the crop is every second cached frame.
    if float(times[0]) == start:
        assert torch.allclose(fast["motion"], take.rot6d[start + 2:start + 2 * 197:2], atol=1e-5)
    # Fractional speeds interpolate: speeds near the old ones, scaled by the factor.
    times = A.sample_times(take.num_frames, 197, 1.2, rng)
    warped = A.clip_features(A.resample_clip(A.clip_from_features(take, cache.offsets), times))
    first = int(times[0].floor())
    base = take.sparse[first + 1:first + 1 + int(196 * 1.2), SPARSE_VELOCITY].norm(dim=-1).mean()
    ratio = warped["sparse"][:, SPARSE_VELOCITY].norm(dim=-1).mean() / base
    assert 1.1 < float(ratio) < 1.3
    # At speed 1 the start is a whole frame: no interpolation.
    assert float(A.sample_times(take.num_frames, 197, 1.0, rng)[0]).is_integer()


def test_tracker_noise_moves_the_trackers_only_and_their_velocities_follow(cache, take):
    plain = _plain(cache, take)
    noisy = A.clip_features(A.clip_from_features(take, cache.offsets, ROWS), np.random.default_rng(1), noise_m=0.01)
    assert torch.equal(noisy["motion"], plain["motion"]) and torch.equal(noisy["positions"], plain["positions"])
    diff = noisy["sparse"][:, SPARSE_POSITION] - plain["sparse"][:, SPARSE_POSITION]
    assert 0.008 < float(diff.std()) < 0.012
    pos = noisy["sparse"][:, SPARSE_POSITION]
    assert torch.allclose(noisy["sparse"][1:, SPARSE_VELOCITY], pos[1:] - pos[:-1], atol=1e-6)
    turned = A.clip_features(A.clip_from_features(take, cache.offsets, ROWS), np.random.default_rng(1), noise_deg=2.0)
    assert not torch.allclose(turned["sparse"][:, :18], plain["sparse"][:, :18], atol=1e-3)
    assert torch.equal(turned["sparse"][:, SPARSE_POSITION], plain["sparse"][:, SPARSE_POSITION])


def test_a_wrist_bend_turns_the_hands_on_the_forearm_and_moves_no_joint(cache, take):
    """The hand trackers' orientations and the wrists' target rows turn by the drawn angle;
    the head tracker, every position and every other joint's target stay bit for bit."""
    from had_lightning.evaluation.drift import wrist_bend

    plain = _plain(cache, take)
    clip = A.clip_from_features(take, cache.offsets, ROWS)
    turns = A.random_turns(2, 30.0, np.random.default_rng(4))
    angles = [math.degrees(math.acos((float(torch.trace(t)) - 1) / 2)) for t in turns]
    assert all(0.0 < a <= 30.0 for a in angles)
    bent = A.clip_features(A.bend_wrists(clip, turns))
    assert torch.allclose(bent["positions"], plain["positions"], atol=1e-6)
    assert torch.allclose(bent["sparse"][:, SPARSE_POSITION], plain["sparse"][:, SPARSE_POSITION], atol=1e-6)
    motion, bent_motion = (m.unflatten(-1, (22, 6)) for m in (plain["motion"], bent["motion"]))
    hands = [int(Joint.l_wrist), int(Joint.r_wrist)]
    others = [j for j in range(22) if j not in hands]
    assert torch.equal(bent_motion[:, others], motion[:, others])
    assert torch.allclose(bent["sparse"][:, :6], plain["sparse"][:, :6], atol=1e-6)  # the head tracker
    for i, (joint, angle) in enumerate(zip(hands, angles)):
        before = A.rot6d_to_matrix(plain["sparse"][:, 6 + 6 * i:12 + 6 * i].double())  # the hand tracker
        after = A.rot6d_to_matrix(bent["sparse"][:, 6 + 6 * i:12 + 6 * i].double())
        relative = before.transpose(-1, -2) @ after  # the turn, in the hand's own frame: the same every frame
        assert torch.allclose(relative, turns[i].expand_as(relative), atol=1e-5), joint
        assert not torch.allclose(bent_motion[:, joint], motion[:, joint], atol=1e-3)
    # what `drift` measures of the bend moves with it (a take of 196 frames, left hand)
    seq = type(take)(take.name, bent["sparse"], bent["motion"], bent["positions"])
    before = wrist_bend(type(take)(take.name, plain["sparse"], plain["motion"], plain["positions"]), cache.offsets)[0]
    assert not torch.allclose(wrist_bend(seq, cache.offsets)[0], before, atol=1.0)


def test_every_switch_reaches_the_batch_through_the_config(prepared_cache):
    from had_lightning.training.datamodule import MotionDataModule

    def item(*overrides: str) -> dict[str, torch.Tensor]:
        cfg = load_config([], [f"data.cache_dir={prepared_cache}", "data.auto_prepare=false", *overrides])
        dm = MotionDataModule(cfg.data, seed=3)
        dm.setup("fit")
        return dm.train_set[5]

    plain = item()
    assert "offsets" not in plain  # off: the cached rows as they are
    for switch in ("data.augment.mirror=1.0", "data.augment.yaw=true", "data.augment.scale=0.2",
                   "data.augment.time_warp=0.2", "data.augment.tracker_noise_m=0.01",
                   "data.augment.tracker_noise_deg=2", "data.augment.wrist_bend_deg=25"):
        out = item(switch)
        assert not torch.allclose(out["sparse"], plain["sparse"], atol=1e-4), switch
        assert torch.equal(out["noise_seed"], plain["noise_seed"])  # the same diffusion draw
    # Augmented crops are a pure function of (seed, epoch, index), like plain ones.
    assert torch.equal(item("data.augment.yaw=true")["sparse"], item("data.augment.yaw=true")["sparse"])
    with pytest.raises(ConfigError, match="data.augment.scale"):
        load_config([], ["data.augment.scale=1.5"])


def test_balanced_sources_give_each_source_an_equal_share(cache):
    takes = cache.split_features("train")
    # The bundled data is one source; its two readers' folders stand in for two sources.
    groups = [t.name.split("/")[1] for t in takes]  # asfamc | bvh
    plain = CropDataset(takes, 196, 4000, seed=0, sources=groups)
    balanced = CropDataset(takes, 196, 4000, seed=0, sources=groups, balance_sources=True)
    assert plain.source_shares()["asfamc"] == pytest.approx(0.305, abs=0.01)  # the bvh takes hold most frames
    assert balanced.source_shares() == pytest.approx({"asfamc": 0.5, "bvh": 0.5})

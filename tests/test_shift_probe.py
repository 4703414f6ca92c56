"""``eval.shift_m`` (issue 22 §2, input drift): ``test`` moves every take across the room first.

The probe must move the trackers and the true joints along the floor alone (not up, not the
velocities or orientations), leave the head-aligned score of a given pose where it was, and
reach the model, so that what changes in a shifted table is the model's answer alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.data.augment import UP_AXIS as UP
from had_lightning.data.dataset import MotionCache
from had_lightning.data.features import HORIZONTAL_AXES, SPARSE_POSITION, shifted
from had_lightning.evaluation.loop import score
from had_lightning.geometry import TRACKERS

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py

SHIPPED = Path(__file__).resolve().parents[1] / "pretrained" / "had_cmu"


def test_a_shifted_take_moves_along_the_floor_only(prepared_cache):
    take = MotionCache(prepared_cache).split_features("test")[0]
    before = take.sparse.clone()
    moved = shifted(take, 2.5)
    trackers = (s[:, SPARSE_POSITION].unflatten(-1, (len(TRACKERS), 3)) for s in (take.sparse, moved.sparse))
    old, new = trackers
    assert HORIZONTAL_AXES == [0, 1] and UP not in HORIZONTAL_AXES  # the protocol's Z-up world
    assert torch.allclose(new[..., HORIZONTAL_AXES] - old[..., HORIZONTAL_AXES], torch.tensor(2.5), atol=1e-5)
    assert torch.equal(new[..., UP], old[..., UP])
    others = torch.ones(before.shape[-1], dtype=torch.bool)
    others[SPARSE_POSITION] = False  # orientations, their velocities, the positions' velocities
    assert torch.equal(moved.sparse[:, others], take.sparse[:, others])
    assert torch.allclose(moved.positions[..., HORIZONTAL_AXES] - take.positions[..., HORIZONTAL_AXES],
                          torch.tensor(2.5), atol=1e-5)
    assert torch.equal(moved.positions[..., UP], take.positions[..., UP]) and torch.equal(moved.rot6d, take.rot6d)
    assert torch.equal(take.sparse, before) and moved.name == take.name  # a copy: the cache's take is untouched


def test_a_given_pose_scores_the_same_on_the_moved_takes(prepared_cache):
    """The metrics are head-aligned: a prediction that ignores the input (a fixed error on the
    true rotations) scores the same wherever the take is, so the probe measures the model."""
    cache = MotionCache(prepared_cache)
    takes = cache.split_features("test")[:2]
    wrong = [t.rot6d + 0.05 * torch.randn(t.rot6d.shape, generator=torch.Generator().manual_seed(i))
             for i, t in enumerate(takes)]
    here = score(wrong, takes, cache.offsets, method="fixed").mean
    there = score(wrong, [shifted(t, -3.0) for t in takes], cache.offsets, method="fixed").mean
    assert here["mpjpe"] > 1.0  # cm: a real error, not a zero that any shift keeps
    for metric in ("mpjpe", "hand_pe", "lower_pe", "jitter", "mpjve"):
        assert there[metric] == pytest.approx(here[metric], rel=1e-4), metric


@pytest.fixture(scope="module")
def one_take(prepared_cache, tmp_path_factory) -> Path:
    from had_lightning.sweeps.subset import shortest_takes, subset_cache

    return subset_cache(prepared_cache, tmp_path_factory.mktemp("one_take"), shortest_takes(prepared_cache, 1))


def test_the_test_command_moves_the_takes_and_says_so(one_take, tmp_path, capsys):
    ckpt = str(SHIPPED / "checkpoints" / "best.ckpt")
    tables = {}
    for metres in (0.0, 3.0):
        out = tmp_path / f"shift{metres:g}"
        assert cli_main(["test", "--ckpt", ckpt, "--cache", str(one_take), "--method", "had", "--out", str(out),
                         f"eval.shift_m={metres}"]) == 0
        tables[metres] = json.loads((out / "metrics.json").read_text())
        assert json.loads((out / "scored_on.json").read_text())["shift_m"] == metres
    home, away = tables[0.0], tables[3.0]
    assert away["had"]["mpjpe"] != pytest.approx(home["had"]["mpjpe"], abs=1e-3)  # the model saw the move
    for row in ("mean pose", "GT"):  # what ignores the trackers' place scores the same
        for metric, value in home[row].items():
            assert away[row][metric] == pytest.approx(value, rel=1e-4, abs=1e-6), (row, metric)
    capsys.readouterr()
    assert cli_main(["test", "--ckpt", ckpt, "--cache", str(one_take), "--method", "had",
                     "--out", str(tmp_path / "shift3")]) == 2  # a protocol table is another table
    assert "eval.shift_m" in capsys.readouterr().err

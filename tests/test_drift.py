"""``drift`` (issue 22 §2): the z-scores of a split's trackers and poses against the training takes'.

On the real bundled takes: the reference's own frames are its yardstick (no offset, unit
variance), a 3 m move shows up in the horizontal positions alone and by exactly 3 m over their
std, the groups are the protocol's columns, and the command pairs each take's drift with its
error from a ``test --out`` folder.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.data.dataset import MotionCache
from had_lightning.data.features import SPARSE_POSITION, shifted
from had_lightning.evaluation.drift import (INPUT_GROUPS, MIN_STD, TARGET_GROUPS, Reference, error_correlation,
                                            measure_drift, pearson, wrist_bend)
from had_lightning.geometry.skeleton import Joint

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py


@pytest.fixture(scope="module")
def bundled(prepared_cache):
    cache = MotionCache(prepared_cache)
    return cache, cache.split_features("train"), cache.split_features("test")


def test_the_groups_are_the_protocols_columns():
    heights = [SPARSE_POSITION.start + 3 * tracker + 2 for tracker in range(3)]  # Z-up: each tracker's z
    assert INPUT_GROUPS["height"] == heights == [38, 41, 44]
    assert sorted(INPUT_GROUPS["horizontal_position"] + heights) == list(range(36, 45))
    assert TARGET_GROUPS["root_rotation"] == list(range(6))  # the pelvis row: the global root orientation
    knee = 6 * int(Joint.l_knee)
    assert list(range(knee, knee + 6)) == [c for c in TARGET_GROUPS["lower_rotations"] if knee <= c < knee + 6]
    assert not set(TARGET_GROUPS["upper_rotations"]) & set(TARGET_GROUPS["lower_rotations"])


def test_the_reference_is_its_own_yardstick(bundled):
    cache, train, _ = bundled
    ref = Reference.of(train)
    frames = torch.cat([s.sparse for s in train]).double()
    assert torch.allclose(ref.sparse_mean, frames.mean(0), atol=1e-9)
    assert torch.allclose(ref.sparse_std, frames.std(0), rtol=1e-6, atol=1e-9)
    result = measure_drift(ref, train, cache.offsets)
    for groups in (result.input["cmu"], result.target["cmu"]):
        for name, drift in groups.items():
            assert drift.offset < 1e-6, name  # the training frames' mean z is 0 by construction
    z = torch.cat([ref.z(s)[0] for s in train])
    moving = ref.sparse_std >= MIN_STD
    assert torch.allclose(z[:, moving].std(0), torch.ones(int(moving.sum()), dtype=z.dtype), rtol=1e-5)


def test_a_move_across_the_room_is_drift_of_the_horizontal_positions_alone(bundled):
    cache, train, test = bundled
    ref = Reference.of(train)
    home, away = (measure_drift(ref, takes, cache.offsets) for takes in (test, [shifted(s, 3.0) for s in test]))
    for hand, bend in home.wrists["cmu"].items():  # a forearm does not move with the room (float32 positions)
        assert away.wrists["cmu"][hand] == pytest.approx(bend, abs=1e-4), hand
    for name in INPUT_GROUPS:
        if name != "horizontal_position":
            assert away.input["cmu"][name] == home.input["cmu"][name], name
    for name in TARGET_GROUPS:
        assert away.target["cmu"][name] == home.target["cmu"][name], name
    # every horizontal column's mean z moves by 3 m over its training std
    cols = INPUT_GROUPS["horizontal_position"]
    z_home = torch.cat([ref.z(s)[0][:, cols] for s in test]).mean(0)
    expected = (z_home + 3.0 / ref.sparse_std[cols]).square().mean().sqrt()
    assert away.input["cmu"]["horizontal_position"].offset == pytest.approx(float(expected), rel=1e-6)
    assert away.input["cmu"]["horizontal_position"].offset > 3 * home.input["cmu"]["horizontal_position"].offset + 1


def test_a_hand_bent_on_its_forearm_is_its_bend_and_a_twist_is_not(bundled):
    """Every joint at rest but the left wrist, bent 30 deg (about the body's up axis) or twisted
    50 deg about its forearm: the bend is 30 and 0 deg; the right hand stays straight."""
    from had_lightning.data.features import sequence_features

    cache = bundled[0]
    forearm = cache.offsets[Joint.l_wrist] / cache.offsets[Joint.l_wrist].norm()
    up = torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64)  # the body frame's up (SMPL: Y)
    bend_axis = torch.linalg.cross(forearm, up)
    bend_axis = bend_axis / bend_axis.norm()
    for axis, degrees, expected in ((bend_axis, 30.0, 30.0), (forearm, 50.0, 0.0)):
        rot = torch.eye(3, dtype=torch.float64).repeat(4, 22, 1, 1)
        rot[:, Joint.l_wrist] = _axis_angle(axis, degrees)
        take = sequence_features("synthetic/bent", rot, torch.zeros(4, 3, dtype=torch.float64), cache.offsets)
        angle, _ = wrist_bend(take, cache.offsets)
        assert torch.allclose(angle[:, 0], torch.tensor(expected, dtype=angle.dtype), atol=0.05), (degrees, angle)
        assert torch.allclose(angle[:, 1], torch.zeros((), dtype=angle.dtype), atol=0.05)


def _axis_angle(axis: torch.Tensor, degrees: float) -> torch.Tensor:
    """Rodrigues: the (3, 3) rotation by ``degrees`` about unit ``axis``."""
    k = torch.tensor([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]], dtype=torch.float64)
    theta = torch.deg2rad(torch.tensor(degrees, dtype=torch.float64))
    return torch.eye(3, dtype=torch.float64) + torch.sin(theta) * k + (1 - torch.cos(theta)) * k @ k


def test_the_correlation_is_pearsons_and_its_interval_covers_it():
    rng = np.random.default_rng(0)
    x = rng.normal(size=40)
    y = 0.5 * x + rng.normal(scale=0.5, size=40)
    takes = [f"t{i}" for i in range(40)]
    corr = error_correlation(dict(zip(takes, x)), dict(zip(takes, y)), replicates=2000)
    assert corr.r == pytest.approx(np.corrcoef(x, y)[0, 1], abs=1e-12) and corr.takes == 40
    assert corr.low < corr.r < corr.high and corr.high - corr.low < 0.6
    assert pearson(x, 3 * x + 1) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="at least 3"):
        error_correlation({"a": 1.0, "b": 2.0}, {"a": 1.0, "b": 2.0})


def test_the_command_pairs_each_takes_drift_with_its_error(prepared_cache, tmp_path, capsys):
    """An error that is the takes' height drift, exactly: r = +1 for the height row (for the
    folder alone and for it given as two seeds)."""
    cache = MotionCache(prepared_cache)
    ref = Reference.of(cache.split_features("train"))
    per_take = measure_drift(ref, cache.split_features("test"), cache.offsets).per_take
    scores = tmp_path / "scores"
    scores.mkdir()
    record = {"version": 1, "sources": {t: "cmu" for t in per_take},
              "methods": {"had": {t: {"mpjpe": 2.0 * row["height"] + 1.0} for t, row in per_take.items()}}}
    (scores / "per_take.json").write_text(json.dumps(record))
    out = tmp_path / "drift"
    assert cli_main(["drift", "--cache", str(prepared_cache), "--split", "val", "--split", "test",
                     "--scores", f"{scores}:had", "--scores", f"{scores}:had,{scores}:had", "--out", str(out)]) == 0
    written = json.loads((out / "drift.json").read_text())
    assert set(written["input"]) == {"train: cmu", "val: cmu", "test: cmu"}
    assert written["input"]["train: cmu"]["height"]["offset"] < 1e-6
    measured = {e["take"] for e in cache.manifest["takes"] if e["split"] in ("val", "test") and e.get("file")}
    assert set(written["per_take"]) == set(written["sources"]) == measured  # not the training takes
    assert len(written["correlations"]) == 2  # one per --scores: a method, and the same twice as two seeds
    for by_group in written["correlations"].values():
        assert by_group["height"]["test: cmu"]["r"] == pytest.approx(1.0)
        assert abs(by_group["orientation"]["test: cmu"]["r"]) < 0.999
    assert "height" in (out / "drift.md").read_text() and "| test: cmu (" in capsys.readouterr().out
    assert cli_main(["drift", "--cache", str(prepared_cache), "--split", "nothing"]) == 2

"""Plausible tracking or a clear word (issue #24, item 9): the example take written each wrong
way (centimetres, w-first quaternions, the other convention) is refused in one line naming
the option that reads it right, and with that option it gives the example's own take."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from had_lightning import cli
from had_lightning.apps.api import tracking_from_arrays
from had_lightning.apps.device import TrackingError, to_unity
from had_lightning.apps.tracking_io import load_tracking, read_tracking, write_tracking

from apps_support import EXAMPLE_CSV, REPO

PRETRAINED = REPO / "pretrained" / "had_default"


@pytest.fixture(scope="module")
def example():
    return read_tracking(EXAMPLE_CSV)


def _wrong(example, how: str):
    """(time, positions, quaternions) of the example as a file written ``how`` holds them."""
    pos, quat = example.positions.copy(), example.quaternions.copy()
    if how == "cm":
        pos = pos * 100.0
    elif how == "mm":
        pos = pos * 1000.0
    elif how == "wxyz":
        quat = np.roll(quat, 1, axis=-1)  # w, x, y, z
    elif how == "unity":
        amass = load_tracking(EXAMPLE_CSV)
        p, q = to_unity(amass.positions, amass.rotations)
        pos, quat = p.numpy(), q.numpy()
    return example.time, pos, quat


@pytest.mark.parametrize(("how", "fix", "option"), [
    ("cm", "pass --unit cm", {"unit": "cm"}),
    ("mm", "pass --unit mm", {"unit": "mm"}),
    ("wxyz", "pass --quat-order wxyz", {"quat_order": "wxyz"}),
    ("unity", "pass --convention unity", {"convention": "unity"}),
])
def test_a_take_read_the_wrong_way_names_the_fix(example, how: str, fix: str, option: dict) -> None:
    time, pos, quat = _wrong(example, how)
    with pytest.raises(TrackingError) as caught:
        tracking_from_arrays(time, pos, quat, source="take.csv")
    message = str(caught.value)
    assert "\n" not in message and message.startswith("take.csv: ") and message.endswith(fix), message
    right = tracking_from_arrays(time, pos, quat, source="take.csv", **option)
    truth = tracking_from_arrays(example.time, example.positions, example.quaternions)
    torch.testing.assert_close(right.positions, truth.positions, atol=1e-5, rtol=0)
    torch.testing.assert_close(right.rotations, truth.rotations, atol=1e-5, rtol=0)


def test_a_unit_given_on_a_metre_file_is_refused(example) -> None:
    with pytest.raises(TrackingError, match="the positions look like metres: pass --unit m$"):
        tracking_from_arrays(example.time, example.positions, example.quaternions, unit="cm")


def test_the_example_itself_passes(example) -> None:
    tracking = tracking_from_arrays(example.time, example.positions, example.quaternions)
    assert tracking.notes == [] and tracking.num_frames == example.num_frames


@pytest.mark.parametrize(("how", "fix"), [("cm", "--unit cm"), ("wxyz", "--quat-order wxyz")])
def test_reconstruct_refuses_in_one_line_and_writes_nothing(example, tmp_path: Path, capsys, how: str, fix: str
                                                            ) -> None:
    take = tmp_path / "take.csv"
    write_tracking(take, *_wrong(example, how))
    out = tmp_path / "body.bvh"
    code = cli.main(["reconstruct", "--run", str(PRETRAINED), "--input", str(take), "--output", str(out),
                     "--threads", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith(f"error: {take}: ") and err[0].endswith(fix), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.csv"]

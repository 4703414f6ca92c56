"""Messages that name the user's own file (issue #24, item 8): an AMC read with ``--asf``
from elsewhere, and a file that is no ``.npz`` given as an AMASS take."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from had_lightning.apps.reconstruct import tracking_from_mocap
from had_lightning.data.convert import ReaderOptions, convert_file
from had_lightning.data.motion import MocapError

SUBJECT = "cmu/asfamc/02"


@pytest.fixture()
def amc_apart(mocap_root: Path, tmp_path: Path) -> tuple[Path, Path]:
    """02_01.amc in one folder, its skeleton 02.asf in another (so ``--asf`` is needed)."""
    (tmp_path / "takes").mkdir()
    (tmp_path / "skeletons").mkdir()
    amc = tmp_path / "takes" / "02_01.amc"
    asf = tmp_path / "skeletons" / "02.asf"
    shutil.copyfile(mocap_root / SUBJECT / "02_01.amc", amc)
    shutil.copyfile(mocap_root / SUBJECT / "02.asf", asf)
    return amc, asf


def _offsets(mocap_root: Path) -> "torch.Tensor":  # noqa: F821
    import torch

    return torch.from_numpy(convert_file(mocap_root / SUBJECT / "02_01.amc", ReaderOptions()).offsets)


def test_an_amc_read_with_asf_elsewhere_matches_the_one_beside_it(mocap_root: Path, amc_apart) -> None:
    amc, asf = amc_apart
    offsets = _offsets(mocap_root)
    apart, _ = tracking_from_mocap(amc, offsets, asf=asf)
    beside, _ = tracking_from_mocap(mocap_root / SUBJECT / "02_01.amc", offsets)
    np.testing.assert_array_equal(apart.positions.numpy(), beside.positions.numpy())
    assert apart.source == str(amc)


def test_a_broken_amc_with_asf_elsewhere_names_the_users_file(mocap_root: Path, amc_apart) -> None:
    amc, asf = amc_apart
    amc.write_text(amc.read_text().replace("rtibia 11.5302", "rtibia eleven", 1))
    with pytest.raises(MocapError) as caught:
        tracking_from_mocap(amc, _offsets(mocap_root), asf=asf)
    message = str(caught.value)
    assert message.startswith(f"{amc}: ") and "had_amc" not in message and "/tmp/had" not in message, message


def test_a_broken_asf_given_with_asf_is_named(mocap_root: Path, amc_apart) -> None:
    amc, asf = amc_apart
    asf.write_text("")
    with pytest.raises(MocapError) as caught:
        tracking_from_mocap(amc, _offsets(mocap_root), asf=asf)
    assert str(caught.value) == f"{asf}: empty file"


@pytest.mark.parametrize(("content", "fault"), [
    (b"time,head_px\n0.0,1.0\n", "not an .npz archive (a text file)"),
    (b"\x93NUMPY\x01\x00garbage", "not an .npz archive (not a zip archive)"),
])
def test_a_file_that_is_no_npz_is_not_asked_for_smplh(tmp_path: Path, content: bytes, fault: str) -> None:
    path = tmp_path / "take.npz"
    path.write_bytes(content)
    with pytest.raises(MocapError) as caught:
        convert_file(path, ReaderOptions())
    assert str(caught.value).startswith(f"{path}: {fault}") and "SMPL-H" not in str(caught.value)


def test_a_real_amass_take_still_asks_for_smplh(tmp_path: Path) -> None:
    path = tmp_path / "take_poses.npz"
    np.savez(path, poses=np.zeros((4, 156)), trans=np.zeros((4, 3)), mocap_framerate=np.array(60.0))
    with pytest.raises(MocapError, match="an AMASS file needs the SMPL-H model: pass --smplh PATH"):
        convert_file(path, ReaderOptions())

"""Splits that match their sources (issue #24, item 5): a split whose ids match no take, or
that leaves val or test empty, is one ``error:`` line naming the file and a few ids, and
nothing is written; every bundled split fits the bundled data."""

from __future__ import annotations

from pathlib import Path

import pytest

from had_lightning import cli
from had_lightning.data.sources import discover
from had_lightning.data.splits import SplitError, assign_sides, check_split_matches, load_split

SPLITS = Path(__file__).resolve().parents[1] / "configs" / "data" / "splits"
#: The split files written for the mocap root (CMU + bandai2); the amass_* ones are for an AMASS root.
MOCAP_ROOT_SPLITS = ("bundled", "bundled_motion_athletic", "bundled_motion_dance", "bundled_motion_locomotion",
                     "cmu_bandai2", "cmu_to_bandai2", "bandai2_to_cmu")


def _prepare(tmp_path: Path, capsys, *args: str) -> tuple[int, list[str]]:
    code = cli.main(["data", "prepare", "--out", str(tmp_path / "cache"), "--quiet", *args])
    return code, capsys.readouterr().err.strip().splitlines()


def test_ids_relative_to_another_folder_are_refused(mocap_root: Path, tmp_path: Path, capsys) -> None:
    """The issue's case: --source .../cmu with bundled.yaml (ids cmu/...) put every take in train."""
    split = SPLITS / "bundled.yaml"
    code, err = _prepare(tmp_path, capsys, "--source", str(mocap_root / "cmu"), "--split", str(split))
    assert code == 2 and len(err) == 1, err
    line = err[0]
    assert line.startswith(f"error: {split}: none of its ") and "take ids (e.g. cmu/" in line
    assert "its ids start with 'cmu/'" in line
    assert not (tmp_path / "cache").exists()


def test_a_split_that_leaves_test_empty_is_refused(mocap_root: Path, tmp_path: Path, capsys) -> None:
    source = tmp_path / "src" / "02"
    source.mkdir(parents=True)
    for name in ("02.asf", "02_01.amc", "02_02.amc"):
        (source / name).write_bytes((mocap_root / "cmu/asfamc/02" / name).read_bytes())
    split = tmp_path / "split.yaml"
    split.write_text("default: train\ntest: [02/02_09, 02/02_10]\n")
    code, err = _prepare(tmp_path, capsys, "--source", str(source.parent), "--split", str(split))
    assert code == 2 and len(err) == 1, err
    assert err[0] == (f"error: {split}: none of its 2 take ids (e.g. 02/02_09, 02/02_10) matches a take of the "
                      "sources (their ids look like 02/02_01, 02/02_02)")
    split.write_text("default: train\ntest: [02/02_09]\nval: [02/02_02]\n")  # one id matches, test gets none
    code, err = _prepare(tmp_path, capsys, "--source", str(source.parent), "--split", str(split))
    assert code == 2 and len(err) == 1, err
    assert err[0] == (f"error: {split}: leaves test empty (train 1, val 1, test 0 takes); its test ids are not "
                      "among the sources (e.g. 02/02_09)")
    assert not (tmp_path / "cache").exists()


def test_a_garbage_split_file_is_named(mocap_root: Path, tmp_path: Path, capsys) -> None:
    split = tmp_path / "split.yaml"
    split.write_bytes(bytes(range(256)) * 4)
    code, err = _prepare(tmp_path, capsys, "--source", str(mocap_root / "cmu"), "--split", str(split))
    assert code == 2 and len(err) == 1 and err[0].startswith(f"error: {split}: "), err
    with pytest.raises(SplitError, match="not a text"):
        load_split(split)


@pytest.fixture(scope="module")
def mocap_ids(mocap_root: Path) -> list[str]:
    return [item.take for item in discover([mocap_root])]


@pytest.mark.parametrize("name", MOCAP_ROOT_SPLITS)
def test_every_bundled_split_fits_the_mocap_root(mocap_ids: list[str], name: str) -> None:
    spec = load_split(SPLITS / f"{name}.yaml")
    ids = [t for t in mocap_ids if not spec.leaves_out(t)]
    sides = assign_sides(spec, ids)
    assert check_split_matches(spec, ids, sides) == []  # no error, and every listed id is a take
    assert {s for s in sides.values()} >= {"train", "val", "test"}


@pytest.mark.parametrize("name", ["amass_protocol1", "amass_cross_CMU"])
def test_an_amass_split_over_the_mocap_root_is_refused(mocap_ids: list[str], name: str) -> None:
    spec = load_split(SPLITS / f"{name}.yaml")
    ids = [t for t in mocap_ids if not spec.leaves_out(t)]
    with pytest.raises(SplitError, match=f"{name}.yaml: none of its"):
        check_split_matches(spec, ids, assign_sides(spec, ids))

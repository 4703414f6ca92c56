"""A prepared cache checks itself (issue #24, item 3): a corrupt or missing take is one
``error:`` line from ``fit`` and ``test``, ``data prepare`` re-converts just those takes,
and a prepare that was interrupted keeps the takes it had finished."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from had_lightning import cli
from had_lightning.data import cache as cache_module
from had_lightning.data.cache import load_manifest, prepare
from had_lightning.data.dataset import MotionCache
from had_lightning.data.integrity import JOURNAL, CacheError, file_checksum
from had_lightning.data.splits import load_split

from apps_support import REPO, tiny_overrides

BUNDLED_SPLIT = REPO / "configs" / "data" / "splits" / "bundled.yaml"
PRETRAINED_CKPT = REPO / "pretrained" / "had_default" / "checkpoints" / "best.ckpt"


def _copy(prepared_cache: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "cache"
    shutil.copytree(prepared_cache, copy)
    return copy


def _entry(cache: Path, split: str, index: int = 0) -> dict:
    return [e for e in load_manifest(cache)["takes"] if e.get("file") and e["split"] == split][index]


def _corrupt(path: Path) -> None:
    """Keep the file's size, break its bytes in the middle (a disk or a copy gone wrong)."""
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = b"\x00" * 64
    path.write_bytes(bytes(data))


def test_every_take_has_its_checksum_in_the_manifest(prepared_cache: Path) -> None:
    usable = [e for e in load_manifest(prepared_cache)["takes"] if e.get("file")]
    assert usable and all(e["checksum"] == file_checksum(prepared_cache / e["file"]) for e in usable)


@pytest.mark.parametrize("fault", ["corrupt", "truncated", "missing"])
def test_a_broken_take_is_one_line_naming_it(prepared_cache: Path, tmp_path: Path, fault: str) -> None:
    cache = _copy(prepared_cache, tmp_path)
    entry = _entry(cache, "test")
    path = cache / entry["file"]
    if fault == "corrupt":
        _corrupt(path)
    elif fault == "truncated":
        path.write_bytes(path.read_bytes()[:100])
    else:
        path.unlink()
    with pytest.raises(CacheError) as caught:
        MotionCache(cache).split_features("test")
    message = str(caught.value)
    assert "\n" not in message and message.startswith(str(path)) and entry["take"] in message
    assert ("missing" if fault == "missing" else "corrupt") in message and "data prepare" in message


def test_cli_test_and_fit_name_the_corrupt_take(prepared_cache: Path, tmp_path: Path, capsys) -> None:
    cache = _copy(prepared_cache, tmp_path)
    broken = [_entry(cache, "test"), _entry(cache, "train")]
    for entry in broken:
        _corrupt(cache / entry["file"])
    code = cli.main(["test", "--ckpt", str(PRETRAINED_CKPT), "--cache", str(cache), "--quiet"])
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line.startswith("error")]
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ") and broken[0]["take"] in err[0], err
    code = cli.main(["fit", *tiny_overrides(cache, tmp_path / "run")])
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line.startswith("error")]
    assert code == 2 and len(err) == 1 and broken[1]["take"] in err[0] and "corrupt" in err[0], err


def test_prepare_reconverts_only_the_broken_takes(prepared_cache: Path, mocap_root: Path, tmp_path: Path) -> None:
    cache = _copy(prepared_cache, tmp_path)
    takes = sorted((e for e in load_manifest(cache)["takes"] if e.get("file")), key=lambda e: e["frames"])
    corrupt, missing = takes[0], takes[1]  # the two shortest: quick to convert again
    _corrupt(cache / corrupt["file"])
    (cache / missing["file"]).unlink()
    untouched = {e["file"]: (cache / e["file"]).stat().st_mtime_ns for e in takes[2:]}
    report = prepare([mocap_root], cache, load_split(BUNDLED_SPLIT), progress=False)
    assert (report.converted, report.reused) == (2, len(takes) - 2) and not report.failed
    assert any("re-converted 2 take(s) whose cached file was missing or corrupt" in n for n in report.notes)
    assert {f: (cache / f).stat().st_mtime_ns for f in untouched} == untouched
    repaired = MotionCache(cache)
    original = MotionCache(prepared_cache)
    for entry in (corrupt, missing):
        np.testing.assert_array_equal(repaired.features(entry).rot6d, original.features(entry).rot6d)

    def without_checksums(folder: Path) -> list[dict]:  # np.savez stamps the time: new bytes, same arrays
        return [{k: v for k, v in e.items() if k != "checksum"} for e in load_manifest(folder)["takes"]]

    assert without_checksums(cache) == without_checksums(prepared_cache)


class _Killed(KeyboardInterrupt):
    """The process stopped after some takes were stored."""


def test_an_interrupted_prepare_keeps_the_takes_it_finished(mocap_root: Path, tmp_path: Path, monkeypatch) -> None:
    src, out = tmp_path / "src" / "02", tmp_path / "cache"
    src.mkdir(parents=True)
    names = ["02_01", "02_02", "02_03"]
    shutil.copyfile(mocap_root / "cmu/asfamc/02/02.asf", src / "02.asf")
    for name in names:
        shutil.copyfile(mocap_root / f"cmu/asfamc/02/{name}.amc", src / f"{name}.amc")
    split_file = tmp_path / "split.yaml"
    split_file.write_text("default: train\n")
    real_convert = cache_module._convert_one
    calls = []

    def dies_on_the_third(item, *args):
        calls.append(item.take)
        if len(calls) == 3:
            raise _Killed
        return real_convert(item, *args)

    monkeypatch.setattr(cache_module, "_convert_one", dies_on_the_third)
    with pytest.raises(_Killed):
        prepare([src.parent], out, load_split(split_file), progress=False)
    assert not (out / "manifest.json").exists()
    journal = [json.loads(line) for line in (out / JOURNAL).read_text().splitlines()]
    assert [e["take"] for e in journal] == ["02/02_01", "02/02_02"]

    monkeypatch.setattr(cache_module, "_convert_one", real_convert)
    report = prepare([src.parent], out, load_split(split_file), progress=False)
    assert (report.converted, report.reused) == (1, 2)
    assert "reused 2 take(s) that an interrupted `data prepare` had finished" in report.notes
    assert not (out / JOURNAL).exists()
    assert sorted(e["take"] for e in MotionCache(out).manifest["takes"] if e["file"]) == [f"02/{n}" for n in names]

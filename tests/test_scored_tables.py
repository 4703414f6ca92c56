"""``test --out`` replaces a table only on purpose (issue 24).

A copy of the shipped ``pretrained/had_cmu`` (its checkpoint and its 8-take table, written
before tables had a ``scored_on.json``) and the real bundled data cut to its shortest test
take: scoring the copy on another cache, other methods or another checkpoint into its own
folder is refused in one line, before any scoring, and leaves its table as it was; the
same table scored again is not "another table"; ``--force`` replaces it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from had_lightning.cli import main as cli_main

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "pretrained" / "had_cmu"


pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py


@pytest.fixture
def shipped_copy(tmp_path) -> Path:
    copy = tmp_path / "had_cmu"
    shutil.copytree(SHIPPED, copy)
    return copy


@pytest.fixture(scope="module")
def one_take(prepared_cache, tmp_path_factory) -> Path:
    from had_lightning.sweeps.subset import shortest_takes, subset_cache

    return subset_cache(prepared_cache, tmp_path_factory.mktemp("one_take"), shortest_takes(prepared_cache, 1))


def _tables(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.name.startswith(("metrics", "scored"))}


def _refused(argv: list[str], capsys, *words: str) -> None:
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out "), err
    assert "holds a table of something else" in err[0] and "--force" in err[0], err[0]
    for word in words:
        assert word in err[0], (word, err[0])


def test_the_shipped_table_is_not_replaced_by_one_of_another_cache(shipped_copy, one_take, capsys):
    """The issue's command: ``test --run pretrained/had_cmu --cache OTHER --out pretrained/had_cmu``."""
    before = _tables(shipped_copy)
    _refused(["test", "--run", str(shipped_copy), "--cache", str(one_take), "--out", str(shipped_copy), "--quiet"],
             capsys, "another cache", "the table's cache/bundled", "other takes (1, the table's 8)")
    assert _tables(shipped_copy) == before
    # on purpose: --force replaces it, and says what it was scored on beside it
    assert cli_main(["test", "--run", str(shipped_copy), "--cache", str(one_take), "--out", str(shipped_copy),
                     "--quiet", "--method", "han_sp", "--force"]) == 0
    scored = json.loads((shipped_copy / "scored_on.json").read_text())
    assert scored["rows"] == ["han_sp", "mean pose", "GT"] and len(scored["takes"]) == 1
    assert list(json.loads((shipped_copy / "metrics.json").read_text())) == scored["rows"]  # readers see no new key
    # ... and how it was made: the command, the commit, the checkpoint's step, the plan, the split's hashes
    record = scored["record"]
    assert record["command"].startswith("python -m had_lightning test --run ") and "--force" in record["command"]
    assert record["commit"] is None or len(record["commit"]) == 40
    assert record["checkpoint"]["step"] == 1024 and record["checkpoint"]["checkpoint"].endswith("best.ckpt")
    assert record["plans"]["han_sp"]["step_plan"] == ["single"] * 8
    split = record["split"]
    assert split["run_split_file"] == "configs/data/splits/bundled.yaml" and len(split["run_split_file_sha1"]) == 40
    assert len(split["sides_sha1"]) == 40


def test_the_same_table_again_is_written_and_others_are_refused(shipped_copy, one_take, tmp_path, capsys):
    out = tmp_path / "tables"
    base = ["test", "--run", str(shipped_copy), "--cache", str(one_take), "--out", str(out), "--quiet"]
    assert cli_main([*base, "--method", "han_sp"]) == 0
    first = _tables(out)
    assert set(first) == {"metrics.json", "metrics.md", "metrics_by_source.json", "scored_on.json"}
    assert cli_main([*base, "--method", "han_sp"]) == 0  # identical: a re-score is not another table
    assert _tables(out) == first
    capsys.readouterr()
    _refused([*base, "--method", "han_ap"], capsys, "other rows (han_ap, mean pose, GT; the table's han_sp,")
    _refused([*base, "--method", "han_sp", "--split", "val"], capsys, "another split (val, the table's test)")
    _refused([*base, "--method", "han_sp", "sampler.steps=2"], capsys, "sampler.steps=2, the table's 8")
    other = shipped_copy / "checkpoints" / "other.ckpt"
    ckpt = torch.load(shipped_copy / "checkpoints" / "best.ckpt", weights_only=True)
    key = next(k for k in ckpt["state_dict"] if k.endswith("weight"))
    ckpt["state_dict"][key] = ckpt["state_dict"][key] * 1.01
    torch.save(ckpt, other)
    _refused(["test", "--ckpt", str(other), *base[3:], "--method", "han_sp"], capsys, "another checkpoint")
    assert _tables(out) == first
    # a table of before the sidecar: read from metrics.md's first line and metrics.json's rows
    (out / "scored_on.json").unlink()
    assert cli_main([*base, "--method", "han_sp"]) == 0
    capsys.readouterr()
    (out / "scored_on.json").unlink()
    _refused([*base, "--method", "han_ap"], capsys, "other rows")

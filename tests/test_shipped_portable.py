"""No shipped run names a path of the machine that trained it (issue 24).

Every ``pretrained/*/checkpoints/*.ckpt``'s stored hyper-parameters and every shipped
``config.yaml`` hold portable paths only (relative to the project, or ``${mocap:}/...``),
and ``ship`` makes them so: a cache outside the project becomes ``cache/<name>``, other
foreign paths are refused in one line.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import torch
import yaml

from had_lightning.cli import main as cli_main

REPO = Path(__file__).resolve().parents[1]
SHIPPED_CKPTS = sorted((REPO / "pretrained").glob("*/checkpoints/*.ckpt"))


def absolute_strings(tree, where: str = "") -> list[tuple[str, str]]:
    """(key path, value) for every string in a nested container that is an absolute path."""
    if isinstance(tree, dict):
        return [hit for k, v in tree.items() for hit in absolute_strings(v, f"{where}.{k}")]
    if isinstance(tree, (list, tuple)):
        return [hit for i, v in enumerate(tree) for hit in absolute_strings(v, f"{where}[{i}]")]
    if isinstance(tree, str) and (os.path.isabs(tree) or tree.startswith("~") or (len(tree) > 2 and tree[1:3] == ":\\")):
        return [(where, tree)]
    return []


def test_the_scan_finds_an_absolute_path():
    assert absolute_strings({"data": {"sources": ["${mocap:}", "/home/me/mocap"], "split": "configs/x.yaml"}}) == \
        [(".data.sources[1]", "/home/me/mocap")]


@pytest.mark.parametrize("ckpt", SHIPPED_CKPTS, ids=[str(p.relative_to(REPO / "pretrained")) for p in SHIPPED_CKPTS])
def test_shipped_checkpoints_hold_no_absolute_path(ckpt):
    stored = torch.load(ckpt, map_location="cpu", weights_only=True)["hyper_parameters"]
    assert absolute_strings(stored) == []


def test_shipped_configs_hold_no_absolute_path():
    configs = sorted((REPO / "pretrained").glob("*/config.yaml"))
    assert configs
    for path in configs:
        assert absolute_strings(yaml.safe_load(path.read_text())) == [], path


def _run_with(tmp_path: Path, **data) -> Path:
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    ckpt = torch.load(REPO / "pretrained" / "had_cmu" / "checkpoints" / "best.ckpt", map_location="cpu",
                      weights_only=True)
    ckpt["hyper_parameters"]["config"]["data"].update(data)
    torch.save(ckpt, run / "checkpoints" / "last.ckpt")
    return run


def test_ship_stores_a_cache_outside_the_project_as_a_project_cache(tmp_path):
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(_run_with(tmp_path, cache_dir=str(tmp_path / "my_cache"))),
                     "--out", str(out)]) == 0
    stored = torch.load(out / "checkpoints" / "best.ckpt", weights_only=True)["hyper_parameters"]
    saved = yaml.safe_load((out / "config.yaml").read_text())
    for tree in (stored["config"], saved):
        assert tree["data"]["cache_dir"] == "cache/my_cache"
        # (run_dir is the shipped folder itself: absolute here only because the test ships outside the project)
        assert absolute_strings({k: v for k, v in tree.items() if k != "run_dir"}) == []


def test_ship_refuses_a_split_only_this_machine_has(tmp_path, capsys):
    split = tmp_path / "my_split.yaml"
    shutil.copyfile(REPO / "configs" / "data" / "splits" / "bundled.yaml", split)
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(_run_with(tmp_path, split=str(split))), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: config error at 'data.split': ") and str(split) in err[0]
    assert not out.exists()

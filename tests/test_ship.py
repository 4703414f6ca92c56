"""``ship``: a run folder -> a committed pretrained/ folder (no optimiser state, portable
paths, the data's licence terms)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.inference.checkpoints import read_checkpoint
from had_lightning.training.run import load_module

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "pretrained" / "had_cmu"  # trained on the bundled CMU split


def _fake_run(tmp_path: Path, split: str | None = None) -> Path:
    """A run folder holding the shipped checkpoint plus an optimiser state (as fit writes it)."""
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    ckpt = torch.load(SHIPPED / "checkpoints" / "best.ckpt", map_location="cpu", weights_only=True)
    ckpt["optimizer_states"] = [{"state": {0: {"exp_avg": torch.zeros(10)}}}]
    if split:
        ckpt["hyper_parameters"]["config"]["data"]["split"] = split
        ckpt["hyper_parameters"]["config"]["data"]["cache_dir"] = str(tmp_path / "no_cache_here")
    torch.save(ckpt, run / "checkpoints" / "last.ckpt")
    shutil.copyfile(SHIPPED / "val_history.jsonl", run / "val_history.jsonl")
    return run


def test_ship_strips_the_optimiser_and_stores_portable_paths(tmp_path, capsys):
    run = _fake_run(tmp_path)
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(run), "--out", str(out), "sampler.steps=4"]) == 0
    ckpt = read_checkpoint(out / "checkpoints" / "best.ckpt")
    assert "optimizer_states" not in ckpt
    config = ckpt["hyper_parameters"]["config"]
    assert config["sampler"]["steps"] == 4
    assert config["data"]["split"] == "configs/data/splits/bundled.yaml"  # relative to the project
    assert all(s.startswith("${mocap:}") for s in config["data"]["sources"])
    assert "/work/" not in (out / "config.yaml").read_text()
    note = (out / "DATA.md").read_text()
    assert "mocap.cs.cmu.edu" in note and "CC BY-NC" not in note and "sampler.steps=4" in note
    module = load_module(out / "checkpoints" / "best.ckpt")
    original = load_module(SHIPPED / "checkpoints" / "best.ckpt")
    assert all(torch.equal(a, b) for a, b in zip(module.state_dict().values(), original.state_dict().values()))
    # not over a folder that holds something, unless forced; only evaluation keys on the way
    assert cli_main(["ship", "--run", str(run), "--out", str(out)]) == 2
    assert cli_main(["ship", "--run", str(run), "--out", str(tmp_path / "x"), "han.latent_dim=8"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(line.startswith("error: ") for line in err)
    assert not (tmp_path / "x").exists()


def test_ship_force_leaves_nothing_of_the_earlier_shipment(tmp_path):
    """Replacing a shipped run with one that has fewer tables (no budget checkpoints, no
    scores yet) must not keep the old run's budgets.jsonl, metrics or cmu_test/ beside it."""
    run = _fake_run(tmp_path)
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(run), "--out", str(out)]) == 0
    for name in ("budgets.jsonl", "metrics.json", "cmu_test/metrics.json"):
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_text("{}\n")
    (out / "NOTES.txt").write_text("the user's own")
    assert cli_main(["ship", "--run", str(run), "--out", str(out), "--force"]) == 0
    assert not (out / "budgets.jsonl").exists() and not (out / "metrics.json").exists() and not (out / "cmu_test").exists()
    assert (out / "checkpoints" / "best.ckpt").exists() and (out / "val_history.jsonl").exists()
    assert (out / "NOTES.txt").read_text() == "the user's own"


def test_a_run_that_saw_bandai2_ships_with_the_non_commercial_term(tmp_path):
    run = _fake_run(tmp_path, split=str(REPO / "configs" / "data" / "splits" / "cmu_bandai2.yaml"))
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(run), "--out", str(out)]) == 0
    note = (out / "DATA.md").read_text()
    assert "CC BY-NC 4.0" in note and "non-commercial" in note and "arXiv:2306.08861" in note


def test_ship_test_scores_the_shipped_folder_as_test_run_would(tmp_path, mocap_root):
    # One CMU take prepared on its own as a test folder: `ship --test` writes the shipped
    # folder's metrics.json, and `test --run OUT` on the same folder gives those numbers.
    import json

    from had_lightning.data.cache import prepare
    from had_lightning.data.splits import SplitSpec

    source = tmp_path / "mine"
    source.mkdir()
    (source / "04.bvh").symlink_to(mocap_root / "cmu" / "bvh" / "daz" / "martial" / "04.bvh")
    folder = tmp_path / "folder"
    assert prepare([source], folder, SplitSpec(default="test"), progress=False).usable
    out = tmp_path / "shipped"
    assert cli_main(["ship", "--run", str(_fake_run(tmp_path)), "--out", str(out), "--test", "--cache", str(folder),
                     "sampler.steps=2"]) == 0
    shipped = json.loads((out / "metrics.json").read_text())
    assert {"had", "GT"} <= set(shipped) and (out / "metrics.md").exists()
    assert cli_main(["test", "--run", str(out), "--cache", str(folder), "--method", "had", "--quiet",
                     "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())
    assert again["had"] == pytest.approx(shipped["had"], abs=1e-6)
    assert 1.0 < shipped["had"]["mpjpe"] < 60.0  # cm: a trained pair on a real take, not a unit slip

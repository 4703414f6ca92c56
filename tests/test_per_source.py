"""``test`` reports each source beside the pooled mean, and ``compare`` pairs two rows by take.

A copy of the shipped ``pretrained/had_cmu`` scored on the three shortest real test takes of
the bundled data, one of them re-labelled as coming from another studio in the cache's
manifest (the field ``data prepare`` writes per take).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from had_lightning.cli import main as cli_main
from had_lightning.metrics.functional import METRIC_KEYS

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "pretrained" / "had_cmu"

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py


@pytest.fixture(scope="module")
def scored(prepared_cache, tmp_path_factory) -> tuple[Path, str]:
    """(the test --out folder, the re-labelled take) for han_sp of the shipped pair."""
    from had_lightning.sweeps.subset import subset_cache

    tmp = tmp_path_factory.mktemp("per_source")
    manifest = json.loads((prepared_cache / "manifest.json").read_text())
    tests = sorted((e for e in manifest["takes"] if e["split"] == "test" and e.get("file")), key=lambda e: e["frames"])
    takes = [e["take"] for e in tests[:3]]
    cache = subset_cache(prepared_cache, tmp / "cache", takes)
    sub = json.loads((cache / "manifest.json").read_text())
    for entry in sub["takes"]:
        if entry["take"] == takes[0]:
            entry["source"] = "studio_b"
    (cache / "manifest.json").write_text(json.dumps(sub))
    run = tmp / "had_cmu"
    shutil.copytree(SHIPPED, run)
    out = tmp / "scored"
    assert cli_main(["test", "--run", str(run), "--cache", str(cache), "--out", str(out), "--quiet",
                     "--method", "han_sp"]) == 0
    return out, takes[0]


def test_each_source_gets_its_own_rows_and_they_make_the_pooled_mean(scored):
    out, moved = scored
    pooled = json.loads((out / "metrics.json").read_text())
    parts = json.loads((out / "metrics_by_source.json").read_text())
    assert set(parts) == {"cmu", "studio_b"}
    assert list(pooled) == ["han_sp", "mean pose", "GT"]  # metrics.json keeps its shape
    for method in pooled:
        for key in METRIC_KEYS:
            mixed = (2 * parts["cmu"][method][key] + parts["studio_b"][method][key]) / 3
            assert mixed == pytest.approx(pooled[method][key], rel=1e-12, abs=1e-12), (method, key)
    record = json.loads((out / "per_take.json").read_text())
    assert record["sources"][moved] == "studio_b"
    one = record["methods"]["han_sp"][moved]
    assert {k: one[k] for k in METRIC_KEYS} == pytest.approx(parts["studio_b"]["han_sp"])
    text = (out / "metrics.md").read_text()
    assert "### cmu (2 takes)" in text and "### studio_b (1 takes)" in text
    # The per-source errors differ: the split is real, not the pooled row printed twice.
    assert parts["cmu"]["han_sp"]["mpjpe"] != pytest.approx(parts["studio_b"]["han_sp"]["mpjpe"])


def test_compare_gives_the_paired_difference_of_two_rows(scored, capsys, tmp_path):
    out, _ = scored
    capsys.readouterr()
    rows_file = tmp_path / "rows.json"
    assert cli_main(["compare", f"{out}:han_sp", "--against", f"{out}:mean pose", "--metric", "mpjpe",
                     "--replicates", "500", "--out", str(rows_file)]) == 0
    printed = capsys.readouterr().out
    assert "| MPJPE (cm) | all | 3 |" in printed and "| MPJPE (cm) | cmu | 2 |" in printed
    rows = {r["source"]: r for r in json.loads(rows_file.read_text())["rows"]}
    per_take = json.loads((out / "per_take.json").read_text())["methods"]
    diffs = [per_take["han_sp"][t]["mpjpe"] - per_take["mean pose"][t]["mpjpe"] for t in per_take["han_sp"]]
    assert rows["all"]["difference"] == pytest.approx(sum(diffs) / 3)
    assert rows["all"]["low"] <= rows["all"]["difference"] <= rows["all"]["high"]
    assert min(diffs) - 1e-9 <= rows["all"]["low"] and rows["all"]["high"] <= max(diffs) + 1e-9
    assert cli_main(["compare", f"{out}:no_such", "--against", f"{out}:han_sp"]) == 2
    assert "no method 'no_such'" in capsys.readouterr().err


def test_arm_ik_rows_put_the_wrists_on_the_trackers_and_leave_the_rest(scored, tmp_path):
    """``eval.arm_ik=true``: a ``han_sp+ik`` row from the same predictions; the protocol row is unchanged."""
    out, _ = scored
    run, cache = out.parent / "had_cmu", out.parent / "cache"
    ik_out = tmp_path / "ik"
    assert cli_main(["test", "--run", str(run), "--cache", str(cache), "--out", str(ik_out), "--quiet",
                     "--method", "han_sp", "eval.arm_ik=true"]) == 0
    plain = json.loads((out / "metrics.json").read_text())
    rows = json.loads((ik_out / "metrics.json").read_text())
    assert list(rows) == ["han_sp", "han_sp+ik", "mean pose", "GT"]
    # the network-only row is what it was (to float32 summation order: MPJRE moved 1.5e-8 relative
    # on a loaded machine; the IK moves what it touches by centimetres)
    assert rows["han_sp"] == pytest.approx(plain["han_sp"], rel=1e-6)
    net, ik = rows["han_sp"], rows["han_sp+ik"]
    assert net["hand_pe"] > 3.0 and ik["hand_pe"] < 0.1, (net["hand_pe"], ik["hand_pe"])  # cm
    for key in ("lower_pe", "root_pe", "lower_jitter"):  # legs and root: not the IK's
        assert ik[key] == pytest.approx(net[key], rel=1e-9, abs=1e-9), key
    assert ik["upper_pe"] < net["upper_pe"]


def test_per_take_records_say_where_the_wrist_error_comes_from(scored):
    """The arm-chain diagnostics beside the protocol metrics: the wrist's error is the protocol's
    hand PE, and the arm's own share of it is no larger than the wrist error plus the shoulder's."""
    out, _ = scored
    for take, values in json.loads((out / "per_take.json").read_text())["methods"]["han_sp"].items():
        assert values["wrist_pe"] == pytest.approx(values["hand_pe"], rel=1e-6), take
        assert values["wrist_from_shoulder_pe"] <= values["wrist_pe"] + values["shoulder_pe"] + 1e-9
        assert 0 < values["shoulder_pe"] < values["wrist_pe"]  # a network's shoulder is closer than its hand
    assert "wrist_pe" not in json.loads((out / "metrics.json").read_text())["han_sp"]  # the protocol's keys only

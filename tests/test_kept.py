"""Kept trials (``sweeps/kept.py``, ``table --keep``): a table remade in a fresh checkout,
whose runs/ is empty, from the few kB of each trial committed under results/sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from had_lightning.cli import main as cli_main
from had_lightning.evaluation.per_source import PER_TAKE_VERSION
from had_lightning.sweeps import claims, kept, paper, tables
from had_lightning.sweeps.tables import TABLE5_METHODS


def _trial(folder, method: str, seed: int, values: np.ndarray) -> dict:
    """A finished table5_folds trial folder as a train trial leaves it: its record, its test's
    metrics and per-take values, and a checkpoint that must not be kept."""
    takes = [f"cmu/t{i:02d}" for i in range(len(values))]
    per_take = {t: {"mpjpe": float(v), "jitter": float(v) / 2} for t, v in zip(takes, values)}
    means = {m: float(values.mean()) for m in paper.TABLE5_COLUMNS} | {"jitter": float(values.mean()) / 2}
    (folder / "test").mkdir(parents=True)
    (folder / "checkpoints").mkdir()
    (folder / "checkpoints" / "best.ckpt").write_bytes(b"\0" * 4096)
    (folder / "test" / "metrics.json").write_text(json.dumps({method: means}))
    (folder / "test" / "per_take.json").write_text(json.dumps({"version": PER_TAKE_VERSION, "sources": {},
                                                               "methods": {method: per_take}}))
    (folder / "val_history.jsonl").write_text(json.dumps({method: {"mpjpe": means["mpjpe"] + 1}}) + "\n")
    record = {"sweep": "table5_folds", "table": "table5", "row": f"{method}-cmu_subjects-shipped", "seed": seed,
              "params": {"method": method, "fold": "cmu_subjects", "recipe": "shipped"}, "folder": str(folder),
              "method": method, "metrics": {"val": {method: {"mpjpe": means["mpjpe"] + 1}},
                                            "test": {method: means}}}
    (folder / "trial.json").write_text(json.dumps(record))
    return record


@pytest.fixture()
def sweep_runs(tmp_path):
    """runs/sweeps/table5_folds.only-fold=cmu_subjects with every method, 2 seeds: HAD 1 cm
    better than AGRoL on every take."""
    rng = np.random.default_rng(0)
    level = rng.uniform(5, 15, 20)
    runs = tmp_path / "runs" / "sweeps" / "table5_folds.only-fold=cmu_subjects"
    offset = {"had": -1.0, "agrol": 0.0, "agrol_mlp": 0.5, "avatarposer": 0.2}
    for method in TABLE5_METHODS:
        for seed in (0, 1):
            _trial(runs / f"{method}-seed{seed}-abc{seed}", method, seed, level + offset[method] + rng.normal(0, .1, 20))
    return runs


def _claims(table) -> dict:
    return {(c.lower, c.higher, c.metric): c.verdict() for c in claims.table5_claims(table)}


def test_a_kept_sweep_rebuilds_its_table_and_paired_claims_without_its_runs(sweep_runs, tmp_path):
    before = tables.build("table5", sweep_runs)
    written = kept.keep(tables.table_records("table5", sweep_runs), root=tmp_path / "kept")
    assert len(written) == 8 and written[0].parent == tmp_path / "kept" / sweep_runs.name
    assert not list((tmp_path / "kept").rglob("*.ckpt"))  # the light files only
    assert {p.name for p in written[0].rglob("*") if p.is_file()} == \
        {"trial.json", "val_history.jsonl", "metrics.json", "per_take.json"}
    for trial in sweep_runs.iterdir():  # a fresh checkout: no runs/
        for f in sorted(trial.rglob("*"), reverse=True):
            f.unlink() if f.is_file() else f.rmdir()
        trial.rmdir()
    after = tables.build("table5", tmp_path / "kept" / sweep_runs.name)
    assert after.to_csv() == before.to_csv()
    paired = _claims(after)
    assert paired == _claims(before)
    assert paired[("had/cmu_subjects/shipped", "agrol/cmu_subjects/shipped", "mpjpe")].startswith("holds")
    # the records read back point at the kept folders (where their per-take files are)
    assert all(r["folder"].startswith(str(tmp_path / "kept")) for r in tables.table_records("table5", tmp_path / "kept"))


def test_a_trial_kept_and_still_in_runs_counts_once_and_keeping_again_is_a_no_op(sweep_runs, tmp_path):
    root = tmp_path / "kept"
    kept.keep(tables.table_records("table5", sweep_runs), root=root)
    both = tables.table_records("table5", [sweep_runs, root / sweep_runs.name])
    assert len(both) == 8 and all(r["folder"].startswith(str(sweep_runs)) for r in both)  # runs/ first wins
    assert tables.build("table5", [sweep_runs, root]).to_csv() == tables.build("table5", sweep_runs).to_csv()
    assert kept.keep(tables.table_records("table5", root), root=root) == []  # read from the kept root itself


def test_the_committed_tables_folder_stays_a_written_table_beside_kept_trials(sweep_runs, tmp_path, monkeypatch):
    results = tmp_path / "results"
    monkeypatch.setattr(tables, "KEPT_ROOT", results / "sweeps")
    tables.build("table5", sweep_runs).write(results / "table5")
    kept.keep(tables.table_records("table5", sweep_runs), root=results / "sweeps")
    assert tables.written_csv("table5", results) == results / "table5.csv"
    assert tables.build("table5", results).to_csv() == tables.build("table5", sweep_runs).to_csv()


def test_table_keep_copies_the_trials_and_a_gone_trial_folder_is_an_error(sweep_runs, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(kept, "KEPT_ROOT", tmp_path / "kept")
    assert cli_main(["table", "table5", "--runs", str(sweep_runs), "--keep"]) == 0
    assert "kept 8 trial(s)" in capsys.readouterr().out
    assert len(list((tmp_path / "kept").rglob("trial.json"))) == 8
    assert cli_main(["table", "table1", "--keep"]) == 2
    record = tables.table_records("table5", sweep_runs)[0]
    record["folder"] = str(tmp_path / "runs" / "sweeps" / "gone" / "trial")
    with pytest.raises(FileNotFoundError, match="trial folder is gone"):
        kept.keep([record], root=tmp_path / "kept")


def test_sweep_keep_copies_each_trial_as_it_finishes_and_passes_the_root_to_its_workers(tmp_path):
    from had_lightning.sweeps.launch import launch, quiet_optuna, worker_command
    from had_lightning.sweeps.spec import load_spec

    path = tmp_path / "table5_folds.yaml"  # synthetic trials named as Table 5's sweep
    path.write_text("name: table5_folds\nkind: synthetic\ntable: table5\nseconds: 0\nseeds: [0, 1]\n"
                    "space:\n  method: [had, agrol]\n")
    spec = load_spec(path)
    quiet_optuna()
    runs = tmp_path / "runs" / "table5_folds"
    study, state = launch(spec, f"sqlite:///{tmp_path / 's.db'}", root=runs, keep_root=tmp_path / "kept")
    assert state.left == 0
    assert sorted(p.parent.name for p in (tmp_path / "kept").rglob("trial.json")) == \
        sorted(p.parent.name for p in runs.rglob("trial.json")) and len(list(runs.rglob("trial.json"))) == 4
    assert tables.build("table5", tmp_path / "kept").to_csv() == tables.build("table5", runs).to_csv()
    cmd = worker_command(spec, "sqlite:///s.db", "table5_folds", [], None, 30, runs, tmp_path / "kept")
    assert cmd[cmd.index("--keep") + 1] == str((tmp_path / "kept").resolve())
    assert "--keep" not in worker_command(spec, "sqlite:///s.db", "table5_folds", [], None, 30, runs)


def test_table_with_no_source_reads_runs_then_the_kept_trials(sweep_runs, tmp_path, monkeypatch):
    """``table table5`` in a fresh checkout: runs/sweeps empty, the kept trials committed."""
    kept_root = tmp_path / "results" / "sweeps"
    kept.keep(tables.table_records("table5", sweep_runs), root=kept_root)
    expected = tables.build("table5", sweep_runs).to_csv()
    monkeypatch.setattr(tables, "KEPT_ROOT", kept_root)
    monkeypatch.setattr(tables, "SWEEP_RUNS", tmp_path / "fresh" / "runs" / "sweeps")  # nothing there
    assert tables.build("table5").to_csv() == expected
    assert tables.default_source("table5") == str(tables.RESULTS_DIR)  # the notebook shows the committed table
    monkeypatch.setattr(tables, "SWEEP_RUNS", sweep_runs.parent)  # and with the runs still there: once each
    assert len(tables.table_records("table5")) == 8 and tables.build("table5").to_csv() == expected


def test_an_evaluate_trials_val_folder_is_kept_too(sweep_runs, tmp_path):
    """Tables 3 and 4 score val and test into folders of their own (``table --split val``)."""
    record = tables.table_records("table5", sweep_runs)[0]
    folder = Path(record["folder"])
    (folder / "val").mkdir()
    (folder / "val" / "per_take.json").write_text((folder / "test" / "per_take.json").read_text())
    record["metrics"]["val"] = record["metrics"]["test"]
    (written,) = kept.keep([record], root=tmp_path / "kept")
    assert (written / "val" / "per_take.json").is_file() and (written / "test" / "per_take.json").is_file()

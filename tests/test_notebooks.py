"""Every notebook runs top to bottom on tiny studies made here.

The studies run the real sweep files with ``kind: synthetic`` trials (made-up numbers,
no model: the training and evaluation trials are tested in test_sweeps.py), so what is
under test is the notebooks and the table and plot code they call.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import nbformat
import optuna
import pytest
from nbclient import NotebookClient

from had_lightning.metrics import METRIC_KEYS
from had_lightning.sweeps.launch import make_sampler, quiet_optuna
from had_lightning.sweeps.objective import Objective
from had_lightning.sweeps.spec import SweepKind, load_spec
from had_lightning.sweeps.tables import TABLE_SWEEPS

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, str]:
    """Environment variables pointing each notebook at a tiny study of its own."""
    quiet_optuna()
    root = tmp_path_factory.mktemp("notebook_studies")
    env = {}
    for table, sweeps in TABLE_SWEEPS.items():
        for sweep in sweeps:  # a table's sweeps all write into the table's folder
            spec = replace(load_spec(sweep), kind=SweepKind.synthetic, seconds=0.0, seeds=[0, 1])
            study = optuna.create_study(sampler=make_sampler(spec))
            study.optimize(Objective(spec, root / table), n_trials=spec.grid_size())
        env[f"HAD_{table.upper()}_SOURCE"] = str(root / table)
    runs = []
    for seed in (0, 1):  # two run folders of the same methods: Table 1's seeds
        run = root / f"run{seed}"
        run.mkdir()
        metrics = {m: {k: 1.0 + seed + i / 10 for i, k in enumerate(METRIC_KEYS)} for m in ("had", "han_sp", "han_ap")}
        metrics["GT"] = {k: 0.0 for k in METRIC_KEYS} | {"jitter": 4.0, "upper_jitter": 3.5, "lower_jitter": 4.5}
        (run / "metrics.json").write_text(json.dumps(metrics))
        runs.append(str(run))
    env["HAD_TABLE1_RUNS"] = os.pathsep.join(runs)
    return env


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4", "table5"])
def test_notebook_runs(name, sources, monkeypatch):
    for key, value in sources.items():
        monkeypatch.setenv(key, value)
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    NotebookClient(notebook, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "\n".join(o.get("data", {}).get("text/markdown", "") for o in outputs)
    assert "ours" in text and "paper" in text and " ± " in text  # two seeds: mean ± std
    if name != "table1":
        assert "holds" in text or "reversed" in text or "unresolved" in text
    assert any("image/png" in o.get("data", {}) for o in outputs), "no plot"
    for source in notebook.cells:  # the notebooks call the package; they hold no logic of their own
        if source.cell_type == "code":
            assert "def " not in source.source and "class " not in source.source


RESULTS = NOTEBOOKS.parent / "results"


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4", "table5"])
def test_written_tables_read_back_as_they_were_written(name):
    from had_lightning.sweeps import tables

    for split in ("test", "val"):
        csv = RESULTS / (f"{name}.csv" if split == "test" else f"{name}_{split}.csv")
        if not csv.exists():
            continue
        table = tables.build(name, RESULTS, split=split)
        assert table.to_csv().splitlines() == csv.read_text().splitlines()
        assert table.title == csv.with_suffix(".md").read_text().splitlines()[0].strip("*")
        assert any(row.n for row in table.rows)


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4", "table5"])
def test_committed_notebooks_show_the_committed_results(name):
    """The notebooks are committed with their outputs (GitHub shows them): those outputs are
    the committed results/ tables, and each has its figure. After new results: ``make notebooks``."""
    from had_lightning.sweeps import tables

    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert outputs and not [o for o in outputs if o.output_type == "error"]
    shown = [o.get("data", {}).get("text/markdown", "") for o in outputs]
    assert tables.build(name, RESULTS).to_markdown() in shown  # the committed table, as it is now
    assert any("image/png" in o.get("data", {}) for o in outputs)


def _budget_records() -> list[dict]:
    """Two seeds of HAD and AGRoL at two budgets (the numbers are test_budget_curve.py's concern)."""
    return [{"method": method, "seed": seed, "run": f"{method}_s{seed}", "step": step, "train_s": 30.0 * step / 512,
             "mpjpe": base + seed - step / 1024, "jitter": 2 * base + seed, "gt_jitter": 4.0,
             "excess_jitter": 2 * base + seed - 4.0}
            for method, base in (("had", 3.0), ("agrol", 5.0)) for seed in (0, 1) for step in (512, 1024)]


def test_budget_notebook_runs(tmp_path, monkeypatch):
    from had_lightning.sweeps import budget

    csv = tmp_path / "budget.csv"
    csv.write_text(budget.records_csv(_budget_records()))
    monkeypatch.setenv("HAD_BUDGET_CSV", str(csv))
    notebook = nbformat.read(NOTEBOOKS / "budget_curve.ipynb", as_version=4)
    NotebookClient(notebook, timeout=120, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    shown = [o.get("data", {}).get("text/markdown", "") for o in outputs]
    assert budget.summarize(budget.records_from_csv(csv)).to_markdown() in shown
    assert any("image/png" in o.get("data", {}) for o in outputs), "no plot"
    for source in notebook.cells:
        if source.cell_type == "code":
            assert "def " not in source.source and "class " not in source.source


def test_committed_budget_notebook_shows_the_committed_records():
    from had_lightning.sweeps import budget

    # results/budget/budget.csv is committed once the budget runs are scored (issue 13 §3);
    # until then the notebook has no saved outputs (`make notebooks` skips it): skip only this one.
    if not budget.RESULTS_CSV.exists():
        pytest.skip("no results/budget/budget.csv yet")
    notebook = nbformat.read(NOTEBOOKS / "budget_curve.ipynb", as_version=4)
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert outputs and not [o for o in outputs if o.output_type == "error"]
    shown = [o.get("data", {}).get("text/markdown", "") for o in outputs]
    assert budget.summarize(budget.records_from_csv(budget.RESULTS_CSV)).to_markdown() in shown
    assert any("image/png" in o.get("data", {}) for o in outputs)

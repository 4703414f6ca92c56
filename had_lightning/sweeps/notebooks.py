"""Re-run the notebooks in place on the committed ``results/`` (``make notebooks``).

Their saved outputs (tables and figures) are what GitHub shows; ``tests/test_notebooks.py``
checks that those outputs are the committed tables. Needs the ``[test]`` extra (nbclient).
Run: ``python -m had_lightning.sweeps.notebooks [notebooks/table1.ipynb ...]`` (default: all).
A notebook whose committed input (``INPUTS``) is not in ``results/`` yet is skipped, not run.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .budget import RESULTS_CSV as BUDGET_CSV
from ..roots import REPO_ROOT

NOTEBOOK_DIR = REPO_ROOT / "notebooks"
#: The variables that point a notebook elsewhere (the tests' tiny studies): cleared here.
SOURCE_VARIABLES = ("HAD_TABLE1_RUNS", *(f"HAD_TABLE{n}_SOURCE" for n in range(2, 6)), "HAD_BUDGET_CSV")
#: The committed results a notebook reads that may not exist yet (the table notebooks' always do).
INPUTS = {"budget_curve.ipynb": BUDGET_CSV}


def execute(paths: list[Path]) -> None:
    """Execute each notebook from its folder and save it with its outputs (no timing metadata)."""
    import nbformat
    from nbclient import NotebookClient

    for name in SOURCE_VARIABLES:
        os.environ.pop(name, None)
    for path in paths:
        needs = INPUTS.get(path.name)
        if needs is not None and not needs.exists():
            print(f"skipped {path}: no {needs.relative_to(REPO_ROOT)} yet")
            continue
        notebook = nbformat.read(path, as_version=4)
        NotebookClient(notebook, timeout=600, kernel_name="python3", record_timing=False,
                       resources={"metadata": {"path": str(path.parent)}}).execute()
        for cell in notebook.cells:  # no timestamps: a re-run on the same results changes nothing
            cell.metadata.pop("execution", None)
        nbformat.write(notebook, path)
        print(f"executed {path}")


if __name__ == "__main__":
    execute([Path(p) for p in sys.argv[1:]] or sorted(NOTEBOOK_DIR.glob("*.ipynb")))

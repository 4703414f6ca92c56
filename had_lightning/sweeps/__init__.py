"""Optuna sweeps over ``fit``/``test`` and the paper's tables built from them.

``spec`` parses a sweep file, ``objective`` runs one trial, ``launch`` holds storages
and workers, ``pruning`` is the Lightning pruning callback, ``paper`` the paper's
numbers, ``tables``/``claims``/``plots`` what the notebooks and RESULTS.md show, ``report``
what ``sweep`` prints and draws, ``notebooks`` re-runs the notebooks on ``results/``.
Nothing is imported here, so ``tables`` stays free of Lightning.

This package owns the sweep files, the Optuna studies and their storages, and the tables
and claims built from the sweeps' results; a trial is a ``training`` ``fit``/``test``.

It may import ``training`` (``pruning``; lazily in ``objective`` and the others), ``config``,
``evaluation``, ``metrics``, ``paths``, ``roots`` (where the project and the shipped files are)
and ``provenance`` (what results files record); never ``apps``, ``bench`` or ``cli``
(``tests/test_layers.py``).
"""

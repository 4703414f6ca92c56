"""``python -m had_lightning bench``: what HAD and its peers cost on this machine, as ratios.

Everything is measured in one process, candidates interleaved and repeated, medians
taken, because the machine may be shared: only ratios within one run are claims. One entry
point, ``commands`` (the CLI: bench.json, the markdown table, the figure), which runs
``suite`` (the options and the run: bench.json's dict) and prints ``report`` (the table).
The measurements are grouped by what they measure, one file per question:

* ``sampling/``: what making poses costs: offline cost per pose and its scaling, online
  latency, the offline operating points and the online frontier, the compile payoff, bf16's
  accuracy, the vmapped PMR pair, the kernel swaps, time by op, the roofline figure, the arm IK,
  the offline joins' seams and cost (``--joins``);
* ``training/``: what training costs: the Lightning step's overhead and data waiting,
  eager against compiled steps/s, samples/s by way of running (``--training-speedup``);
* ``tools/``: the instruments: timing, FLOP counting, the matmul peak, and the subjects
  (each method at a named size with random weights).

This package owns the measurements (timing, FLOPs, latency, throughput, the bench.json
table); it owns no predictor: everything it times is ``inference``'s (``predictor``,
``batch_predictor``, ``frame_predictor``, ``Backend``) or ``training``'s ``MotionModule``.

It may import ``inference``, ``training``, ``config``, ``data``, ``models``, ``diffusion``,
``evaluation``, ``geometry``, ``threads``, ``roots`` and ``apps``; never ``sweeps``, ``cli``
(``tests/test_layers.py``).
"""

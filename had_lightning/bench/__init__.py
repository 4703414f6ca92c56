"""``python -m had_lightning bench``: what HAD and its peers cost on this machine, as ratios.

Everything is measured in one process, candidates interleaved and repeated, medians
taken (``timing``), because the machine may be shared: only ratios within one run are
claims. ``sampling`` (offline cost per pose), ``online`` (latency per new frame),
``training`` (Lightning against a bare loop, data waiting), ``accuracy`` (what bf16 costs
in the metrics), ``peak`` (the matmul peak the FLOP rates are read against), ``flops``
(PyTorch's FLOP counter), ``commands`` (the CLI, bench.json, the markdown table).
"""

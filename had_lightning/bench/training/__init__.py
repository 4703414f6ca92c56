"""What training costs on this machine, as ratios measured in one run:

* ``lightning_overhead``: the LightningModule's step against a bare PyTorch loop, and the
  share of a step spent waiting for data (also the bare step the others reuse);
* ``compiled_steps``: optimiser steps/s of each method, eager against ``train.compile``;
* ``ways_of_running``: training samples/s of each way of running (one process, compiled,
  two DDP processes), ``bench --training-speedup``.
"""

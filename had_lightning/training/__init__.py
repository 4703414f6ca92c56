"""Training: Lightning around the plain networks.

This package owns what needs Lightning: the ``MotionModule`` (``module``: losses, optimiser,
its ``predictor``/``method_names`` handing over to ``inference``), the data module
(``datamodule``), the HAD validation callback and progress (``callbacks``), ``fit`` and
``test`` with run folders and checkpoints (``run``, ``resume``, ``branch``, ``finite``,
``scored``, ``budget``, ``schedule``), shipping a run (``ship``) and their commands.

It may import ``inference`` (every prediction goes through it), ``config``, ``data``,
``models``, ``evaluation``, ``diffusion``, ``geometry``, ``metrics``, ``paths``, ``provenance``,
``threads``, ``stops`` and Lightning; never ``apps``, ``bench`` or ``sweeps`` (``tests/test_layers.py``).
"""

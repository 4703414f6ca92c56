"""What a user runs: reconstruct a take from tracking, stream it live, export to ONNX, render it.

This package owns the user's side: the commands (``commands``), the Python API (``api``:
``had_lightning.load_pretrained``, ``reconstruct``, ``Stream``, ``protocol_metrics``), the
file formats (``tracking_io``, ``tracking_files``, ``device``: tracking files, conventions,
calibration; ``outputs``, ``bvh_writer``: BVH/AMASS ``.npz`` writing, all or nothing), the
checks of a take (``plausibility``), the take-level flow (``reconstruct``, ``blend``,
``input_memory``), streaming of tracker frames (``online``: the causal reconstructor;
``stream_file``, ``online_eval``), rendering (``render``), loading a trained run (``model``),
the demo and ``progress``. The poses themselves come from ``inference``.

The imports run one way, top to bottom: ``api`` and ``commands`` -> ``reconstruct`` ->
``online`` (never ``reconstruct``) -> ``model``, ``outputs``, ``tracking_io`` ->
``plausibility`` -> ``device``.

It may import ``inference``, ``training`` (only ``model.load_trained`` and the ``stream``
command's cache, lazily: nothing here imports Lightning at import time), ``config``, ``data``,
``evaluation``, ``geometry``, ``metrics``, ``stops`` and ``version``; never ``bench`` or
``sweeps`` (``tests/test_layers.py``).
"""

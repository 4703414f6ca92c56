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

It may import ``inference`` (models load through ``inference.load_model``), ``config``,
``data``, ``evaluation``, ``geometry``, ``metrics``, ``roots``, ``stops`` and ``version``;
never ``training`` or Lightning (so the wheel runs it without them), ``bench`` or ``sweeps``
(``tests/test_layers.py``).
"""

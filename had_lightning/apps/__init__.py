"""What a user runs: reconstruct a take from tracking, stream it live, export to ONNX, render it.

The imports run one way, top to bottom:

* ``api``: the Python API (``had_lightning.load_pretrained``, ``reconstruct``, ``Stream``,
  ``protocol_metrics``), which ``commands`` (the CLI) calls;
* ``reconstruct``: the take-level flow (whole take in, chunks of windows, outputs written as
  they come); ``stream_file`` and ``online_eval``: a file replayed live, the online measurements;
* ``online``: the causal, frame-by-frame reconstructor (never imports ``reconstruct``);
* ``model`` (the trained module, the body from its 6D), ``outputs`` (checks, BVH/AMASS ``.npz``
  writing, all or nothing), ``tracking_io`` and ``device`` (tracking files, conventions,
  calibration), ``bvh_writer``, ``render``, ``onnx_export``, ``progress``.

Nothing here imports Lightning at import time except through ``model.load_trained``.
"""

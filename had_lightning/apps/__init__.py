"""What a user runs: reconstruct a take from tracking, stream it live, export to ONNX, render it.

``tracking_io`` reads and checks tracking files (CSV, JSON, ``.npz``) and turns them into
the model's world; ``reconstruct`` runs a trained module over a whole take; ``online``
is the causal, frame-by-frame reconstructor and its measurements; ``bvh_writer`` writes
the 22-joint skeleton for Blender; ``onnx_export`` the denoisers and the unrolled sampler;
``render`` the video and plots. ``commands`` adds them to ``python -m had_lightning``.
Nothing here imports Lightning at import time except through ``reconstruct.load_trained``.
"""

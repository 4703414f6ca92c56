"""had_lightning: HAD (Human Anatomy Diffusion) full-body motion from three 6-DoF trackers.

Plain networks live in ``models``, diffusion math in ``diffusion``, geometry in
``geometry``, data in ``data``, protocol metrics in ``metrics`` and ``evaluation``;
``inference`` turns a trained model into poses (predictor, backends, ONNX export),
``training`` wraps the networks in Lightning, ``apps`` is what a user runs. The floors
they import along are in ``tests/test_layers.py``. ``python -m had_lightning --help``
lists commands.

The Python API (``apps.api``; imported on first use, so ``import had_lightning`` stays light):

* ``load_pretrained(name_or_path)``: a model under ``pretrained/`` by name, a run folder or a ``.ckpt``;
* ``reconstruct(time, positions, quaternions, model=..., convention=...)``: a take of tracking
  arrays (numpy or torch) -> a ``Reconstruction`` (local rotations, root translation, joint
  positions, time), the same code the ``reconstruct`` command runs;
* ``Stream(model)``: ``push(positions, quaternions)`` one frame at a time (what ``stream`` uses);
* ``protocol_metrics(pred_positions, gt_positions, pred_rot6d, gt_rot6d)``: score your own predictions.
"""

from .version import __version__

_API = ("load_pretrained", "reconstruct", "Stream", "protocol_metrics", "Reconstruction", "tracking_from_arrays")
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        from .apps import api

        return getattr(api, name)
    raise AttributeError(f"module 'had_lightning' has no attribute {name!r}")

"""The Python API: ``had_lightning.load_pretrained``, ``reconstruct``, ``Stream``, ``protocol_metrics``.

:func:`reconstruct` is what the ``reconstruct`` command runs on a tracking file (the
command reads the file and calls it): the arrays are checked and repaired as a file's
numbers are (``tracking_io.prepare_tracking``), then ``reconstruct.reconstruct``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .device import Calibration, Convention, load_calibration
from .model import load_pretrained  # noqa: F401 (the API's)
from .online import NoiseMode, StreamingReconstructor
from .reconstruct import Reconstruction
from .reconstruct import reconstruct as reconstruct_take
from .tracking_io import RawTracking, load_calibration_frame, prepare_tracking

#: ``had_lightning.Stream``: push one frame, get its pose (``online.StreamingReconstructor``).
Stream = StreamingReconstructor


def _array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None


def tracking_from_arrays(time, positions, quaternions, convention: Convention | str = Convention.amass,
                         fill_gaps: bool = False, calibration: Calibration | str | Path | None = None,
                         tpose_frame: int | None = None, source: str = "arrays"):
    """(T,) s, (T, 3, 3) m, (T, 3, 4) x y z w -> a checked 60 fps ``tracking_io.Tracking`` (as a file's)."""
    time, positions, quaternions = (_array(v, n) for v, n in ((time, "time"), (positions, "positions"),
                                                              (quaternions, "quaternions")))
    frames = time.shape[0] if time.ndim == 1 else -1
    if frames < 0 or positions.shape != (frames, 3, 3) or quaternions.shape != (frames, 3, 4):
        raise ValueError(f"time {time.shape}, positions {positions.shape}, quaternions {quaternions.shape} "
                         "are not (T,), (T, 3, 3), (T, 3, 4)")
    if calibration is not None and not isinstance(calibration, Calibration):
        calibration = load_calibration(calibration)
    tracking = prepare_tracking(RawTracking(time, positions, quaternions, source), Convention(convention), fill_gaps,
                                calibration)
    return load_calibration_frame(tracking, tpose_frame)


def reconstruct(time, positions, quaternions, model, convention: Convention | str = Convention.amass,
                method: str | None = None, online: bool = False, fill_gaps: bool = False,
                calibration: Calibration | str | Path | None = None, tpose_frame: int | None = None,
                source: str = "arrays") -> Reconstruction:
    """A take of tracking arrays (numpy or torch) -> the body, as ``python -m had_lightning reconstruct``.

    Args:
        time: (T,) seconds, increasing (other rates than 60 fps are resampled).
        positions: (T, 3, 3) metres, trackers head, left hand, right hand.
        quaternions: (T, 3, 4) x, y, z, w; NaN (or a zero quaternion) marks a lost sample.
        model: a trained module (:func:`load_pretrained`) or what ``load_pretrained`` takes.
        convention: ``"amass"`` (Z-up, the model's world) or ``"unity"`` (Y-up, left-handed).
        method, online, fill_gaps, calibration, tpose_frame: as the command's flags.

    Returns:
        ``Reconstruction``: ``time`` (T - 1,), ``local_rotations`` (T - 1, 22, 3, 3) (joint 0
        global), ``root_translation`` (T - 1, 3), ``positions`` (T - 1, 22, 3), and
        ``notes`` (the warnings). Raises ``ValueError`` (one line) on bad input.
    """
    module = load_pretrained(model) if isinstance(model, (str, Path)) else model
    tracking = tracking_from_arrays(time, positions, quaternions, convention, fill_gaps, calibration, tpose_frame, source)
    return reconstruct_take(module, tracking, method, online=online)


def protocol_metrics(pred_positions, gt_positions, pred_rot6d, gt_rot6d, fps: float = 60.0) -> dict[str, float]:
    """``metrics.protocol_metrics`` on numpy or torch arrays: (T, 22, 3) metres each (the
    prediction head-aligned), (T, 22, 6) or (T, 132) 6D -> {metric: value} in the paper's units."""
    from ..metrics import protocol_metrics as metrics

    def tensor(value) -> torch.Tensor:
        return value.double() if isinstance(value, torch.Tensor) else torch.as_tensor(np.asarray(value, dtype=np.float64))

    return metrics(tensor(pred_positions), tensor(gt_positions), tensor(pred_rot6d), tensor(gt_rot6d), fps=fps)


__all__ = ["NoiseMode", "Reconstruction", "Stream", "load_pretrained", "protocol_metrics", "reconstruct",
           "tracking_from_arrays"]

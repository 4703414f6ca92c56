"""The Python API: ``had_lightning.load_pretrained``, ``reconstruct``, ``Stream``, ``protocol_metrics``.

:func:`reconstruct` is what the ``reconstruct`` command runs on a tracking file (the
command reads the file and calls it): the arrays are checked and repaired as a file's
numbers are (``tracking_io.prepare_tracking``), then ``reconstruct.reconstruct``. (A CSV given
to the command is read as a stream, ``tracking_stream``, which gives the same numbers.)
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import numpy as np
import torch

from ..inference import NoiseMode
from .device import Calibration, Convention, load_calibration
from .model import load_pretrained  # noqa: F401 (the API's)
from .online import StreamingReconstructor
from .plausibility import QuatOrder, check_body, check_unit_name, to_xyzw
from .reconstruct import Reconstruction
from .reconstruct import reconstruct as reconstruct_take
from .tracking_io import RawTracking, load_calibration_frame, prepare_tracking

class Output(str, Enum):
    """What :func:`reconstruct` returns: a ``Reconstruction``, or the smplx-style parameters (:func:`smplx_params`)."""

    reconstruction = "reconstruction"
    smplx = "smplx"


def smplx_params(recon: Reconstruction) -> dict[str, torch.Tensor]:
    """A reconstruction as the keyword arguments of an ``smplx.SMPL`` / ``SMPLH`` body model:
    ``global_orient`` (T, 3) and ``body_pose`` (T, 63) axis-angle (joints 1..21, SMPL order),
    ``transl`` (T, 3) metres, in the model's Z-up world. ``transl`` is the pelvis minus its rest
    position (``offsets[0]``), as smplx adds it; the model's own skeleton is not SMPL betas, so
    an SMPL body with zero betas puts the joints a few cm from ``recon.positions``."""
    from ..geometry import matrix_to_axis_angle

    axis_angle = matrix_to_axis_angle(recon.local_rotations)  # (T, 22, 3)
    return {"global_orient": axis_angle[:, 0], "body_pose": axis_angle[:, 1:].flatten(-2),
            "transl": recon.root_translation}


#: ``had_lightning.Stream``: push one frame, get its pose (``online.StreamingReconstructor``).
Stream = StreamingReconstructor


def _array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None


def tracking_from_arrays(time, positions, quaternions, convention: Convention | str = Convention.amass,
                         fill_gaps: bool = False, calibration: Calibration | str | Path | None = None,
                         tpose_frame: int | None = None, source: str = "arrays", unit: str | None = None,
                         quat_order: QuatOrder | str = QuatOrder.xyzw):
    """(T,) s, (T, 3, 3) ``unit`` (None: metres), (T, 3, 4) in ``quat_order`` -> a checked 60 fps
    ``tracking_io.Tracking`` (as a file's). A take no person could make (a wrong unit, quaternion
    order or convention) is one ``TrackingError`` line naming the option that fixes it (``plausibility``)."""
    time, positions, quaternions = (_array(v, n) for v, n in ((time, "time"), (positions, "positions"),
                                                              (quaternions, "quaternions")))
    frames = time.shape[0] if time.ndim == 1 else -1
    if frames < 0 or positions.shape != (frames, 3, 3) or quaternions.shape != (frames, 3, 4):
        raise ValueError(f"time {time.shape}, positions {positions.shape}, quaternions {quaternions.shape} "
                         "are not (T,), (T, 3, 3), (T, 3, 4)")
    if calibration is not None and not isinstance(calibration, Calibration):
        calibration = load_calibration(calibration)
    positions = positions * check_unit_name(unit)
    quaternions = to_xyzw(quaternions, QuatOrder(quat_order))
    tracking = prepare_tracking(RawTracking(time, positions, quaternions, source), Convention(convention), fill_gaps,
                                calibration)
    tracking = load_calibration_frame(tracking, tpose_frame)
    check_body(tracking, positions, quaternions, convention, quat_order, calibration, unit)
    return tracking


def reconstruct(time, positions, quaternions, model, convention: Convention | str = Convention.amass,
                method: str | None = None, online: bool = False, fill_gaps: bool = False,
                calibration: Calibration | str | Path | None = None, tpose_frame: int | None = None,
                source: str = "arrays", unit: str | None = None, quat_order: QuatOrder | str = QuatOrder.xyzw,
                overlap: int | None = None, output: Output | str = Output.reconstruction, arm_ik: bool = False,
                join: str | None = None):
    """A take of tracking arrays (numpy or torch) -> the body, as ``python -m had_lightning reconstruct``.

    Args:
        time: (T,) seconds, increasing (other rates than 60 fps are resampled); (B, T) or (T,)
            for a batch.
        positions: (T, 3, 3) metres, trackers head, left hand, right hand; or (B, T, 3, 3), a
            batch of B takes of T frames (each reconstructed as a take of its own).
        quaternions: (T, 3, 4) x, y, z, w (or (B, T, 3, 4)); NaN (or a zero quaternion) marks a lost sample.
        model: a trained module (:func:`load_pretrained`) or what ``load_pretrained`` takes.
        convention: ``"amass"`` (Z-up, the model's world) or ``"unity"`` (Y-up, left-handed).
        method, online, fill_gaps, calibration, tpose_frame, unit, quat_order: as the command's flags
            (``unit``: the positions' unit, None for metres; ``quat_order``: ``"xyzw"`` or ``"wxyz"``).
        overlap: frames neighbouring offline windows share and are joined over (None: a quarter of
            the window; 0: the protocol's back-to-back windows, with a seam every N frames).
        join: how they are joined (``blend.Join``): ``"blend"`` crossfades them, ``"inpaint"``
            samples each window conditioned on the previous one's last ``overlap`` frames
            (diffusion methods only); None: ``blend.DEFAULT_JOIN`` (blend for a regressor).
        output: ``"reconstruction"`` or ``"smplx"`` (:func:`smplx_params`).
        arm_ik: put each wrist on its hand tracker (the arm IK, ``geometry.arm_ik``): the
            network's arms miss the controllers by centimetres; the rest of the body is unchanged.

    Returns:
        ``Reconstruction``: ``time`` (T - 1,), ``local_rotations`` (T - 1, 22, 3, 3) (joint 0
        global), ``root_translation`` (T - 1, 3), ``positions`` (T - 1, 22, 3), and
        ``notes`` (the warnings); a list of B of them for a batch. With ``output="smplx"``,
        the dict of :func:`smplx_params`, (B, T - 1, ...) for a batch. Raises ``ValueError``
        (one line) on bad input.
    """
    output = Output(output)
    module = load_pretrained(model) if isinstance(model, (str, Path)) else model
    positions = _array(positions, "positions")
    if positions.ndim == 4:  # (B, T, 3, 3): a batch of takes
        time, quaternions = _array(time, "time"), _array(quaternions, "quaternions")
        takes = positions.shape[0]
        if quaternions.ndim != 4 or quaternions.shape[0] != takes or time.ndim not in (1, 2) or \
                (time.ndim == 2 and time.shape[0] != takes):
            raise ValueError(f"a batch of positions {positions.shape} needs quaternions (B, T, 3, 4) and time (T,) or "
                             f"(B, T), got {quaternions.shape} and {time.shape}")
        times = np.broadcast_to(time, positions.shape[:2]).copy()
        bodies = [reconstruct(times[b], positions[b], quaternions[b], module, convention, method, online, fill_gaps,
                              calibration, tpose_frame, f"{source}[{b}]", unit, quat_order, overlap,
                              arm_ik=arm_ik, join=join)
                  for b in range(takes)]
        if output is Output.reconstruction:
            return bodies
        if len({body.num_frames for body in bodies}) > 1:
            raise ValueError(f"the takes give {sorted({body.num_frames for body in bodies})} poses (other rates "
                             "resample differently): a (B, T) batch needs one length; ask for output='reconstruction'")
        each = [smplx_params(body) for body in bodies]
        return {key: torch.stack([e[key] for e in each]) for key in each[0]}
    tracking = tracking_from_arrays(time, positions, quaternions, convention, fill_gaps, calibration, tpose_frame, source,
                                    unit, quat_order)
    body = reconstruct_take(module, tracking, method, online=online, overlap=overlap, arm_ik=arm_ik, join=join)
    return body if output is Output.reconstruction else smplx_params(body)


def protocol_metrics(pred_positions, gt_positions, pred_rot6d, gt_rot6d, fps: float = 60.0) -> dict[str, float]:
    """``metrics.protocol_metrics`` on numpy or torch arrays: (T, 22, 3) metres each (the
    prediction head-aligned), (T, 22, 6) or (T, 132) 6D -> {metric: value} in the paper's units."""
    from ..metrics import protocol_metrics as metrics

    def tensor(value) -> torch.Tensor:
        return value.double() if isinstance(value, torch.Tensor) else torch.as_tensor(np.asarray(value, dtype=np.float64))

    return metrics(tensor(pred_positions), tensor(gt_positions), tensor(pred_rot6d), tensor(gt_rot6d), fps=fps)


__all__ = ["NoiseMode", "Output", "QuatOrder", "Reconstruction", "Stream", "load_pretrained", "protocol_metrics", "reconstruct",
           "smplx_params", "tracking_from_arrays"]

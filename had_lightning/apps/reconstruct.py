"""Offline reconstruction of a whole take: tracking in, a 22-joint body out (BVH, ``.npz``).

The steps are the protocol's (``evaluation.loop``): the 54-d input of every frame but
the first (it has no velocity), the protocol's windows of N = ``cfg.data.window`` frames
(``predict_sequences``), FK of the predicted local rotations through the model's
skeleton, and the body moved so that its head lands on the tracked head (the model does
not predict the root translation; ``head_aligned_positions``). The root translation
written out is what that move makes of the pelvis.

A take shorter than one window (N + 1 tracking frames at 60 fps) is refused: the
protocol would pad it at the front, but a pose made mostly of padding is not what a
user asked for. ``online=True`` runs the causal reconstructor of ``online`` instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..geometry import JOINT_NAMES, NUM_JOINTS, ROT6D_DIM, Joint, matrix_to_axis_angle, rot6d_to_matrix
from ..evaluation.loop import head_aligned_positions, predict_sequences
from .device import TrackingError
from .tracking_io import TARGET_FPS, Tracking, trackers_from_motion


@dataclass
class Truth:
    """The motion-capture take the trackers came from, on the model's skeleton (frames 1..)."""

    local_rotations: torch.Tensor  # (T, 22, 3, 3)
    positions: torch.Tensor  # (T, 22, 3) world, metres


@dataclass
class Reconstruction:
    """A reconstructed take at 60 fps, one pose per tracking frame after the first.

    time (T,) s; local_rotations (T, 22, 3, 3), joint 0 the global root orientation
    (Z-up world); root_translation (T, 3) metres, FK root = offsets[0] + it; positions
    (T, 22, 3) world joint positions, head on the tracked head; offsets (22, 3) the
    skeleton; tracker_positions (T, 3, 3), tracker_rotations (T, 3, 3, 3) what went in.
    """

    time: torch.Tensor
    local_rotations: torch.Tensor
    root_translation: torch.Tensor
    positions: torch.Tensor
    offsets: torch.Tensor
    tracker_positions: torch.Tensor
    tracker_rotations: torch.Tensor
    method: str
    fps: float = TARGET_FPS
    truth: Truth | None = None

    @property
    def num_frames(self) -> int:
        return int(self.time.shape[0])

    def errors_cm(self) -> torch.Tensor | None:
        """(T, 22) distance of every joint to the truth, cm, or None without a truth."""
        if self.truth is None:
            return None
        return (self.positions - self.truth.positions).norm(dim=-1) * 100.0


def load_trained(run: str | Path | None = None, ckpt: str | Path | None = None, steps: int | None = None):
    """The trained MotionModule of a run folder (best.ckpt, else last.ckpt) or a checkpoint, in eval mode.

    ``steps``: sample with R = steps instead of the run's ``sampler.steps`` (fewer is faster;
    AGRoL keeps its own 5). Everything here reads the sampler from ``module.cfg``.
    """
    from dataclasses import replace

    from ..training.run import find_checkpoint, load_module

    module = load_module(Path(ckpt) if ckpt else find_checkpoint(run))
    if steps is not None:
        if steps < 1:
            raise ValueError(f"--steps must be at least 1, got {steps}")
        module.cfg.sampler = replace(module.cfg.sampler, steps=steps)
    return module.eval()


def default_method(module) -> str:
    """HAD for the HAN pair, else the module's only network."""
    return module.method_names(ablations=False)[0]


def pose_from_rot6d(rot6d: torch.Tensor, offsets: torch.Tensor, head: torch.Tensor
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(T, 132) predicted 6D, (22, 3) skeleton, (T, 3) tracked head -> local rotations (T, 22, 3, 3),
    root translation (T, 3) and world positions (T, 22, 3) with the head on ``head``."""
    joint6d = rot6d.to(offsets).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (T, 22, 6)
    positions = head_aligned_positions(joint6d, offsets, head.to(offsets))
    return rot6d_to_matrix(joint6d), positions[:, Joint.pelvis] - offsets[Joint.pelvis], positions


@dataclass
class _Sparse:
    sparse: torch.Tensor  # what predict_sequences reads


def reconstruct(module, tracking: Tracking, method: str | None = None, online: bool = False,
                truth: Truth | None = None, batch_size: int = 64) -> Reconstruction:
    """Run ``method`` (default: :func:`default_method`) of a trained module over a take."""
    method = method or default_method(module)
    if method not in module.method_names():
        raise ValueError(f"method {method!r} is not in this run; it has {module.method_names()}")
    window = int(module.cfg.data.window)
    if tracking.num_frames < window + 1:
        raise TrackingError(tracking.source, f"{tracking.num_frames} frames at 60 fps ({tracking.num_frames / TARGET_FPS:.2f} s)"
                            f" is shorter than one window: this model needs at least {window + 1} ("
                            f"{(window + 1) / TARGET_FPS:.2f} s)")
    offsets = module.offsets.detach().double().cpu()
    with torch.no_grad():
        if online:
            from .online import NoiseMode, online_predictions, sampler_predictor, stream_sparse

            predictor = sampler_predictor(module, method, NoiseMode.fixed)
            rows = stream_sparse(tracking.positions, tracking.rotations)  # (T, 54): frame 0 with zero velocity
            rot6d = online_predictions(predictor, rows, window, batch_size)[1:]
        else:
            rot6d = predict_sequences(module.predictor(method), [_Sparse(tracking.sparse().float())], window=window,
                                      batch_size=batch_size)[0]
        local, root, positions = pose_from_rot6d(rot6d.double().cpu(), offsets, tracking.positions[1:, 0])
    return Reconstruction(time=tracking.time[1:], local_rotations=local, root_translation=root, positions=positions,
                          offsets=offsets, tracker_positions=tracking.positions[1:], tracker_rotations=tracking.rotations[1:],
                          method=method, fps=tracking.fps, truth=truth)


def tracking_from_mocap(path: str | Path, offsets: torch.Tensor, options=None) -> tuple[Tracking, Truth]:
    """A BVH / ASF-AMC / AMASS file -> its three trackers and the truth (frames 1..), both
    through ``offsets``, the model's skeleton, as the protocol measures them."""
    from ..data.cache import ReaderOptions, convert_file

    motion = convert_file(Path(path), options or ReaderOptions(), _smplh_rest(options))
    local = torch.from_numpy(motion.local_rotations).double()
    trans = torch.from_numpy(motion.root_translation).double()
    tracking, positions, _ = trackers_from_motion(local, trans, offsets.double(), fps=motion.fps, source=str(path))
    return tracking, Truth(local_rotations=local[1:], positions=positions[1:])


def _smplh_rest(options):
    if options is None or not options.smplh_model:
        return None
    from ..data.amass import read_smplh_rest_joints

    return read_smplh_rest_joints(options.smplh_model)


# --- Output files -----------------------------------------------------------------------


def save_npz(path: str | Path, recon: Reconstruction) -> Path:
    """AMASS-like ``.npz``: ``poses`` (T, 66) axis-angle local rotations of the 22 joints
    (root first, Z-up world; pad with zeros to SMPL-H's 156), ``trans`` (T, 3),
    ``mocap_framerate``; plus ``joints`` (T, 22, 3), ``offsets``, ``joint_names``, ``time``,
    the trackers and, with a truth, ``gt_poses`` and ``gt_joints``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {
        "poses": matrix_to_axis_angle(recon.local_rotations).flatten(1).numpy().astype(np.float32),
        "trans": recon.root_translation.numpy().astype(np.float32),
        "mocap_framerate": np.float32(recon.fps),
        "joints": recon.positions.numpy().astype(np.float32),
        "offsets": recon.offsets.numpy().astype(np.float32),
        "joint_names": np.array(JOINT_NAMES),
        "time": recon.time.numpy(),
        "tracker_positions": recon.tracker_positions.numpy().astype(np.float32),
        "tracker_rotations": recon.tracker_rotations.numpy().astype(np.float32),
        "method": np.array(recon.method),
    }
    if recon.truth is not None:
        arrays["gt_poses"] = matrix_to_axis_angle(recon.truth.local_rotations).flatten(1).numpy().astype(np.float32)
        arrays["gt_joints"] = recon.truth.positions.numpy().astype(np.float32)
    np.savez_compressed(path, **arrays)
    return path


def load_npz(path: str | Path) -> Reconstruction:
    """A reconstruction written by :func:`save_npz`."""
    from ..geometry import axis_angle_to_matrix

    with np.load(path, allow_pickle=False) as z:
        missing = [k for k in ("poses", "trans", "joints", "offsets", "time", "tracker_positions", "tracker_rotations")
                   if k not in z.files]
        if missing:
            raise TrackingError(str(path), f"not a reconstruction file (no {missing}); write one with "
                                "`reconstruct --output FILE.npz`")
        a = {k: torch.from_numpy(z[k].astype(np.float64)) for k in z.files if z[k].dtype.kind == "f"}
        method = str(z["method"]) if "method" in z.files else "model"
    truth = None
    if "gt_poses" in a:
        truth = Truth(local_rotations=axis_angle_to_matrix(a["gt_poses"].unflatten(-1, (NUM_JOINTS, 3))), positions=a["gt_joints"])
    return Reconstruction(time=a["time"], local_rotations=axis_angle_to_matrix(a["poses"].unflatten(-1, (NUM_JOINTS, 3))),
                          root_translation=a["trans"], positions=a["joints"], offsets=a["offsets"],
                          tracker_positions=a["tracker_positions"], tracker_rotations=a["tracker_rotations"],
                          method=method, fps=float(a.get("mocap_framerate", torch.tensor(TARGET_FPS))), truth=truth)


def write_outputs(recon: Reconstruction, outputs: list[str | Path]) -> list[Path]:
    """Write each output by its suffix: ``.bvh`` (:mod:`bvh_writer`) or ``.npz`` (:func:`save_npz`)."""
    from .bvh_writer import write_bvh

    written = []
    for out in outputs:
        out = Path(out)
        suffix = out.suffix.lower()
        if suffix == ".bvh":
            written.append(write_bvh(out, recon.local_rotations, recon.root_translation, recon.offsets, recon.fps))
        elif suffix == ".npz":
            written.append(save_npz(out, recon))
        else:
            raise TrackingError(str(out), f"unsupported output {suffix!r} (use .bvh or .npz)")
    return written

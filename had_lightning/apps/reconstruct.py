"""The take-level flow: a whole take of tracking in, a 22-joint body out (BVH, ``.npz``).

The steps are the protocol's (``evaluation.loop``): the 54-d input of every frame but
the first (it has no velocity), windows of N = ``cfg.data.window`` frames (each window's
noise seeded as ``inference.predictor`` does; offline, neighbours overlap by
``overlap`` rows and are joined there, so the take has no seam every N rows: crossfaded,
``blend``, or each window inpainted after the one before it, ``inpaint``; ``overlap=0``
gives the protocol's back-to-back ``make_windows``), FK of
the predicted local rotations through the model's skeleton, and the body moved so that
its head lands on the tracked head (the model does not predict the root translation;
``head_aligned_positions``). The root translation written out is what that move makes
of the pelvis. ``online=True`` gives every frame the pose of the causal reconstructor
(``online``: the window ending at it, one fixed noise) instead.

The work goes chunk by chunk (``batch_size`` windows, or frames online), each chunk's
input built from its own frames (``tracking.frames(lo, hi)``: an in-memory ``Tracking``,
or a ``tracking_stream.StreamedTracking`` that reads a CSV block by block, so the input
need not be held either), so memory does not grow with the take and outputs are
written as they come (:func:`reconstruct_to_files`); the numbers are those of the whole
take at once (the windows of ``blend`` do not depend on each other; ``inpaint``'s each
hold the one before it). A take shorter than one window
(N + 1 tracking frames) is padded at the front as the protocol pads it, with a warning;
two frames is the least (one pose).

This module imports ``online`` (the causal reconstructor); ``online`` never imports it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
import torch

from ..evaluation.loop import Window, make_windows
from ..geometry import NUM_JOINTS, axis_angle_to_matrix, forward_kinematics
from ..geometry.arm_ik import solve_arms
from ..inference import NoiseMode, check_method, is_diffusion, predictor
from .blend import Join, blended_pieces, check_overlap
from .device import TrackingError
from .inpaint import check_join, inpainted_pieces
from .model import load_trained, pose_from_rot6d  # noqa: F401 (re-exported)
from .online import causal_window_index
from .outputs import Chunk, TakeWriter, check_take_outputs, numeric, open_npz
from .progress import Progress
from .tracking_io import TARGET_FPS, Tracking, check_plausible, sparse_from_trackers, trackers_from_motion

#: The fewest tracking frames a take may have: one pose (the first frame has no velocity).
MIN_FRAMES = 2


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
    skeleton; tracker_positions (T, 3, 3), tracker_rotations (T, 3, 3, 3) what went in;
    notes: the warnings about the input (repairs, a take shorter than one window).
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
    notes: list[str] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return int(self.time.shape[0])

    def errors_cm(self) -> torch.Tensor | None:
        """(T, 22) distance of every joint to the truth, cm, or None without a truth."""
        if self.truth is None:
            return None
        return (self.positions - self.truth.positions).norm(dim=-1) * 100.0


def check_take(tracking: Tracking, window: int) -> list[str]:
    """Refuse a take of fewer than ``MIN_FRAMES`` frames; the warning for one shorter than a window."""
    frames = tracking.num_frames
    if frames < MIN_FRAMES:
        raise TrackingError(tracking.source, f"{frames} frame(s) at 60 fps: a reconstruction needs at least {MIN_FRAMES}")
    if frames < window + 1:
        return [f"{frames} frames ({frames / TARGET_FPS:.2f} s) is shorter than one window of this model "
                f"({window + 1} frames, {(window + 1) / TARGET_FPS:.2f} s): padded at the front by repeating the "
                "first frame, as the protocol does; the first poses lean on that padding"]
    return []


def _sparse_rows(tracking: Tracking, lo: int, hi: int) -> torch.Tensor:
    """Protocol input rows lo .. hi - 1 (row r: tracking frames r and r + 1) -> (hi - lo, 54)."""
    _, positions, rotations = tracking.frames(lo, hi + 1)
    return sparse_from_trackers(positions, rotations)


def _stream_rows(tracking: Tracking, lo: int, hi: int) -> torch.Tensor:
    """The stream's rows of frames lo .. hi - 1 (frame 0: zero velocity) -> (hi - lo, 54)."""
    if lo == 0:
        _, positions, rotations = tracking.frames(0, 1)
        first = sparse_from_trackers(positions[[0, 0]], rotations[[0, 0]])
        return torch.cat([first, _sparse_rows(tracking, 0, hi - 1)])
    return _sparse_rows(tracking, lo - 1, hi - 1)


def window_groups(num_rows: int, window: int, batch_size: int) -> Iterator[list[Window]]:
    """``make_windows(num_rows, window)`` in groups of ``batch_size``, made as they are needed (a
    10-hour take's plan is not held): the same windows, in order (tests/test_streamed_input.py)."""
    if num_rows < window:
        yield make_windows(num_rows, window)
        return
    group: list[Window] = []
    for first_new in range(0, num_rows, window):
        start = min(first_new, num_rows - window)  # as make_windows: the last one ends on the last row
        group.append(Window(start=start, keep_from=first_new - start))
        if len(group) == batch_size:
            yield group
            group = []
    if group:
        yield group


def _offline_pieces(predictor, tracking: Tracking, window: int, batch_size: int) -> Iterator[tuple[int, torch.Tensor]]:
    """(first input row, (F, 132) 6D of rows first .. first + F - 1) per batch of protocol windows."""
    for group in window_groups(tracking.num_frames - 1, window, batch_size):
        lo, hi = max(0, group[0].start), group[-1].start + window
        rows = _sparse_rows(tracking, lo, min(hi, tracking.num_frames - 1))
        batch = torch.stack([rows[w.frame_indices(window) - lo] for w in group]).float()  # (B, N, 54)
        output = predictor(batch)
        yield group[0].start + group[0].keep_from, torch.cat([out[w.keep_from :] for w, out in zip(group, output)])


def _online_pieces(predictor, tracking: Tracking, window: int, batch_size: int) -> Iterator[tuple[int, torch.Tensor]]:
    """The same for the causal reconstructor: each frame's pose from the window ending at it."""
    for a in range(1, tracking.num_frames, batch_size):
        b = min(a + batch_size, tracking.num_frames)
        lo = max(0, a - window + 1)
        rows = _stream_rows(tracking, lo, b)
        index = causal_window_index(torch.arange(a, b), window) - lo
        yield a - 1, predictor(rows[index].float())[:, -1]


def _pieces(predictor, tracking: Tracking, window: int, batch_size: int, online: bool, overlap: int,
            join: Join = Join.blend) -> Iterator[tuple[int, torch.Tensor]]:
    """The online, the protocol's (``overlap=0``, or a take of one window), the blended or the
    inpainted offline pieces."""
    rows = tracking.num_frames - 1
    if online:
        return _online_pieces(predictor, tracking, window, batch_size)
    if overlap == 0 or rows <= window:
        return _offline_pieces(predictor, tracking, window, batch_size)
    read = lambda lo, hi: _sparse_rows(tracking, lo, hi)  # noqa: E731
    if join is Join.inpaint:
        return inpainted_pieces(predictor, read, rows, window, overlap)
    return blended_pieces(predictor, read, rows, window, overlap, batch_size)


def reconstruct_chunks(module, tracking: Tracking, method: str | None = None, online: bool = False,
                       truth: Truth | None = None, batch_size: int = 64, progress: bool = False,
                       overlap: int | None = None, arm_ik: bool = False, join: Join | str | None = None
                       ) -> Iterator[Chunk]:
    """The take's poses in consecutive :class:`outputs.Chunk` s (module doc). ``progress``: frames done
    on stderr (``progress.Progress``). ``overlap``: rows neighbouring offline windows share (None: a
    quarter of the window); 0 gives the protocol's back-to-back windows, seams and all. ``join``: how
    they are joined there (``blend.Join``: ``blend`` crossfades, ``inpaint`` conditions each window
    on the previous one's last rows; None: ``blend.DEFAULT_JOIN``, blend for a regressor, which
    cannot inpaint). ``arm_ik``: each wrist put on its hand tracker (``geometry.arm_ik``)."""
    method = check_method(module, method)
    window = int(module.cfg.data.window)
    check_take(tracking, window)
    overlap = check_overlap(overlap, window)
    join = check_join(join, is_diffusion(module))
    offsets = module.offsets.detach().double().cpu()
    predict = predictor(module, method, noise=NoiseMode.fixed if online else NoiseMode.per_window)
    pieces = _pieces(predict, tracking, window, batch_size, online, overlap, join)
    total = tracking.num_frames - 1
    with Progress(total, "reconstruct", "frame", enabled=progress) as bar, torch.no_grad():
        for first, rot6d in pieces:
            if not bool(torch.isfinite(rot6d).all()):
                raise TrackingError(tracking.source, f"the model's output is not finite from input row {first} on "
                                    "(a broken checkpoint, or input far outside what it was trained on)")
            frames = slice(first + 1, first + 1 + rot6d.shape[0])  # tracking frames (row r is frame r + 1)
            time, tracker_positions, tracker_rotations = tracking.frames(frames.start, frames.stop)
            hands = (tracker_positions[:, 1:], tracker_rotations[:, 1:]) if arm_ik else None
            local, root, positions = pose_from_rot6d(rot6d.double().cpu(), offsets, tracker_positions[:, 0], hands)
            rows = slice(first, first + rot6d.shape[0])
            yield Chunk(time=time, local_rotations=local, root_translation=root, positions=positions,
                        tracker_positions=tracker_positions, tracker_rotations=tracker_rotations,
                        truth_rotations=None if truth is None else truth.local_rotations[rows],
                        truth_positions=None if truth is None else truth.positions[rows])
            bar.update(rot6d.shape[0])


def reconstruct(module, tracking: Tracking, method: str | None = None, online: bool = False,
                truth: Truth | None = None, batch_size: int = 64, overlap: int | None = None,
                arm_ik: bool = False, join: Join | str | None = None) -> Reconstruction:
    """Run ``method`` (default: ``inference.default_method``) of a trained module over a take, in memory
    (``overlap``, ``arm_ik``, ``join``: as :func:`reconstruct_chunks`)."""
    notes = list(tracking.notes) + check_take(tracking, int(module.cfg.data.window))
    chunks = list(reconstruct_chunks(module, tracking, method, online, truth, batch_size, overlap=overlap,
                                     arm_ik=arm_ik, join=join))

    def cat(name: str) -> torch.Tensor:
        return torch.cat([getattr(c, name) for c in chunks])

    return Reconstruction(time=cat("time"), local_rotations=cat("local_rotations"), root_translation=cat("root_translation"),
                          positions=cat("positions"), offsets=module.offsets.detach().double().cpu(),
                          tracker_positions=cat("tracker_positions"), tracker_rotations=cat("tracker_rotations"),
                          method=check_method(module, method), fps=tracking.fps, notes=notes,
                          truth=None if truth is None else Truth(cat("truth_rotations"), cat("truth_positions")))


@dataclass
class WrittenTake:
    """What :func:`reconstruct_to_files` did: frames, method, the files and, with a truth, the MPJPE (cm)."""

    frames: int
    fps: float
    method: str
    files: list[Path]
    mpjpe_cm: float | None = None


def with_arm_ik(recon: Reconstruction) -> Reconstruction:
    """``recon`` with each wrist put on its hand tracker (``geometry.arm_ik``; what ``arm_ik=True``
    gives, without predicting again): only the arm joints' rotations and positions change."""
    from dataclasses import replace

    hands = (recon.tracker_positions[:, 1:], recon.tracker_rotations[:, 1:])
    local = solve_arms(recon.local_rotations, recon.offsets, recon.root_translation, *hands)
    positions = forward_kinematics(local, recon.offsets, recon.root_translation).positions
    return replace(recon, local_rotations=local, positions=positions)


def reconstruct_to_files(module, tracking: Tracking, outputs: list[Path], method: str | None = None,
                         online: bool = False, truth: Truth | None = None, batch_size: int = 64,
                         progress: bool = False, overlap: int | None = None, arm_ik: bool = False,
                         join: Join | str | None = None) -> WrittenTake:
    """Reconstruct and write every output as the chunks come (all or none; see ``outputs.TakeWriter``).

    The outputs should have been checked (``outputs.check_take_outputs``) before the input was read."""
    method = check_method(module, method)
    frames = tracking.num_frames - 1
    total_cm, count = 0.0, 0
    with TakeWriter(outputs, frames, module.offsets.detach().double().cpu(), method, tracking.fps,
                    truth is not None) as writer:
        for chunk in reconstruct_chunks(module, tracking, method, online, truth, batch_size, progress, overlap,
                                        arm_ik, join):
            writer.write(chunk)
            if truth is not None:
                total_cm += float((chunk.positions - chunk.truth_positions).norm(dim=-1).sum()) * 100.0
                count += chunk.positions.shape[0] * NUM_JOINTS
    return WrittenTake(frames=frames, fps=tracking.fps, method=method, files=list(outputs),
                       mpjpe_cm=total_cm / count if count else None)


def tracking_from_mocap(path: str | Path, offsets: torch.Tensor, options=None, asf: str | Path | None = None
                        ) -> tuple[Tracking, Truth]:
    """A BVH / ASF-AMC / AMASS file -> its three trackers and the truth (frames 1..), both
    through ``offsets``, the model's skeleton, as the protocol measures them. ``asf``: the
    skeleton of an ``.amc`` file (default: the ``.asf`` beside it, named by its subject)."""
    from ..data.cache import ReaderOptions, convert_file

    path = Path(path)
    options = options or ReaderOptions()
    if path.suffix.lower() == ".amc":
        motion = _convert_amc(path, options, asf)
    else:
        if asf is not None:
            raise TrackingError(str(path), "--asf is for an .amc file")
        motion = convert_file(path, options, _smplh_rest(options))
    local = torch.from_numpy(motion.local_rotations).double()
    trans = torch.from_numpy(motion.root_translation).double()
    tracking, positions, _ = trackers_from_motion(local, trans, offsets.double(), fps=motion.fps, source=str(path))
    check_plausible(tracking.time.numpy(), tracking.positions.numpy(), np.zeros((tracking.num_frames, 3, 4)), str(path))
    if not bool(torch.isfinite(positions).all()):
        frame = int(torch.nonzero(~torch.isfinite(positions).all(-1).all(-1))[0])
        raise TrackingError(str(path), f"frame {frame}: the body comes out non-finite (a value too large in the file?)")
    return tracking, Truth(local_rotations=local[1:], positions=positions[1:])


def _convert_amc(path: Path, options, asf: str | Path | None):
    """``data.cache.convert_file`` for an AMC whose ASF may sit elsewhere (``--asf``)."""
    from ..data.cache import convert_file

    beside = path.with_name(path.stem.split("_")[0] + ".asf")
    if asf is None:
        if not beside.is_file():
            raise TrackingError(str(path), f"no ASF skeleton beside it (looked for {beside.name}); pass --asf FILE.asf")
        return convert_file(path, options)
    asf = Path(asf)
    if not asf.is_file():
        raise TrackingError(str(asf), "no such ASF file (--asf)")
    # Read in place with that skeleton: every message names the user's own files.
    from dataclasses import replace

    return convert_file(path, replace(options, asf=str(asf)))


def _smplh_rest(options):
    if options is None or not options.smplh_model:
        return None
    from ..data.amass import read_smplh_rest_joints

    return read_smplh_rest_joints(options.smplh_model)


# --- Reading a reconstruction back ------------------------------------------------------


def load_npz(path: str | Path) -> Reconstruction:
    """A reconstruction written by ``reconstruct`` (``outputs`` module doc; older (T, 66) ``poses`` too)."""
    with open_npz(path) as z:
        missing = [k for k in ("poses", "trans", "joints", "offsets", "time", "tracker_positions", "tracker_rotations")
                   if k not in z.files]
        if missing:
            raise TrackingError(str(path), f"not a reconstruction file (no {missing}); write one with "
                                "`reconstruct --output FILE.npz`")
        a = {k: torch.from_numpy(numeric(z, k, path)) for k in z.files
             if k not in ("joint_names", "method", "writer", "gender")}
        method = str(z["method"]) if "method" in z.files else "model"
    for key, value in a.items():
        if not bool(torch.isfinite(value).all()):
            raise TrackingError(str(path), f"array {key!r} holds a non-finite value")

    def rotations(poses: torch.Tensor) -> torch.Tensor:
        return axis_angle_to_matrix(poses[:, : NUM_JOINTS * 3].unflatten(-1, (NUM_JOINTS, 3)))

    truth = None
    if "gt_poses" in a:
        truth = Truth(local_rotations=rotations(a["gt_poses"]), positions=a["gt_joints"])
    return Reconstruction(time=a["time"], local_rotations=rotations(a["poses"]), root_translation=a["trans"],
                          positions=a["joints"], offsets=a["offsets"], tracker_positions=a["tracker_positions"],
                          tracker_rotations=a["tracker_rotations"], method=method,
                          fps=float(a.get("mocap_framerate", torch.tensor(TARGET_FPS))), truth=truth)


def write_outputs(recon: Reconstruction, outputs: list[str | Path], force: bool = False) -> list[Path]:
    """Write an in-memory reconstruction to ``.bvh`` / ``.npz`` outputs (checked first; all or none)."""
    paths = check_take_outputs(outputs, force=force)
    truth = recon.truth
    chunk = Chunk(time=recon.time, local_rotations=recon.local_rotations, root_translation=recon.root_translation,
                  positions=recon.positions, tracker_positions=recon.tracker_positions,
                  tracker_rotations=recon.tracker_rotations,
                  truth_rotations=None if truth is None else truth.local_rotations,
                  truth_positions=None if truth is None else truth.positions)
    with TakeWriter(paths, recon.num_frames, recon.offsets, recon.method, recon.fps, truth is not None) as writer:
        writer.write(chunk)
    return paths

"""Output files, checked before the work and written as the frames come: BVH and AMASS ``.npz``.

Before any work (:func:`check_output_file`, :func:`check_take_outputs`): an output is not
a folder, its folder can be written (probed with a temporary file), it is not one of the
inputs, and it does not replace a file this project did not write unless ``force``.

:class:`TakeWriter` writes a take's outputs chunk by chunk into temporary files beside
them and renames them all into place at the end, so a run that fails leaves none of them
(and an earlier file of the same name untouched). Memory stays bounded by one chunk.

The ``.npz`` follows the AMASS schema (SMPL-H): ``poses`` (T, 156) axis-angle, the 22 body
joints first (joint 0 the global root orientation in the Z-up world), the hands zero;
``trans`` (T, 3) the pelvis minus its rest position; ``betas`` (16,) zero (the model's
skeleton is in ``offsets``); ``gender`` ``"neutral"``; ``mocap_framerate``. Beside them:
``joints`` (T, 22, 3), ``offsets`` (22, 3), ``joint_names``, ``time``,
``tracker_positions``, ``tracker_rotations``, ``method``, ``writer`` and, with a truth,
``gt_poses`` (T, 66) and ``gt_joints``. :func:`load_npz` reads it back.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..version import __version__
from ..geometry import JOINT_NAMES, NUM_JOINTS, matrix_to_axis_angle
from .bvh_writer import BvhWriter, is_our_bvh
from .device import TrackingError

TAKE_SUFFIXES = (".bvh", ".npz")
SMPLH_POSE_DIM = 156  # 52 joints x 3: body (22) + hands (30)
NUM_BETAS = 16
WRITER = f"had_lightning {__version__}"


# --- Checks, before the work -------------------------------------------------------------


def check_output_file(path: str | Path, what: str = "output") -> Path:
    """A file we are about to write: not a folder, and its folder (or the nearest one that
    exists, where the rest will be made) takes a new file. Raises TrackingError (one line)."""
    path = Path(path)
    if path.is_dir():
        raise TrackingError(str(path), f"the {what} is a folder, not a file")
    check_output_folder(path.parent, what, path)
    return path


def check_output_folder(folder: str | Path, what: str = "output", shown: str | Path | None = None) -> Path:
    """A folder we are about to write into (made if missing): probed with a temporary file."""
    folder = Path(folder)
    shown = str(shown or folder)
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise TrackingError(shown, f"cannot write the {what}: {existing} is a file, not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=existing, prefix=".had_probe_"):
            pass
    except OSError as err:
        raise TrackingError(shown, f"cannot write the {what} into {existing} ({err.strerror or err})") from None
    return folder


def is_ours(path: Path) -> bool:
    """Whether ``path`` is a file this project writes (a reconstruction ``.npz`` or our BVH)."""
    if path.suffix.lower() == ".bvh":
        return is_our_bvh(path)
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return "writer" in z.files and str(z["writer"]).startswith("had_lightning") or \
                    {"joints", "offsets", "tracker_positions"} <= set(z.files)
        except Exception:  # noqa: BLE001 - anything unreadable is not ours
            return False
    return False


def check_take_outputs(outputs: list[str | Path], inputs: list[str | Path] = (), force: bool = False) -> list[Path]:
    """The outputs of ``reconstruct``, checked (module doc) before anything runs."""
    paths = [Path(p) for p in outputs]
    if len({p.resolve() for p in paths}) != len(paths):
        raise TrackingError(str(paths[0]), "the same output is given twice")
    sources = {Path(p).resolve() for p in inputs if p}
    for path in paths:
        if path.suffix.lower() not in TAKE_SUFFIXES:
            raise TrackingError(str(path), f"unsupported output {path.suffix!r} (use .bvh or .npz)")
        if path.resolve() in sources:
            raise TrackingError(str(path), "the output is an input: writing it would replace what is read")
        check_output_file(path)
        if path.is_file() and not force and not is_ours(path):
            raise TrackingError(str(path), "exists and was not written by had_lightning; pass --force to replace it")
    return paths


# --- Writing, as the frames come ------------------------------------------------------------


@dataclass
class Chunk:
    """Consecutive frames of a reconstruction (shapes as ``reconstruct.Reconstruction``)."""

    time: torch.Tensor  # (F,)
    local_rotations: torch.Tensor  # (F, 22, 3, 3)
    root_translation: torch.Tensor  # (F, 3)
    positions: torch.Tensor  # (F, 22, 3)
    tracker_positions: torch.Tensor  # (F, 3, 3)
    tracker_rotations: torch.Tensor  # (F, 3, 3, 3)
    truth_rotations: torch.Tensor | None = None  # (F, 22, 3, 3)
    truth_positions: torch.Tensor | None = None  # (F, 22, 3)


def _poses(rotations: torch.Tensor, width: int) -> np.ndarray:
    """(F, 22, 3, 3) -> (F, width) float64 axis-angle, zero past the 22 joints."""
    body = matrix_to_axis_angle(rotations).flatten(1).double().numpy()
    return np.pad(body, ((0, 0), (0, width - body.shape[1])))


class _NpyFile:
    """One ``.npy`` of a known shape written row block by row block (no array in memory)."""

    def __init__(self, path: Path, shape: tuple[int, ...], dtype):
        self.path, self.dtype = path, np.dtype(dtype)
        self.file = open(path, "wb")
        np.lib.format.write_array_header_2_0(self.file, {"descr": np.lib.format.dtype_to_descr(self.dtype),
                                                         "fortran_order": False, "shape": shape})

    def write(self, rows: np.ndarray) -> None:
        self.file.write(np.ascontiguousarray(rows, dtype=self.dtype).tobytes())


class _NpzWriter:
    """The reconstruction ``.npz`` (module doc), built from per-array ``.npy`` files at close."""

    def __init__(self, target: Path, workdir: Path, frames: int, offsets: torch.Tensor, method: str, fps: float,
                 truth: bool):
        self.target, self.workdir = target, workdir
        shapes = {"poses": ((SMPLH_POSE_DIM,), np.float64), "trans": ((3,), np.float64),
                  "joints": ((NUM_JOINTS, 3), np.float32), "time": ((), np.float64),
                  "tracker_positions": ((3, 3), np.float32), "tracker_rotations": ((3, 3, 3), np.float32)}
        if truth:
            shapes |= {"gt_poses": ((NUM_JOINTS * 3,), np.float32), "gt_joints": ((NUM_JOINTS, 3), np.float32)}
        self.arrays = {k: _NpyFile(workdir / f"{k}.npy", (frames, *tail), dtype) for k, (tail, dtype) in shapes.items()}
        self.fixed = {"betas": np.zeros(NUM_BETAS), "gender": np.array("neutral"), "mocap_framerate": np.float64(fps),
                      "offsets": offsets.numpy().astype(np.float32), "joint_names": np.array(JOINT_NAMES),
                      "method": np.array(method), "writer": np.array(WRITER)}

    def write(self, chunk: Chunk) -> None:
        a = self.arrays
        a["poses"].write(_poses(chunk.local_rotations, SMPLH_POSE_DIM))
        a["trans"].write(chunk.root_translation.numpy())
        a["joints"].write(chunk.positions.numpy())
        a["time"].write(chunk.time.numpy())
        a["tracker_positions"].write(chunk.tracker_positions.numpy())
        a["tracker_rotations"].write(chunk.tracker_rotations.numpy())
        if "gt_poses" in a:
            a["gt_poses"].write(_poses(chunk.truth_rotations, NUM_JOINTS * 3))
            a["gt_joints"].write(chunk.truth_positions.numpy())

    def close(self, temp: Path) -> None:
        for array in self.arrays.values():
            array.file.close()
        with zipfile.ZipFile(temp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1, allowZip64=True) as zf:
            for name, array in self.arrays.items():
                zf.write(array.path, arcname=f"{name}.npy")
                array.path.unlink()
            for name, value in self.fixed.items():
                with zf.open(f"{name}.npy", "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


class TakeWriter:
    """Write a take to every output (``.bvh``, ``.npz``) chunk by chunk; all or nothing.

    Use as a context manager: ``write(chunk)`` per chunk; leaving the block normally moves
    every file into place, an exception removes them all.
    """

    def __init__(self, outputs: list[Path], frames: int, offsets: torch.Tensor, method: str, fps: float, truth: bool):
        self.outputs, self.frames = [Path(p) for p in outputs], frames
        self.offsets, self.method, self.fps, self.truth = offsets, method, fps, truth

    def __enter__(self) -> TakeWriter:
        self.temps, self.bvh, self.npz, self.files = [], [], [], []
        for out in self.outputs:
            out.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".partial")
            os.close(fd)
            temp = Path(name)
            os.chmod(temp, 0o666 & ~_umask())  # as a file opened for writing would be, not mkstemp's 0600
            self.temps.append(temp)
            if out.suffix.lower() == ".bvh":
                f = open(temp, "w")
                self.files.append(f)
                self.bvh.append(BvhWriter(f, self.offsets, self.frames, self.fps))
            else:
                work = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".parts"))
                self.npz.append((_NpzWriter(out, work, self.frames, self.offsets, self.method, self.fps, self.truth),
                                 temp))
        return self

    def write(self, chunk: Chunk) -> None:
        for bvh in self.bvh:
            bvh.write(chunk.local_rotations, chunk.root_translation)
        for npz, _ in self.npz:
            npz.write(chunk)

    def __exit__(self, kind, error, trace) -> None:
        try:
            if kind is None:
                for bvh, f in zip(self.bvh, self.files):
                    bvh.close()
                    f.close()
                for npz, temp in self.npz:
                    npz.close(temp)
                moved = []
                try:
                    for temp, out in zip(self.temps, self.outputs):
                        os.replace(temp, out)
                        moved.append(out)
                except OSError:
                    for out in moved:
                        out.unlink(missing_ok=True)
                    raise
        finally:
            for f in self.files:
                f.close()
            for npz, _ in self.npz:
                for array in npz.arrays.values():
                    array.file.close()
                    array.path.unlink(missing_ok=True)
                npz.workdir.rmdir() if npz.workdir.exists() else None
            for temp in self.temps:
                temp.unlink(missing_ok=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# --- Reading back ------------------------------------------------------------------------------


def open_npz(path: str | Path):
    """``np.load`` of an ``.npz``, or one TrackingError line (not a zip, a plain ``.npy`` renamed, unreadable)."""
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise TrackingError(str(path), f"not a readable .npz ({str(err).splitlines()[0] if str(err) else type(err).__name__})") \
            from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise TrackingError(str(path), "is a single .npy array, not an .npz archive of named arrays")
    return z


def numeric(z, key: str, path: str | Path) -> np.ndarray:
    """Array ``key`` of an open ``.npz`` as float64, or one line if it holds no numbers."""
    try:
        value = z[key]
    except ValueError as err:  # an object array, refused without pickle
        raise TrackingError(str(path), f"array {key!r} cannot be read without pickle ({err})") from None
    if value.dtype.kind not in "biuf":
        raise TrackingError(str(path), f"array {key!r} holds {value.dtype} values, not numbers")
    return value.astype(np.float64, copy=False)

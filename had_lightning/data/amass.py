"""Read AMASS ``.npz`` takes (SMPL-H parameters) and the SMPL-H rest skeleton they need.

An AMASS file stores ``poses`` (T, 156) axis-angle (joint 0 = global root orientation,
then the 21 body joints, then 30 hand joints), ``trans`` (T, 3) and
``mocap_framerate``; its world is already Z-up and its body frame is SMPL's, so the
first 22 joints map one-to-one onto the protocol's tree. The joint *positions* are not
in the file: they come from the body model, ``J_regressor @ v_template`` (betas = 0).
"""

from __future__ import annotations

import io

import pickle
from pathlib import Path

import numpy as np
import torch

from ..geometry.kinematics import offsets_from_positions
from ..geometry.rotations import axis_angle_to_matrix
from ..geometry.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS
from .motion import MocapError, SourceMotion, SourceSkeleton

UP_AXIS = "z"  # AMASS stores SMPL bodies in a Z-up world
AXIS_ANGLE_DIM = 3
BODY_POSE_DIM = NUM_JOINTS * AXIS_ANGLE_DIM  # 66: root orientation + 21 body joints; hands follow
#: The rate's key: SMPL-H AMASS files say ``mocap_framerate``, the SMPL-X release ``mocap_frame_rate``.
FRAMERATE_KEYS = ("mocap_framerate", "mocap_frame_rate")
MODEL_KEYS = ("v_template", "J_regressor", "kintree_table")
#: The first bytes of every ``.npz`` (a zip archive's local file header).
ZIP_MAGIC = b"PK\x03\x04"


def read_smplh_rest_joints(model_path: str | Path) -> np.ndarray:
    """Rest joint positions (22, 3) of an SMPL-H model at betas = 0, in metres.

    Reads ``v_template`` (V, 3), ``J_regressor`` (J, V; dense, or a scipy sparse matrix
    pickled into the file) and ``kintree_table`` (2, J) from the model's ``.npz`` (or a
    plain ``.pkl``; the original chumpy pickles need chumpy and fail with a message) and
    checks that the first 22 parents are the protocol's ``PARENTS``.
    """
    path_str = str(model_path)
    model = _load_model(path_str)
    try:
        template = np.asarray(model["v_template"], dtype=np.float64)  # (V, 3)
        regressor = _dense(model["J_regressor"])  # (J, V)
        kintree = np.asarray(model["kintree_table"]).astype(np.int64)  # (2, J)
    except KeyError as error:
        raise MocapError(path_str, f"not an SMPL-H model: no {error.args[0]!r}") from error
    if template.ndim != 2 or template.shape[1] != 3 or regressor.shape[-1] != template.shape[0]:
        raise MocapError(path_str, f"J_regressor {regressor.shape} does not fit v_template {template.shape}")
    if regressor.shape[0] < NUM_JOINTS or kintree.shape[0] != 2 or kintree.shape[1] < NUM_JOINTS:
        raise MocapError(path_str, f"a model with {regressor.shape[0]} joints; SMPL-H has at least {NUM_JOINTS}")
    parents = kintree[0, :NUM_JOINTS].copy()
    parents[(parents < 0) | (parents >= kintree.shape[1])] = -1  # the root's parent is stored as uint32 -1
    if tuple(int(p) for p in parents) != PARENTS:
        raise MocapError(path_str, f"kintree parents {parents.tolist()} are not SMPL's first {NUM_JOINTS}")
    joints = regressor[:NUM_JOINTS] @ template  # (22, 3)
    if not np.isfinite(joints).all():
        raise MocapError(path_str, "non-finite rest joints")
    return joints


def read_amass(
    path: str | Path, rest_joints: np.ndarray, fps: float | None = None, content: bytes | None = None
) -> SourceMotion:
    """Read an AMASS take.

    Args:
        path: the take's ``.npz``.
        rest_joints: (22, 3) SMPL-H rest joints, from ``read_smplh_rest_joints``.
        fps: frame rate; None takes the file's ``mocap_framerate`` (or
            ``mocap_frame_rate``, the SMPL-X release's name for it).
        content: the file's bytes, when it does not come from ``path`` (a zip member).

    Returns:
        ``SourceMotion`` on the 22 SMPL joints (``JOINT_NAMES``, ``PARENTS``), Z-up,
        ``skeleton_kind="amass"``: offsets from the rest joints (root entry = rest
        pelvis), ``root_translation = trans + rest_joints[0]`` because SMPL adds
        ``trans`` to the rest pelvis.
    """
    path_str = str(path)
    rest_joints = np.asarray(rest_joints, dtype=np.float64)
    if rest_joints.shape != (NUM_JOINTS, 3):
        raise ValueError(f"rest_joints must be ({NUM_JOINTS}, 3), got {rest_joints.shape}")
    data = _load_npz(path_str, ("poses", "trans", *FRAMERATE_KEYS), content=content)
    rate_key = next((key for key in FRAMERATE_KEYS if key in data), None)
    if rate_key is None:
        raise MocapError(path_str, "no mocap_framerate: skipped as a shape file (AMASS shape.npz), not a take")
    try:
        poses = np.asarray(data["poses"], dtype=np.float64)  # (T, 156)
        trans = np.asarray(data["trans"], dtype=np.float64)  # (T, 3)
        file_fps = float(data[rate_key])
    except KeyError as error:
        raise MocapError(path_str, f"no {error.args[0]!r} array") from error
    if poses.ndim != 2 or poses.shape[1] < BODY_POSE_DIM or poses.shape[0] == 0:
        raise MocapError(path_str, f"poses has shape {poses.shape}, expected (T, >= {BODY_POSE_DIM})")
    if trans.shape != (poses.shape[0], 3):
        raise MocapError(path_str, f"trans has shape {trans.shape}, expected ({poses.shape[0]}, 3) like poses")
    if not (np.isfinite(poses[:, :BODY_POSE_DIM]).all() and np.isfinite(trans).all()):
        raise MocapError(path_str, "non-finite value in poses or trans")
    fps = file_fps if fps is None else fps
    if not fps > 0:
        raise MocapError(path_str, f"non-positive frame rate {fps:g}")

    body = poses[:, :BODY_POSE_DIM].reshape(-1, NUM_JOINTS, AXIS_ANGLE_DIM)  # (T, 22, 3)
    rotations = axis_angle_to_matrix(torch.from_numpy(body)).numpy()  # (T, 22, 3, 3)
    offsets = offsets_from_positions(torch.from_numpy(rest_joints), PARENTS).numpy()  # (22, 3), root = rest pelvis
    return SourceMotion(
        skeleton=SourceSkeleton(names=list(JOINT_NAMES), parents=list(PARENTS), offsets=offsets),
        local_rotations=rotations,
        root_translation=trans + rest_joints[0],
        fps=float(fps),
        up_axis=UP_AXIS,
        source_path=path_str,
        skeleton_kind="amass",
    )


def check_amass_file(path: str | Path, content: bytes | None = None) -> None:
    """A ``MocapError`` unless the file is an ``.npz`` archive holding an AMASS take's arrays.

    Only the archive's directory is read: this runs before the SMPL-H model is asked for,
    so a file that is no take (text renamed ``.npz``, an AMASS ``shape.npz``) says so.
    """
    path_str = str(path)
    try:
        if content is None:
            with open(path_str, "rb") as handle:
                head = handle.read(len(ZIP_MAGIC))
        else:
            head = content[: len(ZIP_MAGIC)]
    except OSError as error:
        raise MocapError(path_str, f"cannot read the file ({error.strerror or error})") from error
    if head != ZIP_MAGIC:
        kind = "a text file" if head and all(32 <= b < 127 or b in (9, 10, 13) for b in head) else "not a zip archive"
        raise MocapError(path_str, f"not an .npz archive ({kind}); an AMASS take is a .npz of poses, trans, mocap_framerate")
    try:
        with np.load(path_str if content is None else io.BytesIO(content), allow_pickle=False) as archive:
            names = set(archive.files) if isinstance(archive, np.lib.npyio.NpzFile) else None
    except (OSError, ValueError, EOFError, pickle.UnpicklingError) as error:
        raise MocapError(path_str, f"not an .npz archive ({str(error).splitlines()[0] if str(error) else type(error).__name__})"
                         ) from error
    if names is None:
        raise MocapError(path_str, "a single .npy array, not an .npz archive of an AMASS take")
    if not names & set(FRAMERATE_KEYS):
        raise MocapError(path_str, "no mocap_framerate: skipped as a shape file (AMASS shape.npz), not a take")
    missing = [key for key in ("poses", "trans") if key not in names]
    if missing:
        raise MocapError(path_str, f"not an AMASS take: no {missing} array(s)")


def _load_npz(
    path: str, keys: tuple[str, ...], allow_pickle: bool = False, content: bytes | None = None
) -> dict[str, np.ndarray]:
    """The arrays among ``keys`` that the ``.npz`` (file, or ``content`` bytes) has; others are never unpacked."""
    try:
        with np.load(path if content is None else io.BytesIO(content), allow_pickle=allow_pickle) as archive:
            return {key: archive[key] for key in keys if key in archive.files}
    except (OSError, ValueError, EOFError, pickle.UnpicklingError) as error:
        raise MocapError(path, f"cannot read as .npz ({error})") from error


def _load_model(path: str) -> dict:
    """An SMPL-H model file as a dict of arrays (or scipy sparse matrices)."""
    if path.endswith(".pkl"):
        try:
            with open(path, "rb") as handle:
                return dict(pickle.load(handle, encoding="latin1"))
        except ModuleNotFoundError as error:
            raise MocapError(path, f"the pickle needs {error.name!r}; use the model's .npz instead") from error
        except (OSError, pickle.UnpicklingError, EOFError, TypeError, ValueError) as error:
            raise MocapError(path, f"cannot read the model pickle ({error})") from error
    try:
        return _load_npz(path, MODEL_KEYS)
    except MocapError:
        # A sparse J_regressor saved with np.savez is a pickled object array; the model
        # files are the user's own download, so unpickling them is no new trust.
        return _load_npz(path, MODEL_KEYS, allow_pickle=True)


def _dense(matrix) -> np.ndarray:
    """A dense float64 array from an ndarray, a scipy sparse matrix, or one boxed in a 0-d object array."""
    if isinstance(matrix, np.ndarray) and matrix.dtype == object:
        matrix = matrix.item()
    if hasattr(matrix, "toarray"):  # scipy.sparse
        matrix = matrix.toarray()
    return np.asarray(matrix, dtype=np.float64)

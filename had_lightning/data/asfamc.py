"""Read Acclaim ASF skeletons and AMC motions (CMU's native format) into a ``SourceMotion``.

Acclaim forward kinematics, for bone b with parent bone p (``C_b`` from the bone's
``axis`` line, ``M_b(t)`` from its AMC values in ``dof`` order; both in the *global*
frame of the rest pose, as are the bone ``direction`` vectors)::

    G_b = G_p @ C_b @ M_b @ C_b^-1          world rotation of bone b
    end_b = start_b + G_b @ (direction_b * length_b),   start_b = end_p

and for the root ``G_root = C_root @ M_root @ C_root^-1`` (``C_root`` from ``orientation``
in the root's ``axis`` order), its position the AMC ``TX TY TZ``.

Euler angles here follow the Acclaim convention: the first listed axis is applied
*first*, so ``axis ... XYZ`` and ``dof rx ry rz`` are ``R = Rz @ Ry @ Rx`` (extrinsic X,
then Y, then Z). That is the reverse of BVH's reading of a channel list, and it is
what CMU's own BVH conversions encode: the MotionBuilder files write an AMC
``root ... rx ry rz`` as ``Zrotation Yrotation Xrotation`` = ``Rz @ Ry @ Rx``. The
cross-check of ``cmu/asfamc/01/01_01.amc`` against ``cmu/bvh/mb/01_01.bvh`` in the tests
agrees to 0.05 mm this way and is off by 11 cm on average (1.8 m at worst) the other.

The ``SourceMotion`` has BVH semantics: one joint per bone at the bone's *start*, whose
local rotation ``L_b = C_b @ M_b @ C_b^-1`` turns its children (then the joints' global
rotations are exactly the bones' ``G_b``); joint b's offset is the parent bone's rest
vector ``direction_p * length_p`` (zero under the root), in the ASF's global axes; leaf
bones get an End-Site joint ``<bone>_end``. With all dofs zero every rotation is the
identity and the rest pose is the ASF's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..geometry.rotations import euler_to_matrix
from .motion import MocapError, SourceMotion, SourceSkeleton

#: AMC files carry no frame rate. CMU captured nearly all subjects at 120 fps (all the
#: AMC subjects here: 01, 02, 11); a few, e.g. 60 and 61 (salsa), at 60: pass ``fps``.
CMU_AMC_FPS: float = 120.0
#: ASF ``:units length`` is the factor the inches were multiplied by (CMU: 0.45), so a
#: file unit is 1/length inches.
METRES_PER_INCH: float = 0.0254
ROOT_NAME = "root"
UP_AXIS = "y"  # CMU's capture volume is Y-up
_ROTATION_DOFS = ("rx", "ry", "rz")
_TRANSLATION_DOFS = ("tx", "ty", "tz")
_LENGTH_DOF = "l"  # a bone-length channel; SourceMotion has fixed bones, so it is read and ignored


@dataclass
class AsfBone:
    """One ``begin ... end`` block of ``:bonedata``."""

    name: str
    parent: str  # a bone name, or ``ROOT_NAME``
    vector: np.ndarray  # (3,) direction * length in ASF units, global rest axes
    axis_rotation: np.ndarray  # (3, 3) C_b from the ``axis`` line
    dof: tuple[str, ...] = ()  # AMC columns in file order: rx ry rz (any subset, order) and l


@dataclass
class AsfSkeleton:
    """An ASF file: bones in parents-first order, plus the root's frame and the units."""

    path: str
    bones: list[AsfBone]
    root_order: tuple[str, ...]  # AMC root columns, e.g. ("tx", "ty", "tz", "rx", "ry", "rz")
    root_position: np.ndarray  # (3,) ASF units
    root_axis_rotation: np.ndarray  # (3, 3) C_root from ``orientation`` in the ``axis`` order
    metres_per_unit: float
    angles_in_degrees: bool = True
    children: dict[str, list[str]] = field(default_factory=dict)

    def bone(self, name: str) -> AsfBone:
        return next(bone for bone in self.bones if bone.name == name)


def acclaim_euler(angles: np.ndarray, order: str, degrees: bool) -> np.ndarray:
    """(..., k) angles -> (..., 3, 3), first listed axis applied first: XYZ -> Rz @ Ry @ Rx."""
    tensor = torch.from_numpy(np.asarray(angles, dtype=np.float64)[..., ::-1].copy())  # reversed order
    return euler_to_matrix(tensor, order[::-1].upper(), degrees=degrees).numpy()


def read_asf(path: str | Path, text: str | None = None) -> AsfSkeleton:
    """Read an ASF skeleton (``text``: its content, when not read from ``path``); a fault raises ``MocapError``."""
    path_str = str(path)
    lines = _read_lines(path_str, text)
    sections = _split_sections(lines)
    degrees, metres_per_unit = _parse_units(sections.get("units", []), path_str)
    root = _parse_keyed(sections.get("root", []))
    bone_blocks = _parse_bone_blocks(sections.get("bonedata", []), path_str)
    children = _parse_hierarchy(sections.get("hierarchy", []), path_str)

    try:
        root_order = tuple(token.lower() for token in root.get("order", ["TX", "TY", "TZ", "RX", "RY", "RZ"]))
        root_axis = root.get("axis", ["XYZ"])[0]
        root_position = np.array([float(v) for v in root.get("position", ["0", "0", "0"])[:3]])
        orientation = np.array([float(v) for v in root.get("orientation", ["0", "0", "0"])[:3]])
    except ValueError as error:
        raise MocapError(path_str, f"bad :root line ({error})") from error
    unknown = set(root_order) - set(_ROTATION_DOFS) - set(_TRANSLATION_DOFS)
    if unknown:
        raise MocapError(path_str, f"unknown root order channel(s) {sorted(unknown)}")

    bones = []
    for parent, name in _walk(children, path_str):
        if name not in bone_blocks:
            raise MocapError(path_str, f"bone {name!r} is in the :hierarchy but not in :bonedata")
        bones.append(_make_bone(name, parent, bone_blocks[name], degrees, path_str))
    missing = set(bone_blocks) - {bone.name for bone in bones}
    if missing:
        raise MocapError(path_str, f"bone(s) {sorted(missing)} are not in the :hierarchy")
    return AsfSkeleton(
        path=path_str,
        bones=bones,
        root_order=root_order,
        root_position=root_position,
        root_axis_rotation=acclaim_euler(orientation, root_axis, degrees),
        metres_per_unit=metres_per_unit,
        angles_in_degrees=degrees,
        children=children,
    )


def read_amc(
    amc_path: str | Path, asf: str | Path | AsfSkeleton | None = None, fps: float | None = None, text: str | None = None
) -> SourceMotion:
    """Read an AMC motion on its ASF skeleton.

    Args:
        amc_path: the ``.amc`` file.
        asf: the skeleton, or its path; None looks beside the AMC for the subject's
            ASF (``01_01.amc`` -> ``01.asf``).
        fps: frame rate; None means ``CMU_AMC_FPS`` (AMC files have no rate).
        text: the AMC's content, when it does not come from ``amc_path`` (a zip member).

    Returns:
        ``SourceMotion`` (metres, the ASF's Y-up axes, ``skeleton_kind="asf"``): joint
        "root" plus one joint per bone at the bone's start, and ``<bone>_end`` joints at
        leaf bones' ends; ``local_rotations`` (T, J, 3, 3), ``root_translation`` (T, 3).
    """
    path_str = str(amc_path)
    skeleton = _resolve_skeleton(path_str, asf)
    if fps is None:
        fps = CMU_AMC_FPS
    elif not fps > 0:
        raise MocapError(path_str, f"non-positive fps {fps:g} given")
    columns = _parse_amc(path_str, skeleton, text)  # bone name -> (T, len(dof))
    degrees = skeleton.angles_in_degrees

    names, parents, offsets = _joint_tree(skeleton)
    num_frames = columns[ROOT_NAME].shape[0]
    rotations = np.broadcast_to(np.eye(3), (num_frames, len(names), 3, 3)).copy()  # (T, J, 3, 3)
    root_values = columns[ROOT_NAME]  # (T, len(root_order))
    rotations[:, 0] = _conjugated(skeleton.root_axis_rotation, root_values, skeleton.root_order, degrees)
    for bone in skeleton.bones:
        if bone.name in columns:
            local = _conjugated(bone.axis_rotation, columns[bone.name], bone.dof, degrees)  # (T, 3, 3)
            rotations[:, names.index(bone.name)] = local

    translation = np.broadcast_to(skeleton.root_position, (num_frames, 3)).copy()  # (T, 3) ASF units
    for k, channel in enumerate(skeleton.root_order):
        if channel in _TRANSLATION_DOFS:
            translation[:, _TRANSLATION_DOFS.index(channel)] = root_values[:, k]
    scale = skeleton.metres_per_unit
    return SourceMotion(
        skeleton=SourceSkeleton(names=names, parents=parents, offsets=offsets * scale),
        local_rotations=rotations,
        root_translation=translation * scale,
        fps=float(fps),
        up_axis=UP_AXIS,
        source_path=path_str,
        skeleton_kind="asf",
    )


def _conjugated(axis_rotation: np.ndarray, values: np.ndarray, dof: tuple[str, ...], degrees: bool) -> np.ndarray:
    """C @ M(t) @ C^-1: (T, 3, 3) for a bone's AMC values (T, len(dof)) in dof order."""
    keep = [k for k, channel in enumerate(dof) if channel in _ROTATION_DOFS]
    order = "".join(dof[k][1] for k in keep)
    if not order:
        return np.broadcast_to(np.eye(3), (values.shape[0], 3, 3))
    motion = acclaim_euler(values[:, keep], order, degrees)  # (T, 3, 3) M_b
    return axis_rotation @ motion @ axis_rotation.T


def _joint_tree(skeleton: AsfSkeleton) -> tuple[list[str], list[int], np.ndarray]:
    """BVH-style joints in depth-first order: names, parents, offsets (J, 3) in ASF units."""
    names, parents, offsets = [ROOT_NAME], [-1], [skeleton.root_position]
    vectors = {bone.name: bone.vector for bone in skeleton.bones}

    def visit(bone_name: str, parent_index: int, parent_bone: str) -> None:
        names.append(bone_name)
        parents.append(parent_index)
        offsets.append(np.zeros(3) if parent_bone == ROOT_NAME else vectors[parent_bone])
        index = len(names) - 1
        kids = skeleton.children.get(bone_name, [])
        for child in kids:
            visit(child, index, bone_name)
        if not kids:  # the leaf's far end, as a BVH End Site
            names.append(f"{bone_name}_end")
            parents.append(index)
            offsets.append(vectors[bone_name])

    for child in skeleton.children.get(ROOT_NAME, []):
        visit(child, 0, ROOT_NAME)
    return names, parents, np.stack(offsets)


def _resolve_skeleton(amc_path: str, asf: str | Path | AsfSkeleton | None) -> AsfSkeleton:
    if isinstance(asf, AsfSkeleton):
        return asf
    if asf is None:
        amc = Path(amc_path)
        candidate = amc.with_name(amc.stem.split("_")[0] + ".asf")
        if not candidate.is_file():
            raise MocapError(amc_path, f"no ASF skeleton found (looked for {candidate.name} beside it); put the subject's ASF file there")
        asf = candidate
    return read_asf(asf)


def _read_lines(path: str, text: str | None = None) -> list[str]:
    """Non-empty lines with ``#`` comments removed, stripped (of ``text``, or of the file)."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace") if text is None else text
    except OSError as error:
        raise MocapError(path, f"cannot read the file ({error.strerror})") from error
    lines = [line.split("#", 1)[0].strip() for line in text.splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        raise MocapError(path, "empty file")
    return lines


def _split_sections(lines: list[str]) -> dict[str, list[str]]:
    """``:keyword`` sections -> their lines (a keyword's own line keeps its tail)."""
    sections: dict[str, list[str]] = {}
    current: list[str] = []
    for line in lines:
        if line.startswith(":"):
            keyword, _, rest = line[1:].partition(" ")
            current = sections.setdefault(keyword.lower(), [])
            if rest.strip():
                current.append(rest.strip())
        else:
            current.append(line)
    return sections


def _parse_keyed(lines: list[str]) -> dict[str, list[str]]:
    """``key v1 v2 ...`` lines -> {key: [v1, v2, ...]} (last one wins)."""
    return {tokens[0].lower(): tokens[1:] for tokens in (line.split() for line in lines)}


def _parse_units(lines: list[str], path: str) -> tuple[bool, float]:
    """(angles in degrees?, metres per ASF length unit)."""
    units = _parse_keyed(lines)
    angle = units.get("angle", ["deg"])[0].lower()
    if angle not in ("deg", "rad"):
        raise MocapError(path, f"unknown :units angle {angle!r}")
    try:
        length = float(units.get("length", ["1.0"])[0])
    except ValueError as error:
        raise MocapError(path, f"bad :units length {units['length']}") from error
    if not length > 0:
        raise MocapError(path, f"non-positive :units length {length:g}")
    return angle == "deg", METRES_PER_INCH / length


def _parse_bone_blocks(lines: list[str], path: str) -> dict[str, dict[str, list[str]]]:
    """``begin ... end`` blocks -> {bone name: {key: values}}; ``limits`` lines are skipped."""
    blocks: dict[str, dict[str, list[str]]] = {}
    block: dict[str, list[str]] | None = None
    for line in lines:
        tokens = line.split()
        key = tokens[0].lower()
        if key == "begin":
            block = {}
        elif key == "end":
            if block is None or "name" not in block:
                raise MocapError(path, "a :bonedata block without begin or name")
            blocks[block["name"][0]] = block
            block = None
        elif block is None:
            raise MocapError(path, f"{line!r} outside a :bonedata begin/end block")
        elif not key.startswith("("):  # continuation rows of ``limits``
            block[key] = tokens[1:]
    if block is not None:
        raise MocapError(path, "truncated: a :bonedata block has no end")
    return blocks


def _parse_hierarchy(lines: list[str], path: str) -> dict[str, list[str]]:
    """``parent child child ...`` lines between begin and end -> {parent: children}."""
    children: dict[str, list[str]] = {}
    for line in lines:
        tokens = line.split()
        if tokens[0].lower() in ("begin", "end"):
            continue
        children.setdefault(tokens[0], []).extend(tokens[1:])
    if ROOT_NAME not in children:
        raise MocapError(path, "no :hierarchy line for the root")
    return children


def _walk(children: dict[str, list[str]], path: str) -> list[tuple[str, str]]:
    """(parent, bone) pairs, parents first, from the root."""
    pairs, stack, seen = [], [ROOT_NAME], {ROOT_NAME}
    while stack:
        parent = stack.pop(0)
        for child in children.get(parent, []):
            if child in seen:
                raise MocapError(path, f"bone {child!r} appears twice in the :hierarchy")
            seen.add(child)
            pairs.append((parent, child))
            stack.append(child)
    return pairs


def _make_bone(name: str, parent: str, block: dict[str, list[str]], degrees: bool, path: str) -> AsfBone:
    try:
        direction = np.array([float(v) for v in block["direction"][:3]])
        length = float(block["length"][0])
        axis_values = block.get("axis", ["0", "0", "0", "XYZ"])
        axis_angles = np.array([float(v) for v in axis_values[:3]])
    except (KeyError, IndexError, ValueError) as error:
        raise MocapError(path, f"bone {name}: missing or bad direction/length/axis ({error})") from error
    norm = np.linalg.norm(direction)
    if norm > 0:
        direction = direction / norm  # the format says unit; a few writers round it
    dof = tuple(token.lower() for token in block.get("dof", []))
    for channel in dof:
        if channel in _TRANSLATION_DOFS:
            raise MocapError(path, f"bone {name} has translation dof {channel}; only the root may translate")
        if channel not in _ROTATION_DOFS and channel != _LENGTH_DOF:
            raise MocapError(path, f"bone {name} has unknown dof {channel!r}")
    axis_order = axis_values[3] if len(axis_values) > 3 else "XYZ"
    return AsfBone(
        name=name,
        parent=parent,
        vector=direction * length,
        axis_rotation=acclaim_euler(axis_angles, axis_order, degrees),
        dof=dof,
    )


def _parse_amc(path: str, skeleton: AsfSkeleton, text: str | None = None) -> dict[str, np.ndarray]:
    """AMC text -> {bone: values (T, len(dof))} for the root and every bone it lists."""
    widths = {bone.name: len(bone.dof) for bone in skeleton.bones}
    widths[ROOT_NAME] = len(skeleton.root_order)
    rows: dict[str, list[list[str]]] = {name: [] for name in widths}
    frames_of: dict[str, list[int]] = {name: [] for name in widths}
    frame_numbers: list[int] = []
    for line in _read_lines(path, text):
        if line.startswith(":"):  # :FULLY-SPECIFIED, :DEGREES (the ASF's units rule)
            continue
        tokens = line.split()
        if len(tokens) == 1 and tokens[0].isdigit():
            frame_numbers.append(int(tokens[0]))
            continue
        name = tokens[0]
        if not frame_numbers:
            raise MocapError(path, f"bone line {name!r} before the first frame number")
        if name not in widths:
            asf_name = Path(skeleton.path).name
            raise MocapError(path, f"frame {frame_numbers[-1]}: bone {name!r} is not in the ASF skeleton {asf_name}")
        if len(tokens) - 1 != widths[name]:
            raise MocapError(
                path, f"frame {frame_numbers[-1]}: bone {name} has {len(tokens) - 1} values, expected {widths[name]}"
            )
        rows[name].append(tokens[1:])
        frames_of[name].append(len(frame_numbers) - 1)
    if not frame_numbers:
        raise MocapError(path, "no frames of motion")
    steps = np.diff(frame_numbers)
    if (steps != 1).any():
        k = int(np.flatnonzero(steps != 1)[0])
        raise MocapError(path, f"frame numbers jump from {frame_numbers[k]} to {frame_numbers[k + 1]}")
    num_frames = len(frame_numbers)
    columns = {}
    for name, bone_rows in rows.items():
        if not bone_rows and widths[name] == 0:
            continue  # a bone without dofs, never listed
        if frames_of[name] != list(range(num_frames)):
            seen = set(frames_of[name])
            frame = next((f for f in range(num_frames) if f not in seen), None)
            where = f"frame {frame_numbers[frame]} lacks it" if frame is not None else "it appears twice in a frame"
            raise MocapError(path, f"{'truncated: ' if frame == num_frames - 1 else ''}bone {name}: {where}")
        try:
            values = np.array(bone_rows, dtype=np.float64).reshape(num_frames, widths[name])
        except ValueError as error:
            raise MocapError(path, f"bone {name}: non-numeric value ({error})") from error
        if not np.isfinite(values).all():
            frame = int(np.argwhere(~np.isfinite(values))[0, 0])
            raise MocapError(path, f"non-finite value for bone {name} in frame {frame_numbers[frame]}")
        columns[name] = values
    return columns

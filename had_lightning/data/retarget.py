"""Retarget any source skeleton to the protocol's 22-joint tree.

A mapping (``mapping.py``) names, for each of the 22 target joints, the source joint it
sits on or a point on a source bone. The retargeted take then has

* rest offsets: the target joints' positions in the source's rest pose, turned into one
  standard T-pose (``T_POSE_DIRECTIONS``), so identity rotations are the same T-pose for
  every source, as in SMPL;
* global rotations: the mapped source joint's global rotation, *corrected to aim at
  the target's children*. A source often has joints the target lacks (CMU's
  ``Neck1``, ``LHipJoint``, a Daz ``lButtock``), so the source rotation alone would
  point the target bone slightly off. With one child (or all children on one point)
  we apply the smallest rotation (a swing) that points the bone at the child's true
  position, keeping the source's twist; with two or more non-collinear children
  (pelvis) we fit the rotation to all child bones (Kabsch). Leaves keep the source
  rotation (head and wrist orientations, which are the trackers, are exact).

With the per-sequence skeleton the retargeted joints therefore land on the source
joints up to bone-length changes inside merged spans (measured in the tests).

A source whose zero pose is not its T-pose (bandai2: every bone along its joint's own
axis) declares its joints' T-pose frames in the mapping (``rest_frames:``, see
``apply_rest_frames``); the source is re-expressed in world-aligned T-pose frames first,
so the rotations that come out do not depend on the rest frames it chose (the leaves'
twist included, which no rest geometry shows; ``tests/test_rest_invariance.py``).

Frames: the source world is turned to Z-up by pre-multiplying the root orientation
and translation (``Y_UP_TO_Z_UP``), which leaves the body frame SMPL's (Y up, facing
+Z), exactly like AMASS.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from ..geometry import JOINT_NAMES, NUM_JOINTS, PARENTS, Joint, forward_kinematics, global_to_local
from .infer_mapping import detect_mapping
from .mapping import SkeletonMapping
from .motion import MocapError, Motion22, SourceMotion

#: x' = x, y' = -z, z' = y: a Y-up world (BVH, ASF) seen in the Z-up world of AMASS.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: Children closer than this to their parent (metres) do not define a bone direction.
_MIN_BONE = 1e-4


def retarget(motion: SourceMotion, mapping: SkeletonMapping | None = None) -> Motion22:
    """SourceMotion (any skeleton, Y- or Z-up) -> Motion22 on the 22-joint tree, Z-up world."""
    mapping = mapping or detect_mapping(motion)
    motion = apply_rest_frames(motion, mapping)
    skel = motion.skeleton
    missing = sorted(mapping.source_joints - set(skel.names))
    if missing:
        raise MocapError(motion.source_path, f"skeleton lacks joints {missing} named by mapping {mapping.name!r}")

    local = torch.from_numpy(np.ascontiguousarray(motion.local_rotations, dtype=np.float64))
    offsets = torch.from_numpy(np.asarray(skel.offsets, dtype=np.float64))
    frame_offsets = torch.from_numpy(np.asarray(motion.frame_offsets(), dtype=np.float64))  # (J, 3) or (T, J, 3)
    trans = torch.from_numpy(np.asarray(motion.root_translation, dtype=np.float64))
    # Source FK with the root at its rest position, then the root translation added. A joint
    # translated by its own channels moves with them (and carries its children along), so
    # the pelvis's world position (the root translation written out) is where it really is.
    posed = forward_kinematics(local, frame_offsets, None, skel.parents)
    rest = forward_kinematics(torch.eye(3, dtype=torch.float64).expand(1, len(skel.names), 3, 3), offsets, None, skel.parents)
    root_shift = trans - offsets[0]  # root_translation is the root's world position
    src_rot, src_pos = posed.rotations, posed.positions + root_shift[:, None, :]
    src_rest = rest.positions[0]

    index = {n: i for i, n in enumerate(skel.names)}
    target_rest = torch.zeros(NUM_JOINTS, 3, dtype=torch.float64)
    target_pos = torch.zeros(local.shape[0], NUM_JOINTS, 3, dtype=torch.float64)
    target_rot = torch.zeros(local.shape[0], NUM_JOINTS, 3, 3, dtype=torch.float64)
    for j, name in enumerate(JOINT_NAMES):
        point = mapping.points[name]
        a = index[point.attach]
        rest_a = src_rest[a]
        rest_p = rest_a if point.towards is None else rest_a + point.at * (src_rest[index[point.towards]] - rest_a)
        target_rest[j] = rest_p
        target_rot[:, j] = src_rot[:, a]
        # A point rigidly attached to joint a moves with a's global rotation.
        target_pos[:, j] = src_pos[:, a] + (src_rot[:, a] @ (rest_p - rest_a))

    global_rot = _aim_at_children(target_rot, target_pos, target_rest)
    # One standard T-pose for every source (see T_POSE_DIRECTIONS): G' = G A, offsets A^T v.
    align = _rest_alignment(target_rest)  # (22, 3, 3)
    global_rot = global_rot @ align
    target_offsets = torch.zeros_like(target_rest)
    for j, parent in enumerate(PARENTS):
        if parent >= 0:
            target_offsets[j] = align[parent].T @ (target_rest[j] - target_rest[parent])
    local22 = global_to_local(global_rot)
    root_world = target_pos[:, Joint.pelvis]  # the pelvis rests at the origin; translation carries it

    up_axis = (mapping.up_axis or motion.up_axis).lower()
    if up_axis == "y":
        turn = torch.from_numpy(Y_UP_TO_Z_UP)
        local22[:, Joint.pelvis] = turn @ local22[:, Joint.pelvis]
        root_world = root_world @ turn.T
    elif up_axis != "z":
        raise MocapError(motion.source_path, f"unsupported up axis {up_axis!r} (expected y or z)")

    return Motion22(
        local_rotations=local22.numpy(),
        root_translation=root_world.numpy(),
        offsets=target_offsets.numpy(),
        fps=motion.fps,
        source_path=motion.source_path,
        meta={"mapping": mapping.name},
    )


def apply_rest_frames(motion: SourceMotion, mapping: SkeletonMapping) -> SourceMotion:
    """Re-express a source whose zero pose is not its T-pose in frames that are.

    A rig may choose any rest frame per joint (bandai2's lie along each bone); the same
    motion then has other channel values and offsets. With Q_j the joint's declared
    T-pose frame (``mapping.rest_frames``; a joint not listed keeps its parent's, the
    root the world's), the world-aligned rig has

        L_j = Q_parent L'_j Q_j^T,   offset_j = Q_parent offset'_j,

    so its zero pose is the T-pose and every later step sees what a CMU file gives:
    the rotations that come out do not depend on the rest frames the source chose,
    twist of the leaves (head, wrists, feet) included, which no rest geometry shows.
    """
    if not mapping.rest_frames:
        return motion
    skel = motion.skeleton
    unknown = sorted(set(mapping.rest_frames) - set(skel.names))
    if unknown:
        raise MocapError(motion.source_path, f"mapping {mapping.name!r} gives rest_frames for joints the file lacks: {unknown}")
    frames = np.zeros((len(skel.names), 3, 3))
    for j, (name, parent) in enumerate(zip(skel.names, skel.parents)):
        inherited = np.eye(3) if parent < 0 else frames[parent]
        frames[j] = mapping.rest_frames.get(name, inherited)
    parent_frames = np.stack([np.eye(3) if p < 0 else frames[p] for p in skel.parents])  # (J, 3, 3)
    local = parent_frames @ motion.local_rotations @ np.swapaxes(frames, -1, -2)  # (T, J, 3, 3)
    offsets = np.einsum("jab,jb->ja", parent_frames, skel.offsets)
    root = skel.parents.index(-1)
    offsets[root] = skel.offsets[root]  # the root's rest position is in world axes already
    moving = None
    if motion.joint_offsets is not None:  # per-frame offsets turn as the rest ones do
        moving = np.einsum("jab,tjb->tja", parent_frames, motion.joint_offsets)
        moving[:, root] = motion.joint_offsets[:, root]
    return replace(motion, skeleton=replace(skel, offsets=offsets), local_rotations=local, joint_offsets=moving)


#: The standard T-pose every source's rest is turned into, as the direction of each bone
#: (parent -> the named joint) in SMPL's body frame (Y up, facing +Z, left is +X). Sources
#: do not agree on their rest: the 3dsMax BVHs rest with the arms hanging down, the ASF
#: legs splay by 20 deg. Without this, identity rotations would mean different poses per
#: source and the canonical (mean) skeleton would mix them.
T_POSE_DIRECTIONS: dict[int, tuple[float, float, float]] = {
    Joint.spine2: (0.0, 1.0, 0.0), Joint.spine3: (0.0, 1.0, 0.0), Joint.neck: (0.0, 1.0, 0.0),
    Joint.head: (0.0, 1.0, 0.0),
    Joint.l_knee: (0.0, -1.0, 0.0), Joint.r_knee: (0.0, -1.0, 0.0),
    Joint.l_ankle: (0.0, -1.0, 0.0), Joint.r_ankle: (0.0, -1.0, 0.0),
    Joint.l_foot: (0.0, -0.25, 1.0), Joint.r_foot: (0.0, -0.25, 1.0),  # toes forward, a little down
    Joint.l_shoulder: (1.0, 0.0, 0.0), Joint.r_shoulder: (-1.0, 0.0, 0.0),  # collar -> shoulder
    Joint.l_elbow: (1.0, 0.0, 0.0), Joint.r_elbow: (-1.0, 0.0, 0.0),
    Joint.l_wrist: (1.0, 0.0, 0.0), Joint.r_wrist: (-1.0, 0.0, 0.0),
}


def _rest_alignment(rest: torch.Tensor) -> torch.Tensor:
    """(22, 3) target rest positions -> (22, 3, 3) rotations A_j with A_j d_c = the rest bone
    direction of j's child c, d_c from T_POSE_DIRECTIONS (smallest such rotation).

    The pelvis keeps its rest (every source rests upright facing +Z); a joint whose
    child bone has no standard direction or no length, and every leaf, takes its
    parent's A, so the bones it carries rigidly stay as they were.
    """
    align = torch.eye(3, dtype=rest.dtype).repeat(NUM_JOINTS, 1, 1)
    for j in range(1, NUM_JOINTS):
        align[j] = align[PARENTS[j]]
        aims = [c for c in _children(j) if c in T_POSE_DIRECTIONS]
        if len(aims) != 1:
            continue
        bone = rest[aims[0]] - rest[j]
        if torch.linalg.norm(bone) <= _MIN_BONE:
            continue
        standard = torch.tensor(T_POSE_DIRECTIONS[aims[0]], dtype=rest.dtype)
        align[j] = _swing(standard[None], bone[None])[0]
    return align


def _children(joint: int) -> list[int]:
    return [c for c, p in enumerate(PARENTS) if p == joint]


def _aim_at_children(rot: torch.Tensor, pos: torch.Tensor, rest: torch.Tensor) -> torch.Tensor:
    """Correct (T, 22, 3, 3) global rotations so each bone points at its child's position."""
    out = rot.clone()
    for j in range(NUM_JOINTS):
        rest_vecs, live_vecs = [], []
        for c in _children(j):
            v = rest[c] - rest[j]
            if torch.linalg.norm(v) > _MIN_BONE:
                rest_vecs.append(v)
                live_vecs.append(pos[:, c] - pos[:, j])
        if not rest_vecs:
            continue  # a leaf of the 22-tree: keep the source rotation
        rest_dirs = torch.stack(rest_vecs)  # (C, 3)
        if len(rest_vecs) >= 2 and _non_collinear(rest_dirs):
            out[:, j] = _kabsch(rest_dirs, torch.stack(live_vecs, dim=1))
        else:
            predicted = (rot[:, j] @ rest_dirs[0])  # (T, 3) where the source rotation points it
            out[:, j] = _swing(predicted, live_vecs[0]) @ rot[:, j]
    return out


def _non_collinear(vectors: torch.Tensor) -> bool:
    unit = vectors / torch.linalg.norm(vectors, dim=-1, keepdim=True)
    cross = torch.linalg.cross(unit[:, None, :].expand(-1, len(unit), -1), unit[None].expand(len(unit), -1, -1))
    return bool(torch.linalg.norm(cross, dim=-1).max() > 0.1)


def _kabsch(rest: torch.Tensor, live: torch.Tensor) -> torch.Tensor:
    """Rotation R (T, 3, 3) minimising sum |R rest_c - live_c|^2; rest (C, 3), live (T, C, 3)."""
    h = rest.T[None] @ live  # (T, 3, 3): sum_c rest_c live_c^T
    u, _, vh = torch.linalg.svd(h)
    d = torch.sign(torch.linalg.det(vh.transpose(-1, -2) @ u.transpose(-1, -2)))
    fix = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], dim=-1))
    return vh.transpose(-1, -2) @ fix @ u.transpose(-1, -2)


def _swing(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """The smallest rotation (T, 3, 3) turning direction a (T, 3) onto direction b (T, 3)."""
    a = a / torch.linalg.norm(a, dim=-1, keepdim=True).clamp_min(1e-12)
    b = b / torch.linalg.norm(b, dim=-1, keepdim=True).clamp_min(1e-12)
    v = torch.linalg.cross(a, b, dim=-1)
    c = (a * b).sum(-1)
    vx = torch.zeros(*v.shape[:-1], 3, 3, dtype=v.dtype)
    vx[..., 0, 1], vx[..., 0, 2] = -v[..., 2], v[..., 1]
    vx[..., 1, 0], vx[..., 1, 2] = v[..., 2], -v[..., 0]
    vx[..., 2, 0], vx[..., 2, 1] = -v[..., 1], v[..., 0]
    # Rodrigues in the form R = I + [v] + [v]^2 / (1 + c); directions never flip by ~180 deg
    # here (a bone's source and true directions differ by a few degrees), but guard anyway.
    scale = 1.0 / (1.0 + c).clamp_min(1e-6)
    eye = torch.eye(3, dtype=v.dtype).expand_as(vx)
    return eye + vx + (vx @ vx) * scale[..., None, None]

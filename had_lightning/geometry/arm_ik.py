"""Arm IK: put each wrist on its hand tracker, keeping the rest of the predicted pose.

The networks see the hand trackers but are not made to hit them: their wrists land
centimetres off (protocol ``hand_pe``). Users who see their own hands need them where the
controllers are; this is the optional post-step that does it (``reconstruct --arm-ik``,
``eval.arm_ik``), applied to a posed body in world space. Per arm and frame, closed form:

1. **collar**, only when the tracker is out of the arm's reach (|T - S| > ``reach`` (a + b),
   a/b the upper-arm/forearm lengths): turn the collar about its joint, towards the target,
   by the smallest angle (at most ``max_collar``) that brings the shoulder within reach;
2. **elbow**: bend it about the arm's own plane (axis (S - E) x (W - E)) until the
   shoulder-wrist distance is |T - S| (law of cosines);
3. **shoulder**: the smallest rotation that swings the wrist onto the target (the elbow's
   swivel stays as predicted);
4. **wrist**: its global orientation becomes the tracker's, when orientations are given.

Only the collar, shoulder, elbow and wrist local rotations change: the head, the torso and
the legs are the network's. A wrist reaches its tracker exactly whenever the tracker is
within reach after step 1 (the tests check ~1e-6 m on real takes).
"""

from __future__ import annotations

import torch

from .rotations import axis_angle_to_matrix
from .skeleton import PARENTS, Joint

#: (collar, shoulder, elbow, wrist) of each arm, left then right (the trackers' order).
ARM_CHAINS = (
    (Joint.l_collar, Joint.l_shoulder, Joint.l_elbow, Joint.l_wrist),
    (Joint.r_collar, Joint.r_shoulder, Joint.r_elbow, Joint.r_wrist),
)

#: The joints ``solve_arms`` may change.
ARM_JOINTS = sorted(int(j) for chain in ARM_CHAINS for j in chain)


def _unit(v: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(eps)


def _angle(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """(..., 3) x, y -> (...) the angle between them, in [0, pi] (atan2: exact near 0 and pi)."""
    return torch.atan2(torch.linalg.cross(x, y).norm(dim=-1), (x * y).sum(-1))


def rotation_about(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """(..., 3) unit axis, (...) angle -> (..., 3, 3)."""
    return axis_angle_to_matrix(axis * angle[..., None])


def _perpendicular(v: torch.Tensor) -> torch.Tensor:
    """A unit vector perpendicular to each (..., 3) v (for an axis that is otherwise undefined)."""
    helper = torch.zeros_like(v)
    helper[..., 0] = 1.0
    near_x = v[..., 0].abs() > 0.9 * v.norm(dim=-1)
    helper[near_x] = torch.tensor([0.0, 1.0, 0.0], dtype=v.dtype, device=v.device)
    return _unit(torch.linalg.cross(v, helper))


def _axis(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """The unit axis of x x y, or a perpendicular of x where they are (anti)parallel."""
    cross = torch.linalg.cross(x, y)
    small = cross.norm(dim=-1, keepdim=True) < 1e-9 * (x.norm(dim=-1, keepdim=True) * y.norm(dim=-1, keepdim=True))
    return torch.where(small, _perpendicular(x), _unit(cross))


def _rotate(rotation: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (rotation @ v[..., None])[..., 0]


def _arm_fk(local_rotations: torch.Tensor, offsets: torch.Tensor, root_translation: torch.Tensor
            ) -> tuple[dict[int, torch.Tensor], dict[int, torch.Tensor]]:
    """Forward kinematics of just the joints the arms hang from and the arms themselves:
    {joint: global rotation (..., 3, 3)}, {joint: position (..., 3)} (half the work of
    the whole skeleton's FK; the legs and head are not needed)."""
    needed: list[int] = []
    for chain in ARM_CHAINS:
        joint = int(chain[-1])
        path = []
        while joint >= 0:
            path.append(joint)
            joint = PARENTS[joint]
        needed += [j for j in reversed(path) if j not in needed]
    rotations: dict[int, torch.Tensor] = {}
    positions: dict[int, torch.Tensor] = {}
    for j in needed:  # parents before children
        parent = PARENTS[j]
        if parent < 0:
            rotations[j] = local_rotations[..., j, :, :]
            positions[j] = offsets[j] + root_translation
        else:
            rotations[j] = rotations[parent] @ local_rotations[..., j, :, :]
            positions[j] = positions[parent] + (rotations[parent] @ offsets[j, :, None])[..., 0]
    return rotations, positions


def solve_arms(local_rotations: torch.Tensor, offsets: torch.Tensor, root_translation: torch.Tensor,
               wrist_targets: torch.Tensor, wrist_orientations: torch.Tensor | None = None,
               reach: float = 0.999, max_collar: float = 0.6) -> torch.Tensor:
    """Local rotations with each wrist on its target (module docstring).

    local_rotations: (..., 22, 3, 3); offsets: (22, 3); root_translation: (..., 3), the
    body as posed in the targets' world; wrist_targets: (..., 2, 3) left, right wrist
    positions (the hand trackers); wrist_orientations: (..., 2, 3, 3) their global
    orientations, or None to keep the predicted wrist rotations. ``reach``: the share of
    a + b the elbow may straighten to; ``max_collar``: the largest collar turn, radians.
    Returns (..., 22, 3, 3), equal to the input but for the eight arm joints.
    """
    offsets = offsets.to(local_rotations)
    rotations, positions = _arm_fk(local_rotations, offsets, root_translation.to(local_rotations))
    out = local_rotations.clone()
    for side, (collar, shoulder, elbow, wrist) in enumerate(ARM_CHAINS):
        target = wrist_targets[..., side, :].to(local_rotations)
        g_parent = rotations[PARENTS[collar]]
        g_collar, g_shoulder, g_elbow = (rotations[j] for j in (collar, shoulder, elbow))
        c, s, e, w = (positions[j] for j in (collar, shoulder, elbow, wrist))
        a, b = offsets[elbow].norm(), offsets[wrist].norm()
        longest = reach * (a + b)

        # 1. collar: towards the target, just enough to bring it within reach (or max_collar)
        to_target, to_shoulder = target - c, s - c
        far, arm = to_target.norm(dim=-1), to_shoulder.norm(dim=-1)
        cos_needed = ((far**2 + arm**2 - longest**2) / (2 * far * arm).clamp_min(1e-12)).clamp(-1, 1)
        turn = (_angle(to_shoulder, to_target) - torch.acos(cos_needed)).clamp(0, max_collar)
        turn = torch.where((target - s).norm(dim=-1) > longest, turn, torch.zeros_like(turn))
        r_collar = rotation_about(_axis(to_shoulder, to_target), turn)
        g_collar, g_shoulder, g_elbow = r_collar @ g_collar, r_collar @ g_shoulder, r_collar @ g_elbow
        s, e, w = c + _rotate(r_collar, s - c), c + _rotate(r_collar, e - c), c + _rotate(r_collar, w - c)

        # 2. elbow: the bend that makes |W - S| = |T - S| (clamped to what the bones allow)
        u, v = s - e, w - e
        d = (target - s).norm(dim=-1).clamp(min=float((a - b).abs()) + 1e-6, max=float(longest))
        wanted = torch.acos(((a**2 + b**2 - d**2) / (2 * a * b)).clamp(-1, 1))
        r_elbow = rotation_about(_axis(u, v), wanted - _angle(u, v))
        g_elbow = r_elbow @ g_elbow
        w = e + _rotate(r_elbow, v)

        # 3. shoulder: swing the wrist onto the target
        r_swing = rotation_about(_axis(w - s, target - s), _angle(w - s, target - s))
        g_shoulder, g_elbow = r_swing @ g_shoulder, r_swing @ g_elbow

        # 4. wrist: the tracker's orientation, or the predicted local rotation kept
        g_wrist = (wrist_orientations[..., side, :, :].to(local_rotations) if wrist_orientations is not None
                   else g_elbow @ local_rotations[..., wrist, :, :])
        t = lambda m: m.transpose(-1, -2)  # noqa: E731
        out[..., collar, :, :] = t(g_parent) @ g_collar
        out[..., shoulder, :, :] = t(g_collar) @ g_shoulder
        out[..., elbow, :, :] = t(g_shoulder) @ g_elbow
        out[..., wrist, :, :] = t(g_elbow) @ g_wrist
    return out

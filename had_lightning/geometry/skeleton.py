"""The 22-joint SMPL body tree of the protocol, and every named joint group.

Everything else in the package refers to joints through these names; a bare joint
index anywhere else is a bug. Order and parents are SMPL's first 22 joints
(``../shared/reference/protocol.md``, "Skeleton and joints").
"""

from __future__ import annotations

from enum import IntEnum


class Joint(IntEnum):
    """SMPL body joints 0..21, in the protocol's order."""

    pelvis = 0
    l_hip = 1
    r_hip = 2
    spine1 = 3
    l_knee = 4
    r_knee = 5
    spine2 = 6
    l_ankle = 7
    r_ankle = 8
    spine3 = 9
    l_foot = 10
    r_foot = 11
    neck = 12
    l_collar = 13
    r_collar = 14
    head = 15
    l_shoulder = 16
    r_shoulder = 17
    l_elbow = 18
    r_elbow = 19
    l_wrist = 20
    r_wrist = 21


NUM_JOINTS: int = len(Joint)
JOINT_NAMES: tuple[str, ...] = tuple(j.name for j in Joint)

#: Parent of each joint (-1 for the root), indexed by joint.
PARENTS: tuple[int, ...] = (
    -1,  # pelvis
    Joint.pelvis, Joint.pelvis, Joint.pelvis,  # l_hip, r_hip, spine1
    Joint.l_hip, Joint.r_hip, Joint.spine1,  # l_knee, r_knee, spine2
    Joint.l_knee, Joint.r_knee, Joint.spine2,  # l_ankle, r_ankle, spine3
    Joint.l_ankle, Joint.r_ankle, Joint.spine3,  # l_foot, r_foot, neck
    Joint.spine3, Joint.spine3, Joint.neck,  # l_collar, r_collar, head
    Joint.l_collar, Joint.r_collar,  # l_shoulder, r_shoulder
    Joint.l_shoulder, Joint.r_shoulder,  # l_elbow, r_elbow
    Joint.l_elbow, Joint.r_elbow,  # l_wrist, r_wrist
)
PARENTS = tuple(int(p) for p in PARENTS)

#: The three 6-DoF trackers, in the protocol's input order: head, left hand, right hand.
TRACKERS: tuple[int, ...] = (Joint.head, Joint.l_wrist, Joint.r_wrist)
TRACKER_NAMES: tuple[str, ...] = ("head", "left_hand", "right_hand")

# --- Joint groups of the part-wise metrics (protocol.md; the pelvis counts as lower).
UPPER_BODY: tuple[int, ...] = (
    Joint.spine1, Joint.spine2, Joint.spine3, Joint.neck, Joint.l_collar, Joint.r_collar,
    Joint.head, Joint.l_shoulder, Joint.r_shoulder, Joint.l_elbow, Joint.r_elbow,
    Joint.l_wrist, Joint.r_wrist,
)
LOWER_BODY: tuple[int, ...] = (
    Joint.pelvis, Joint.l_hip, Joint.r_hip, Joint.l_knee, Joint.r_knee,
    Joint.l_ankle, Joint.r_ankle, Joint.l_foot, Joint.r_foot,
)
HANDS: tuple[int, ...] = (Joint.l_wrist, Joint.r_wrist)
ROOT: tuple[int, ...] = (Joint.pelvis,)

# --- The torso/arms/legs partition of Hierarchical Motion Refinement (Eqs. 6-11).
# NOT GIVEN IN THE PAPER: it names the three parts but not their joints. We put the
# spine chain and head in the torso (the trunk the limbs hang from), the collars with
# the arms (they move with the shoulder girdle) and the hips with the legs.
TORSO: tuple[int, ...] = (
    Joint.pelvis, Joint.spine1, Joint.spine2, Joint.spine3, Joint.neck, Joint.head,
)
ARMS: tuple[int, ...] = (
    Joint.l_collar, Joint.r_collar, Joint.l_shoulder, Joint.r_shoulder,
    Joint.l_elbow, Joint.r_elbow, Joint.l_wrist, Joint.r_wrist,
)
LEGS: tuple[int, ...] = (
    Joint.l_hip, Joint.r_hip, Joint.l_knee, Joint.r_knee,
    Joint.l_ankle, Joint.r_ankle, Joint.l_foot, Joint.r_foot,
)

UPPER_BODY = tuple(int(j) for j in UPPER_BODY)
LOWER_BODY = tuple(int(j) for j in LOWER_BODY)
HANDS = tuple(int(j) for j in HANDS)
ROOT = tuple(int(j) for j in ROOT)
TRACKERS = tuple(int(j) for j in TRACKERS)
TORSO = tuple(int(j) for j in TORSO)
ARMS = tuple(int(j) for j in ARMS)
LEGS = tuple(int(j) for j in LEGS)

# --- Feature sizes of the protocol.
ROT6D_DIM: int = 6
MOTION_DIM: int = NUM_JOINTS * ROT6D_DIM  # 132: the target x, 22 local rotations in 6D
SPARSE_DIM: int = len(TRACKERS) * (6 + 6 + 3 + 3)  # 54: the condition c


def joint_feature_index(joints: tuple[int, ...]) -> list[int]:
    """Indices into the 132-d motion vector of the 6D features of ``joints`` (in order)."""
    return [j * ROT6D_DIM + k for j in joints for k in range(ROT6D_DIM)]


def _check_partitions() -> None:
    everything = set(range(NUM_JOINTS))
    assert set(UPPER_BODY) | set(LOWER_BODY) == everything
    assert not set(UPPER_BODY) & set(LOWER_BODY)
    assert set(TORSO) | set(ARMS) | set(LEGS) == everything
    assert len(TORSO) + len(ARMS) + len(LEGS) == NUM_JOINTS
    assert all(PARENTS[j] < j for j in range(1, NUM_JOINTS))


_check_partitions()

"""A skeleton mapping for a skeleton nobody wrote one for, read from its joint names and tree.

``detect_mapping`` first tries the user's and the bundled mappings
(``mappings/*.yaml``) by their exact joint names. Another studio's files (Mixamo, Xsens,
OptiTrack, Unreal, Rokoko, Perception Neuron, 3ds Max Biped, Blender rigs) name the same
body parts in other ways; ``infer_mapping`` builds the 22-joint mapping from:

1. **Names, for the anchors**: the wrists, ankles and head. A name is cut into words
   (``mixamorig:LeftForeArm`` -> left fore arm, ``Bip01 L Thigh``, ``upperarm_l``,
   ``lShldr``, ``LFArm``), its side read from a left/right/l/r word or prefix, and the
   rest looked up in ``PARTS``. Finger, twist, IK and end-site joints never anchor
   anything (``NEVER``).
2. **The tree, for everything between.** The pelvis is where the legs meet (the lowest
   common ancestor of the ankles), the chest where the arms meet (of the wrists). On an
   arm's path from the chest to its wrist the elbow, shoulder and collar are the last
   joints named so, else the path's last joints; the legs likewise. Of the spine joints
   between pelvis and chest, ``spine1`` and ``spine2`` are the pair nearest a third and
   two thirds of the way up. A missing collar, neck or spine joint becomes a point on a
   bone (``TargetPoint.towards``), as the bundled ``daz`` and ``bandai2`` mappings have.
3. **The zero pose, checked.** It must stand (pelvis to head within 45 deg of up, each
   hip to ankle within 45 deg of down); a body facing another way than +Z gets a
   ``rest_frames`` entry on its root that turns it (a quarter turn at a time), and one
   standing along +Z is a Z-up file (``up_axis: z``, the root's frame stands it up). A rig whose
   zero pose does not stand (bandai2's bones lie along their own axes) is refused: its
   mapping needs ``rest_frames`` for its joints, which no geometry gives (``bandai2.yaml``).

On the bundled skeletons (CMU's Daz, MotionBuilder, 3ds Max and ASF files, bandai2's names)
the inferred joints are the bundled mappings' point for point; ``tests/test_infer_mapping.py``
also converts real takes renamed into other studios' conventions and compares the results.
"""

from __future__ import annotations

import re

import numpy as np
import torch

from ..geometry import JOINT_NAMES, rest_positions
from .mapping import BUNDLED_MAPPINGS, SkeletonMapping, TargetPoint, load_mapping
from .motion import MocapError, SourceMotion, SourceSkeleton

#: The name an inferred mapping carries (the cache manifest's ``mapping`` of its takes).
INFERRED_NAME = "auto"

#: A word that gives a joint's side.
SIDE_WORDS = {"l": "l", "left": "l", "lft": "l", "r": "r", "right": "r", "rt": "r", "rgt": "r"}
SIDE_NAMES = {"l": "left", "r": "right"}
#: Words rigs add that say nothing about the body part (prefixes, namespaces, 'Bend' of Daz).
NOISE = {"mixamorig", "bip", "cc", "base", "def", "org", "mch", "jnt", "joint", "bone", "bn", "sk", "skel",
         "rig", "character", "char", "bend", "deform"}
#: A joint with one of these words is never an anchor nor on a limb's chain: fingers, twist
#: and roll helpers, IK targets, end sites, the face.
NEVER = {"thumb", "index", "middle", "ring", "pinky", "little", "finger", "fingers", "fingerbase",
         "carpal", "metacarpal", "twist", "roll", "end", "nub", "site", "tip", "top", "ik", "fk", "pole",
         "target", "helper", "eye", "jaw", "nose", "ear", "heel", "prop", "weapon", "attach", "socket",
         "share", "corrective", "rib"}
#: A body part's names (the words after side and noise are taken away, joined) -> its role.
PARTS: dict[str, str] = {
    **dict.fromkeys(("head", "skull"), "head"),
    **dict.fromkeys(("hand", "wrist", "palm"), "wrist"),
    **dict.fromkeys(("forearm", "lowerarm", "loarm", "lowarm", "elbow", "farm", "radius", "ulna", "armlower"),
                    "elbow"),
    # "shoulder" is a collar in MotionBuilder, Xsens and OptiTrack rigs and an upper arm in
    # 3ds Max's: on a chain the upper arm is the last such joint before the elbow.
    **dict.fromkeys(("upperarm", "uparm", "uarm", "arm", "humerus", "shldr", "shoulder", "armupper"), "shoulder"),
    **dict.fromkeys(("clavicle", "collar", "collarbone", "clav", "scapula"), "collar"),
    **dict.fromkeys(("upleg", "upperleg", "uleg", "thigh", "femur", "hip", "hipjoint", "legupper"), "hip"),
    **dict.fromkeys(("leg", "lowerleg", "lowleg", "loleg", "shin", "calf", "knee", "tibia", "leglower"), "knee"),
    **dict.fromkeys(("foot", "ankle", "talus"), "ankle"),
    **dict.fromkeys(("toe", "toes", "toebase", "ball", "forefoot"), "toe"),
}
#: A virtual collar sits this far from the chest towards the shoulder (SMPL: ~0.4).
COLLAR_AT = 0.4
#: A virtual neck sits this far from the chest towards the head.
NECK_AT = 0.3
#: A virtual spine3 sits half-way from the chest to the neck (as ``daz`` and ``bandai2``).
SPINE3_AT = 0.5
#: The zero pose must stand: pelvis -> head and hip -> ankle within this of up and down.
MAX_TILT_DEG = 45.0
#: The rest skeleton's axes (every source's body frame is SMPL's: Y up, left +X, facing +Z).
UP = np.array([0.0, 1.0, 0.0])

_CAMEL = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


def read_name(name: str) -> tuple[str | None, str, frozenset[str]]:
    """A joint name -> (side ``l``/``r``/None, the part's words joined, every word).

    ``mixamorig:LeftForeArm`` -> ("l", "forearm", ...); ``Bip01 L Thigh`` -> ("l", "thigh");
    ``upperarm_l`` -> ("l", "upperarm"); ``lShldr`` -> ("l", "shldr"); ``LFArm`` -> ("l", "farm");
    ``lhumerus`` -> ("l", "humerus"); ``Spine1`` -> (None, "spine").
    """
    bare = re.split(r"[:|]", name)[-1]
    words = [w.lower() for piece in re.split(r"[^A-Za-z0-9]+", bare) for w in _CAMEL.findall(piece)]
    words = [w for w in words if not w.isdigit()]
    side = None
    kept = []
    for w in words:
        if w in SIDE_WORDS and side is None:
            side = SIDE_WORDS[w]
        elif w not in NOISE and not (len(w) == 1 and w not in SIDE_WORDS):
            kept.append(w)
    part = "".join(kept)
    if side is None:  # one word with the side glued on: lhumerus, LFArm, handleft
        for prefix in ("left", "right", "l", "r"):
            if part.startswith(prefix) and (len(prefix) > 1 or part[1:] in PARTS):
                side, part = SIDE_WORDS[prefix], part[len(prefix):]
                break
            if part.endswith(prefix) and (len(prefix) > 1 or part[:-1] in PARTS) and len(part) > len(prefix):
                side, part = SIDE_WORDS[prefix], part[: -len(prefix)]
                break
    return side, part, frozenset(words)


class _Tree:
    """A skeleton's names, parents, depths and zero-pose positions (the source's axes)."""

    def __init__(self, skeleton: SourceSkeleton) -> None:
        self.names, self.parents = list(skeleton.names), list(skeleton.parents)
        self.read = [read_name(n) for n in self.names]
        offsets = torch.from_numpy(np.asarray(skeleton.offsets, dtype=np.float64))
        self.positions = rest_positions(offsets, self.parents).numpy()  # (J, 3); only differences are used
        self.depth = [0] * len(self.names)
        for j, p in enumerate(self.parents):
            if p >= 0:
                self.depth[j] = self.depth[p] + 1

    def role(self, j: int) -> str | None:
        return None if self.read[j][2] & NEVER else PARTS.get(self.read[j][1])

    def side(self, j: int) -> str | None:
        return self.read[j][0]

    def ancestors(self, j: int) -> list[int]:
        """j, its parent, ... the root."""
        out = [j]
        while self.parents[out[-1]] >= 0:
            out.append(self.parents[out[-1]])
        return out

    def between(self, top: int, bottom: int) -> list[int]:
        """The joints strictly between ``top`` and its descendant ``bottom``, top first, helpers left out."""
        chain = self.ancestors(bottom)
        if top not in chain:
            raise ValueError(f"{self.names[bottom]} does not hang from {self.names[top]}")
        inner = chain[1: chain.index(top)][::-1]
        return [j for j in inner if not self.read[j][2] & NEVER]

    def children(self, j: int) -> list[int]:
        return [c for c, p in enumerate(self.parents) if p == j]

    def common_ancestor(self, a: int, b: int) -> int:
        above = set(self.ancestors(a))
        return next(j for j in self.ancestors(b) if j in above)


def detect_mapping(motion: SourceMotion, extra: list[SkeletonMapping] = ()) -> SkeletonMapping:
    """The first mapping (user ones first) whose source joints all exist in the skeleton; else
    the one its names and tree give (``infer_mapping``, named ``auto``), or MocapError."""
    names = set(motion.skeleton.names)
    candidates = list(extra) + [load_mapping(n) for n in BUNDLED_MAPPINGS]
    if motion.skeleton_kind:
        candidates.sort(key=lambda m: m.name != motion.skeleton_kind)
    for mapping in candidates:
        if mapping.source_joints <= names:
            return mapping
    return infer_mapping(motion.skeleton, motion.source_path)


def infer_mapping(skeleton: SourceSkeleton, path: str = "") -> SkeletonMapping:
    """The 22-joint mapping of a skeleton from its names and tree (module docstring), or MocapError."""
    try:
        tree = _Tree(skeleton)
        points = infer_points(tree)
        frames, up_axis = _facing_frame(tree, points)
    except _Unreadable as why:
        raise MocapError(path, f"unknown skeleton (no bundled mapping fits its joint names, and {why}); "
                               "pass a YAML mapping with --mapping") from None
    return SkeletonMapping(name=INFERRED_NAME, points=points, rest_frames=frames, up_axis=up_axis)


class _Unreadable(Exception):
    """Why a skeleton's mapping cannot be read from it (one clause)."""


def _anchor(tree: _Tree, role: str, side: str | None) -> int:
    found = [j for j in range(len(tree.names)) if tree.role(j) == role and tree.side(j) == side]
    if not found:
        where = f"{SIDE_NAMES[side]} " if side else ""
        raise _Unreadable(f"no joint is named like a {where}{role}")
    return min(found, key=lambda j: tree.depth[j])  # the wrist before the hand beyond it


def _last(tree: _Tree, chain: list[int], roles: set[str]) -> int | None:
    """The last joint of ``chain`` with one of ``roles``; of a run of joints named alike but
    for a number (Rigify's ``forearm.L``, ``forearm.L.001``) the run's first."""
    named = [i for i, j in enumerate(chain) if tree.role(j) in roles]
    if not named:
        return None
    i = named[-1]
    while i > 0 and tree.read[chain[i - 1]][2] == tree.read[chain[i]][2]:
        i -= 1
    return chain[i]


def _limb(tree: _Tree, chain: list[int], middle_role: str, upper_role: str, what: str) -> tuple[int, int]:
    """(upper, middle) joints of a limb's chain: the upper arm and elbow, the hip and knee."""
    middle = _last(tree, chain, {middle_role})
    middle = chain[-1] if middle is None and chain else middle
    if middle is None:
        raise _Unreadable(f"no joint between the {what} and where the limbs meet")
    before = chain[: chain.index(middle)]
    upper = _last(tree, before, {upper_role})
    upper = before[-1] if upper is None and before else upper
    if upper is None:
        raise _Unreadable(f"no joint above {tree.names[middle]} for the {what}'s upper bone")
    return upper, middle


def infer_points(tree: _Tree) -> dict[str, TargetPoint]:
    """Target joint name -> where it sits on the source skeleton (module docstring, steps 1-2)."""
    names = tree.names
    wrist = {s: _anchor(tree, "wrist", s) for s in "lr"}
    ankle = {s: _anchor(tree, "ankle", s) for s in "lr"}
    pelvis = tree.common_ancestor(ankle["l"], ankle["r"])
    chest = tree.common_ancestor(wrist["l"], wrist["r"])
    if pelvis not in tree.ancestors(chest) or chest == pelvis:
        raise _Unreadable("the arms do not meet on a spine above the legs")
    head = _head(tree, chest, wrist)
    points: dict[str, TargetPoint] = {"pelvis": TargetPoint(names[pelvis]), "head": TargetPoint(names[head])}

    for s in "lr":
        arm = tree.between(chest, wrist[s])
        shoulder, elbow = _limb(tree, arm, "elbow", "shoulder", f"{SIDE_NAMES[s]} wrist")
        above = arm[: arm.index(shoulder)]
        collar = _last(tree, above, {"collar", "shoulder"})
        collar = above[-1] if collar is None and above else collar
        points[f"{s}_collar"] = (TargetPoint(names[collar]) if collar is not None
                                 else TargetPoint(names[chest], names[shoulder], COLLAR_AT))
        points[f"{s}_shoulder"], points[f"{s}_elbow"] = TargetPoint(names[shoulder]), TargetPoint(names[elbow])
        points[f"{s}_wrist"] = TargetPoint(names[wrist[s]])
        hip, knee = _limb(tree, tree.between(pelvis, ankle[s]), "knee", "hip", f"{SIDE_NAMES[s]} ankle")
        points[f"{s}_hip"], points[f"{s}_knee"] = TargetPoint(names[hip]), TargetPoint(names[knee])
        points[f"{s}_ankle"], points[f"{s}_foot"] = TargetPoint(names[ankle[s]]), TargetPoint(names[_toe(tree, ankle[s])])

    neck_chain = tree.between(chest, head)
    neck = neck_chain[0] if neck_chain else None
    points["neck"] = TargetPoint(names[neck]) if neck is not None else TargetPoint(names[chest], names[head], NECK_AT)
    spine = tree.between(pelvis, chest)
    if len(spine) >= 2:
        lower, upper = _spine_pair(tree, pelvis, spine, chest)
        points["spine1"], points["spine2"] = TargetPoint(names[lower]), TargetPoint(names[upper])
        points["spine3"] = TargetPoint(names[chest])
    else:  # too few spine joints: the chest is spine2 and spine3 a point above it
        points["spine1"] = (TargetPoint(names[spine[0]]) if spine
                            else TargetPoint(names[pelvis], names[chest], 0.5))
        points["spine2"] = TargetPoint(names[chest])
        points["spine3"] = (TargetPoint(names[chest], names[neck], SPINE3_AT) if neck is not None
                            else TargetPoint(names[chest], names[head], SPINE3_AT * NECK_AT))
    return {name: points[name] for name in JOINT_NAMES}


def _head(tree: _Tree, chest: int, wrist: dict[str, int]) -> int:
    """The head by name among the chest's descendants, else the end of the chain that is no arm."""
    named = [j for j in range(len(tree.names)) if tree.role(j) == "head" and chest in tree.ancestors(j)[1:]]
    if named:
        return min(named, key=lambda j: tree.depth[j])
    arms = {j for s in "lr" for j in tree.ancestors(wrist[s])}
    joint = chest
    while True:
        nxt = [c for c in tree.children(joint) if c not in arms and not tree.read[c][2] & NEVER]
        if not nxt:
            break
        joint = nxt[0]
    if joint == chest:
        raise _Unreadable("no joint is named like a head and none rises above the chest")
    return joint


def _toe(tree: _Tree, ankle: int) -> int:
    """The joint the foot aims at: a toe-named child, else any child but a heel (the end site last)."""
    children = tree.children(ankle)
    named = [c for c in children if tree.role(c) == "toe"]
    plain = [c for c in children if not tree.read[c][2] & NEVER]
    ends = [c for c in children if "heel" not in tree.read[c][2]]
    for group in (named, plain, ends):
        if group:
            return group[0]
    raise _Unreadable(f"{tree.names[ankle]} has no child to aim the foot at")


def _spine_pair(tree: _Tree, pelvis: int, spine: list[int], chest: int) -> tuple[int, int]:
    """The two spine joints (in order) nearest a third and two thirds of the way up to the chest."""
    way = [pelvis, *spine, chest]
    steps = np.linalg.norm(np.diff(tree.positions[way], axis=0), axis=-1)
    up = np.concatenate([[0.0], np.cumsum(steps)])
    frac = up[1:-1] / max(up[-1], 1e-9)  # one per spine joint
    pairs = [(i, k) for i in range(len(spine)) for k in range(i + 1, len(spine))]
    i, k = min(pairs, key=lambda ik: abs(frac[ik[0]] - 1 / 3) + abs(frac[ik[1]] - 2 / 3))
    return spine[i], spine[k]


def _rest_position(tree: _Tree, point: TargetPoint) -> np.ndarray:
    a = tree.positions[tree.names.index(point.attach)]
    if point.towards is None:
        return a
    return a + point.at * (tree.positions[tree.names.index(point.towards)] - a)


def _facing_frame(tree: _Tree, points: dict[str, TargetPoint]) -> tuple[dict[str, np.ndarray], str | None]:
    """({root: its T-pose frame} when the zero pose faces another way than +Z or stands along
    +Z, else {}; "z" for a Z-up file, else None), after checking that the zero pose stands."""
    at = {name: _rest_position(tree, p) for name, p in points.items()}
    cos = np.cos(np.radians(MAX_TILT_DEG))

    def along(vector: np.ndarray, direction: np.ndarray) -> float:
        return float(vector @ direction / max(np.linalg.norm(vector), 1e-9))

    ups = [(axis, name) for axis, name in ((UP, None), (np.array([0.0, 0.0, 1.0]), "z"))
           if along(at["head"] - at["pelvis"], axis) >= cos]
    if not ups:
        raise _Unreadable("its zero pose does not stand (the head is not above the pelvis along y or z): a rig "
                          "like bandai2's needs rest_frames in its mapping")
    up, up_axis = ups[0]
    for s in "lr":
        if along(at[f"{s}_ankle"] - at[f"{s}_hip"], -up) < cos:
            raise _Unreadable(f"its zero pose does not stand (the {SIDE_NAMES[s]} leg does not hang down)")
    hips, shoulders = (at[f"l_{j}"] - at[f"r_{j}"] for j in ("hip", "shoulder"))
    if hips @ shoulders - (hips @ up) * (shoulders @ up) <= 0:
        raise _Unreadable("its legs' and its arms' left and right point opposite ways in the zero pose")
    left = hips + shoulders
    left = left - (left @ up) * up
    if np.linalg.norm(left) < 1e-6:
        raise _Unreadable("its left and right joints sit on top of each other in the zero pose")
    level = [axis for axis in np.eye(3) if abs(axis @ up) < 0.5]
    left = max([*level, *(-axis for axis in level)], key=lambda axis: float(axis @ left))  # a quarter turn at a time
    # Rows: the body's left, up and forward in the source's axes, so the columns are the
    # body-frame directions of the source's axes (``SkeletonMapping.rest_frames``).
    frame = np.stack([left, up, np.cross(left, up)])
    if np.array_equal(frame, np.eye(3)):
        return {}, up_axis
    return {tree.names[tree.parents.index(-1)]: frame}, up_axis

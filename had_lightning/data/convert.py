"""One motion file (or zip member) -> a 60 fps ``Motion22``: read, find the mapping, scale, retarget."""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath

import numpy as np

from .motion import MocapError, Motion22, SourceMotion
from .resample import drop_synthetic_tpose, resample
from .infer_mapping import detect_mapping
from .mapping import SkeletonMapping, load_mapping
from .retarget import retarget
from .sources import MotionItem
from .units import check_unit, scaled, unit_scale

#: A converted take whose root goes further than this from the origin (metres) is refused.
MAX_ROOT_DISTANCE_M = 1000.0


@dataclass
class ReaderOptions:
    """How to read files: rate override, length unit, SMPL-H model for AMASS, extra skeleton mappings."""

    fps: float | None = None
    smplh_model: str | None = None
    mappings: list[str] = field(default_factory=list)
    # BVH length unit: ``auto`` (a mapping's ``unit:``, else guessed from the posed body)
    # or a name of ``units.UNITS``, which wins over the mapping's. ASF files state their
    # unit and AMASS is metres: both ignore it.
    unit: str = "auto"
    # The ASF skeleton of an ``.amc`` file on disk (None: the subject's ``.asf`` beside it).
    asf: str | None = None


def _item(path: Path | MotionItem) -> MotionItem:
    return path if isinstance(path, MotionItem) else MotionItem(take=Path(path).stem, path=Path(path))


def read_source(
    path: Path | MotionItem, options: ReaderOptions, rest_joints: np.ndarray | None = None,
    mappings: list[SkeletonMapping] = (),
) -> tuple[SourceMotion, SkeletonMapping]:
    """Read one motion file (or zip member) and find its skeleton mapping; lengths in metres."""
    item = _item(path)
    name, suffix = item.name, item.suffix
    mappings = list(mappings) or [load_mapping(m) for m in options.mappings]
    check_unit(options.unit)
    try:
        content = None if not item.member else item.read_bytes()
    except (OSError, zipfile.BadZipFile, KeyError) as error:
        raise MocapError(name, f"cannot read the zip member ({error})") from error
    text = None if content is None else content.decode("utf-8", errors="replace")
    if suffix == ".bvh":
        from .bvh import read_bvh

        raw = read_bvh(name, fps=options.fps, unit=None, text=text)
        mapping = detect_mapping(raw, mappings)
        if mapping.up_axis:  # a Z-up BVH: its height (for the unit) is along z too
            raw = replace(raw, up_axis=mapping.up_axis)
        if options.unit != "auto":
            scale = unit_scale(raw, options.unit, name)
        elif mapping.unit:
            scale = unit_scale(raw, mapping.unit, name, why=f"unit: {mapping.unit} in mapping {mapping.name}")
        else:
            scale = unit_scale(raw, "auto", name)
        return scaled(raw, scale), mapping
    if suffix == ".amc":
        from .asfamc import read_amc, read_asf

        asf = None
        if item.member:
            sibling = item.sibling(PurePosixPath(item.member).stem.split("_")[0] + ".asf")
            if sibling is None:
                raise MocapError(name, "no ASF skeleton beside it in the zip (looked for SUBJECT.asf)")
            asf = read_asf(sibling.name, text=sibling.read_bytes().decode("utf-8", errors="replace"))
        elif options.asf is not None:
            asf = options.asf
        source = read_amc(name if item.member else item.path, asf, fps=options.fps, text=text)
    elif suffix == ".npz":
        from .amass import check_amass_file, read_amass

        if rest_joints is None:
            check_amass_file(name if item.member else item.path, content)  # a text file is no take: say so first
            raise MocapError(name, "an AMASS file needs the SMPL-H model: pass --smplh PATH")
        source = read_amass(name if item.member else item.path, rest_joints, fps=options.fps, content=content)
    else:
        raise MocapError(name, f"unsupported file type {suffix!r}")
    return source, detect_mapping(source, mappings)


def read_any(path: Path | MotionItem, options: ReaderOptions, rest_joints: np.ndarray | None = None) -> SourceMotion:
    """Read one motion file of any supported format into a SourceMotion (metres)."""
    return read_source(path, options, rest_joints)[0]


def convert_file(
    path: Path | MotionItem, options: ReaderOptions, rest_joints=None, mappings: list[SkeletonMapping] = ()
) -> Motion22:
    """One file (or zip member) -> a 60 fps Motion22 on its own (per-sequence) skeleton."""
    source, mapping = read_source(path, options, rest_joints, mappings)
    motion = drop_synthetic_tpose(retarget(source, mapping))
    motion = resample(motion)
    if motion.num_frames < 2:
        raise MocapError(source.source_path, f"only {motion.num_frames} frame(s) at 60 fps; need at least 2")
    check_values(motion, source.source_path)
    return motion


def check_values(motion: Motion22, name: str) -> None:
    """Refuse a converted take holding a non-finite value or a root beyond ``MAX_ROOT_DISTANCE_M``."""
    for key, array in (("rotations", motion.local_rotations), ("root translation", motion.root_translation),
                       ("offsets", motion.offsets)):
        if not np.isfinite(array).all():
            raise MocapError(name, f"the converted take has non-finite {key}")
    reach = float(np.abs(motion.root_translation).max())
    if reach > MAX_ROOT_DISTANCE_M:
        raise MocapError(name, f"the root travels {reach:.4g} m from the origin (more than {MAX_ROOT_DISTANCE_M:g} m): not a capture")



"""``data prepare``: every clip under the sources -> a cache of 22-joint takes at 60 fps.

Layout of a cache folder::

    manifest.json        one entry per source file: take id, source file, fps, frames,
                         minutes, split, skeleton mapping, fingerprint (or its error)
    sequences/<id>.npz   local_rot6d (T, 22, 6), root_translation (T, 3), offsets (22, 3)
    skeleton.npz         offsets (22, 3): the canonical skeleton (mean over training takes)
    stats.npz            mean, std (132,): target normalisation from the training split

Every file is written to a temporary name and renamed into place, so an interruption
or a bad input never leaves a half-written entry. Unchanged inputs (same size, mtime
and converter version) are skipped on the next run.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import torch

from ..geometry import MOTION_DIM, matrix_to_rot6d
from ..threads import torch_threads
from .motion import MocapError, Motion22
from .resample import joint_jumps, drop_synthetic_tpose, resample
from .retarget import SkeletonMapping, detect_mapping, load_mapping, retarget
from .splits import EXCLUDED, SIDES, SplitSpec, assign_sides

#: Bump when the conversion changes, so old cache entries are rebuilt.
CONVERTER_VERSION = 4
MOTION_SUFFIXES = (".bvh", ".amc", ".npz")
#: Normalisation floor: a 6D component with a smaller spread is treated as constant
#: (CMU ASF knees have one dof, so parts of their 6D never move).
STD_FLOOR = 1e-2


@dataclass
class TakeEntry:
    take: str
    source_file: str
    split: str
    fingerprint: str
    file: str = ""  # cache-relative npz path; empty when conversion failed or excluded
    mapping: str = ""
    source_fps: float = 0.0
    frames: int = 0  # at 60 fps
    minutes: float = 0.0
    error: str = ""
    note: str = ""
    max_jump_deg: float = 0.0  # largest joint rotation change between two frames: flags broken files


@dataclass
class PrepareReport:
    entries: list[TakeEntry] = field(default_factory=list)
    converted: int = 0
    reused: int = 0

    @property
    def failed(self) -> list[TakeEntry]:
        return [e for e in self.entries if e.error]

    @property
    def usable(self) -> list[TakeEntry]:
        return [e for e in self.entries if e.file and e.split in SIDES]


@dataclass
class ReaderOptions:
    """How to read files: rate override, SMPL-H model for AMASS, extra skeleton mappings."""

    fps: float | None = None
    smplh_model: str | None = None
    mappings: list[str] = field(default_factory=list)


def discover(sources: Iterable[Path]) -> list[tuple[Path, Path]]:
    """(source root, file) for every motion file under the sources, sorted."""
    found = []
    for root in sources:
        root = Path(root)
        if not root.exists():
            raise FileNotFoundError(f"source folder {root} does not exist")
        for path in sorted(root.rglob("*")):
            if path.suffix.lower() in MOTION_SUFFIXES and path.is_file():
                found.append((root, path))
    return found


def take_id(root: Path, path: Path) -> str:
    return path.relative_to(root).with_suffix("").as_posix()


def read_any(path: Path, options: ReaderOptions, rest_joints: np.ndarray | None = None):
    """Read one motion file of any supported format into a SourceMotion."""
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        from .bvh import read_bvh

        return read_bvh(path, fps=options.fps)
    if suffix == ".amc":
        from .asfamc import read_amc

        return read_amc(path, None, fps=options.fps)
    if suffix == ".npz":
        from .amass import read_amass

        if rest_joints is None:
            raise MocapError(str(path), "an AMASS file needs the SMPL-H model: pass --smplh PATH")
        return read_amass(path, rest_joints, fps=options.fps)
    raise MocapError(str(path), f"unsupported file type {suffix!r}")


def convert_file(path: Path, options: ReaderOptions, rest_joints=None, mappings: list[SkeletonMapping] = ()) -> Motion22:
    """One file -> a 60 fps Motion22 on its own (per-sequence) skeleton."""
    source = read_any(path, options, rest_joints)
    # A caller that passes only ``options`` still gets its user mappings.
    mappings = list(mappings) or [load_mapping(m) for m in options.mappings]
    mapping = detect_mapping(source, mappings)
    motion = drop_synthetic_tpose(retarget(source, mapping))
    motion = resample(motion)
    if motion.num_frames < 2:
        raise MocapError(str(path), f"only {motion.num_frames} frame(s) at 60 fps; need at least 2")
    return motion


def _fingerprint(path: Path, options: ReaderOptions) -> str:
    parts = [str(CONVERTER_VERSION), str(options.fps), str(sorted(options.mappings))]
    files = [path]
    if path.suffix.lower() == ".amc":
        files += sorted(path.parent.glob("*.asf"))
    if path.suffix.lower() == ".npz" and options.smplh_model:
        files.append(Path(options.smplh_model))  # the rest joints come from the model
    for f in files:
        st = f.stat()
        parts.append(f"{f.name}:{st.st_size}:{st.st_mtime_ns}")
    # An edited mapping YAML changes the conversion: hash its content (mtimes can tie).
    for m in sorted(options.mappings):
        if Path(m).is_file():
            parts.append(hashlib.sha1(Path(m).read_bytes()).hexdigest())
    return hashlib.sha1("|".join(parts).encode()).hexdigest()[:16]


def atomic_write(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` then rename over ``path``; no partial file on failure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _save_npz(path: Path, **arrays) -> None:
    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, write)


def prepare(
    sources: list[Path],
    out: Path,
    split: SplitSpec,
    options: ReaderOptions | None = None,
    progress: bool = True,
) -> PrepareReport:
    """Convert every clip under ``sources`` into the cache at ``out``; see module doc."""
    options = options or ReaderOptions()
    out = Path(out)
    # Conversion is many small tensor ops: one thread is as fast on an idle machine and
    # up to 10x faster on a busy one (measured), so prepare runs single-threaded.
    with torch_threads(1):
        return _prepare(sources, out, split, options, progress)


def _prepare(sources: list[Path], out: Path, split: SplitSpec, options: ReaderOptions, progress: bool) -> PrepareReport:
    old = {e["take"]: e for e in load_manifest(out).get("takes", [])} if (out / "manifest.json").exists() else {}
    files = discover(sources)
    ids = [take_id(root, path) for root, path in files]
    if len(set(ids)) != len(ids):
        dupes = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"take ids collide across sources: {dupes[:5]}")
    sides = assign_sides(split, ids)
    rest_joints = None
    if options.smplh_model and any(p.suffix.lower() == ".npz" for _, p in files):
        from .amass import read_smplh_rest_joints

        rest_joints = read_smplh_rest_joints(options.smplh_model)
    mappings = [load_mapping(m) for m in options.mappings]

    report = PrepareReport()
    iterator = zip(ids, files)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(list(iterator), desc="prepare", unit="file")
    for tid, (root, path) in iterator:
        side = sides[tid]
        fingerprint = _fingerprint(path, options)
        entry = TakeEntry(take=tid, source_file=str(path.resolve()), split=side, fingerprint=fingerprint)
        if side == EXCLUDED:
            entry.note = split.exclude.get(tid, "not in the split")
            report.entries.append(entry)
            continue
        previous = old.get(tid)
        if previous and previous.get("fingerprint") == fingerprint and previous.get("file") and (out / previous["file"]).exists():
            kept = TakeEntry(**{k: previous[k] for k in TakeEntry.__dataclass_fields__ if k in previous})
            kept.split = side
            report.entries.append(kept)
            report.reused += 1
            continue
        try:
            motion = convert_file(path, options, rest_joints, mappings)
        except MocapError as err:
            entry.error = str(err)
            report.entries.append(entry)
            continue
        rel = f"sequences/{tid.replace('/', '__')}.npz"
        rot6d = matrix_to_rot6d(torch.from_numpy(motion.local_rotations)).numpy().astype(np.float32)
        _save_npz(out / rel, local_rot6d=rot6d, root_translation=motion.root_translation.astype(np.float32),
                  offsets=motion.offsets.astype(np.float32), fps=np.float32(motion.fps))
        entry.file = rel
        entry.mapping = motion.meta.get("mapping", "")
        entry.source_fps = float(motion.meta.get("source_fps", motion.fps))
        entry.frames = motion.num_frames
        entry.minutes = motion.num_frames / motion.fps / 60.0
        entry.max_jump_deg = round(float(joint_jumps(motion.local_rotations).max()), 1)
        if motion.meta.get("dropped_lead_in_frames"):
            entry.note = f"dropped {motion.meta['dropped_lead_in_frames']} synthetic lead-in frame(s)"
        report.entries.append(entry)
        report.converted += 1

    _write_dataset_files(out, report, split)
    return report


def _write_dataset_files(out: Path, report: PrepareReport, split: SplitSpec) -> None:
    train = [e for e in report.usable if e.split == "train"]
    if train:
        offsets, frames = [], []
        for e in train:
            with np.load(out / e.file) as z:
                offsets.append(z["offsets"].astype(np.float64))
                frames.append(z["local_rot6d"][1:].reshape(-1, MOTION_DIM).astype(np.float64))
        # The canonical skeleton: one body for ground truth and prediction alike (protocol).
        _save_npz(out / "skeleton.npz", offsets=np.mean(offsets, axis=0).astype(np.float32))
        data = np.concatenate(frames)
        std = np.maximum(data.std(axis=0), STD_FLOOR)
        _save_npz(out / "stats.npz", mean=data.mean(axis=0).astype(np.float32), std=std.astype(np.float32))
    manifest = {
        "version": CONVERTER_VERSION,
        "split": split.name,
        "takes": [asdict(e) for e in report.entries],
    }
    atomic_write(out / "manifest.json", lambda tmp: Path(tmp).write_text(json.dumps(manifest, indent=1)))


def load_manifest(cache: Path) -> dict:
    path = Path(cache) / "manifest.json"
    if not path.exists():
        raise FileNotFoundError(f"no dataset cache at {cache} (run `python -m had_lightning data prepare`)")
    return json.loads(path.read_text())


def summary_rows(manifest: dict) -> list[dict]:
    """Sequences and minutes per source skeleton and split, plus totals."""
    table: dict[tuple[str, str], list[float]] = {}
    for e in manifest["takes"]:
        if not e.get("file") or e["split"] not in SIDES:
            continue
        key = (e.get("mapping") or "?", e["split"])
        cell = table.setdefault(key, [0, 0.0])
        cell[0] += 1
        cell[1] += e["minutes"]
    rows = []
    for source in sorted({k[0] for k in table}):
        row = {"source": source}
        for side in SIDES:
            n, m = table.get((source, side), [0, 0.0])
            row[side] = (n, m)
        rows.append(row)
    total = {"source": "all"}
    for side in SIDES:
        total[side] = (sum(r[side][0] for r in rows), sum(r[side][1] for r in rows))
    rows.append(total)
    return rows


def format_summary(manifest: dict) -> str:
    rows = summary_rows(manifest)
    minutes = sum(rows[-1][s][1] for s in SIDES) or 1.0
    lines = ["| source | train | val | test | total |", "|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[s][0]} seq, {r[s][1]:.2f} min" for s in SIDES]
        n = sum(r[s][0] for s in SIDES)
        m = sum(r[s][1] for s in SIDES)
        lines.append(f"| {r['source']} | " + " | ".join(cells) + f" | {n} seq, {m:.2f} min |")
    share = " / ".join(f"{s} {100 * rows[-1][s][1] / minutes:.0f}%" for s in SIDES)
    lines.append(f"\nsplit by minutes: {share}")
    excluded = [e for e in manifest["takes"] if e["split"] == EXCLUDED]
    failed = [e for e in manifest["takes"] if e.get("error")]
    if excluded:
        lines.append(f"excluded: {len(excluded)} (" + "; ".join(f"{e['take']}: {e.get('note', '')}" for e in excluded[:5]) + ")")
    if failed:
        lines.append(f"failed: {len(failed)}")
        lines += [f"  {e['error']}" for e in failed]
    return "\n".join(lines)

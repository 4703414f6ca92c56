"""``data prepare``: every clip under the sources -> a cache of 22-joint takes at 60 fps.

Layout of a cache folder::

    manifest.json        one entry per source file: take id, source file, fps, frames,
                         minutes, split, skeleton mapping, fingerprint, the take file's
                         checksum (or its error)
    sequences/<id>.npz   local_rot6d (T, 22, 6), root_translation (T, 3), offsets (22, 3)
    skeleton.npz         offsets (22, 3): the canonical skeleton (mean over training takes)
    stats.npz            mean, std (132,): target normalisation from the training split

Sources are folders or zip archives (``sources.py``; members are read in place). Every
file is written to a temporary name and renamed into place, so an interruption or a bad
input never leaves a half-written entry, and no value that is not finite is written.
Unchanged inputs (a file's size and mtime, a zip member's size and CRC-32, the reader
options and the converter version) are skipped on the next run, as long as their take
file still matches its checksum (``integrity``): a missing or corrupt take is converted
again, and so is nothing else. A run that is killed keeps the takes it finished (the
journal of ``integrity``) and the next run reuses them; SIGTERM/SIGINT stop it cleanly.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path, PurePosixPath
from typing import Callable

import numpy as np
import torch

from ..geometry import MOTION_DIM, matrix_to_rot6d
from ..threads import torch_threads
from ..stops import clean_stops
from .convert import ReaderOptions, check_values, convert_file, read_any, read_source  # noqa: F401 (re-exported)
from .motion import MocapError, Motion22
from .integrity import Journal, entry_intact, file_checksum, load_arrays, read_journal
from .resample import joint_jumps
from .infer_mapping import INFERRED_NAME
from .mapping import load_mapping
from .sources import MOTION_SUFFIXES, MotionItem, SourceError, content_hash, discover  # noqa: F401 (re-exported)
from .splits import EXCLUDED, SIDES, SplitSpec, assign_sides, check_split_matches
from .summary import format_summary, summary_rows  # noqa: F401 (re-exported)
from .units import check_unit

#: Bump when the conversion changes, so old cache entries are rebuilt.
CONVERTER_VERSION = 6
#: Normalisation floor: a 6D component with a smaller spread is treated as constant
#: (CMU ASF knees have one dof, so parts of their 6D never move).
STD_FLOOR = 1e-2
#: ``prepare`` converts in this many processes at most (the conversion is CPU-bound).
MAX_WORKERS = 2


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
    source: str = ""  # the first folder of the take id (cmu, bandai2): ``data info`` sums minutes by it
    checksum: str = ""  # SHA-1 of the take file (``integrity``): reading it checks it


@dataclass
class PrepareReport:
    entries: list[TakeEntry] = field(default_factory=list)
    converted: int = 0
    reused: int = 0
    notes: list[str] = field(default_factory=list)  # one line each: mixed frame rates in a zip
    left_out: dict[str, int] = field(default_factory=dict)  # folder -> takes the split's ``folders: none`` skips

    @property
    def failed(self) -> list[TakeEntry]:
        return [e for e in self.entries if e.error]

    @property
    def usable(self) -> list[TakeEntry]:
        return [e for e in self.entries if e.file and e.split in SIDES]


def _fingerprint(item: MotionItem, options: ReaderOptions) -> str:
    parts = [str(CONVERTER_VERSION), str(options.fps), options.unit, str(sorted(options.mappings)), item.identity()]
    if item.suffix == ".amc":
        if item.member:
            asf = item.sibling(PurePosixPath(item.member).stem.split("_")[0] + ".asf")
            parts.append(asf.identity() if asf else "no-asf")
        else:
            parts += [MotionItem(take="", path=f).identity() for f in sorted(item.path.parent.glob("*.asf"))]
    if item.suffix == ".npz" and options.smplh_model and Path(options.smplh_model).is_file():
        parts.append(MotionItem(take="", path=Path(options.smplh_model)).identity())  # the rest joints
    # An edited mapping YAML changes the conversion: hash its content (mtimes can tie).
    for m in sorted(options.mappings):
        if Path(m).is_file():
            parts.append(content_hash(Path(m)))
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


def _save_npz(path: Path, **arrays) -> str:
    """Write the arrays atomically; returns the file's checksum."""
    digest = []

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        digest.append(file_checksum(Path(tmp)))

    atomic_write(path, write)
    return digest[0]


def prepare(
    sources: list[Path],
    out: Path,
    split: SplitSpec,
    options: ReaderOptions | None = None,
    progress: bool = True,
    workers: int = 1,
) -> PrepareReport:
    """Convert every clip under ``sources`` into the cache at ``out``; see module doc.

    Raises ``SourceError`` (one line) before any conversion when a source is missing or
    unreadable or ``out`` cannot be written; a bad file is skipped and listed instead.
    ``workers`` > 1 converts in that many processes (at most ``MAX_WORKERS``).
    """
    options = options or ReaderOptions()
    check_unit(options.unit)
    out = Path(out)
    # Conversion is many small tensor ops: one thread is as fast on an idle machine and
    # up to 10x faster on a busy one (measured), so prepare runs single-threaded.
    stopped = ("takes finished so far are kept and the next `data prepare` reuses them; nothing half-written "
               "is left")
    with torch_threads(1), clean_stops(stopped):
        return _prepare(sources, out, split, options, progress, max(1, min(int(workers), MAX_WORKERS)))


def check_writable(out: Path) -> None:
    """Create ``out`` and prove a file can be made in it; ``SourceError`` otherwise."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise SourceError(f"{out}: cannot write the cache folder ({error.strerror or error})") from error


def _prepare(sources: list[Path], out: Path, split: SplitSpec, options: ReaderOptions, progress: bool,
             workers: int) -> PrepareReport:
    try:
        old = {e["take"]: e for e in load_manifest(out)["takes"]} if (out / "manifest.json").exists() else {}
    except ValueError:
        old = {}  # an unreadable manifest: convert everything again and write a good one
    journal = read_journal(out)  # takes a killed run stored after the manifest it left
    old.update(journal)
    mappings = [load_mapping(m) for m in options.mappings]  # the options' faults first, then the sources'
    items = discover(sources)
    left_out = Counter(item.take.split("/", 1)[0] for item in items if split.leaves_out(item.take))
    items = [item for item in items if not split.leaves_out(item.take)]
    ids = [item.take for item in items]
    if len(set(ids)) != len(ids):
        counts = Counter(ids)
        raise SourceError(f"take ids collide across sources: {sorted(i for i, n in counts.items() if n > 1)[:5]}")
    sides = assign_sides(split, ids)
    split_notes = check_split_matches(split, ids, sides)  # refuses before anything is written
    rest_joints = None
    if options.smplh_model and any(item.suffix == ".npz" and sides[item.take] != EXCLUDED for item in items):
        from .amass import read_smplh_rest_joints

        rest_joints = read_smplh_rest_joints(options.smplh_model)
    check_writable(out)  # the last check before any conversion

    report = PrepareReport(notes=split_notes)
    todo: list[tuple[MotionItem, TakeEntry]] = []
    resumed, repaired = 0, []
    for item in items:
        side = sides[item.take]
        entry = TakeEntry(take=item.take, source_file=item.name if item.member else str(item.path.resolve()),
                          split=side, fingerprint="", source=item.take.split("/", 1)[0])
        report.entries.append(entry)
        if side == EXCLUDED:
            entry.note = split.exclude.get(item.take, "not in the split")
            continue
        entry.fingerprint = _fingerprint(item, options)
        previous = old.get(item.take)
        if previous and previous.get("fingerprint") == entry.fingerprint and previous.get("file"):
            if _still_good(out, previous):
                kept = TakeEntry(**{k: previous[k] for k in TakeEntry.__dataclass_fields__ if k in previous})
                kept.split, kept.source = side, entry.source
                report.entries[-1] = kept
                report.reused += 1
                resumed += item.take in journal
                continue
            repaired.append(item.take)
        todo.append((item, entry))
    if resumed:
        report.notes.append(f"reused {resumed} take(s) that an interrupted `data prepare` had finished")
    if repaired:
        report.notes.append(f"re-converted {len(repaired)} take(s) whose cached file was missing or corrupt "
                            f"({', '.join(repaired[:3])}{', ...' if len(repaired) > 3 else ''})")

    stored = Journal(out)
    try:
        for (item, entry), result in zip(todo, _convert_all([i for i, _ in todo], options, rest_joints, mappings,
                                                            workers, progress)):
            if isinstance(result, str):
                entry.error = result
                continue
            _store(out, entry, result)
            if entry.file:
                stored.add(asdict(entry))
            report.converted += 1
    finally:
        stored.close()
    report.notes += _frame_rate_notes(report.entries) + _inferred_mapping_notes(report.entries)
    report.left_out = dict(left_out)
    _write_dataset_files(out, report, split)
    stored.finish()
    return report


def _still_good(out: Path, previous: dict) -> bool:
    """Whether a reusable entry's file is intact; an entry from before checksums gets one if it reads."""
    if previous.get("checksum"):
        return entry_intact(out, previous)
    path = out / previous["file"]
    try:
        load_arrays(path, ("local_rot6d", "root_translation", "offsets"))
        previous["checksum"] = file_checksum(path)
    except (ValueError, OSError):
        return False
    return True


def _convert_all(items: list[MotionItem], options: ReaderOptions, rest_joints, mappings, workers: int, progress: bool):
    """Yield, in order, a Motion22 or the one-line error of each item (in ``workers`` processes)."""
    bar = None
    if progress and items:
        from tqdm import tqdm

        bar = tqdm(total=len(items), desc="prepare", unit="file", file=sys.stderr)
    if workers > 1 and len(items) >= 8 * workers:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init)
        try:
            results = pool.map(_convert_one, items, [options] * len(items), [rest_joints] * len(items),
                               [mappings] * len(items), chunksize=16)
            for result in results:
                if bar is not None:
                    bar.update()
                yield result
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)  # a stop does not wait for the remaining files
            raise
        pool.shutdown()
    else:
        for item in items:
            result = _convert_one(item, options, rest_joints, mappings)
            if bar is not None:
                bar.update()
            yield result
    if bar is not None:
        bar.close()


def _worker_init() -> None:
    torch.set_num_threads(1)


def _convert_one(item: MotionItem, options: ReaderOptions, rest_joints, mappings) -> Motion22 | str:
    try:
        return convert_file(item, options, rest_joints, mappings)
    except MocapError as err:
        return str(err)


def _store(out: Path, entry: TakeEntry, motion: Motion22) -> None:
    """Write one converted take (checked finite first) and fill its manifest entry."""
    rel = f"sequences/{entry.take.replace('/', '__')}.npz"
    rot6d = matrix_to_rot6d(torch.from_numpy(motion.local_rotations)).numpy().astype(np.float32)
    arrays = dict(local_rot6d=rot6d, root_translation=motion.root_translation.astype(np.float32),
                  offsets=motion.offsets.astype(np.float32), fps=np.float32(motion.fps))
    bad = [key for key, value in arrays.items() if not np.isfinite(value).all()]
    if bad:  # check_values saw float64; float32 can still overflow
        entry.error = f"{entry.source_file}: non-finite {', '.join(bad)} after conversion; not cached"
        return
    entry.checksum = _save_npz(out / rel, **arrays)
    entry.file = rel
    entry.mapping = motion.meta.get("mapping", "")
    entry.source_fps = float(motion.meta.get("source_fps", motion.fps))
    entry.frames = motion.num_frames
    entry.minutes = motion.num_frames / motion.fps / 60.0
    entry.max_jump_deg = round(float(joint_jumps(motion.local_rotations).max()), 1)
    if motion.meta.get("dropped_lead_in_frames"):
        entry.note = f"dropped {motion.meta['dropped_lead_in_frames']} synthetic lead-in frame(s)"


def _frame_rate_notes(entries: list[TakeEntry]) -> list[str]:
    """One line per zip whose members come at more than one frame rate."""
    rates: dict[str, Counter] = {}
    for e in entries:
        if e.file and ".zip:" in e.source_file:
            rates.setdefault(e.source_file.split(".zip:", 1)[0] + ".zip", Counter())[round(e.source_fps, 3)] += 1
    return [
        f"{archive}: members at mixed frame rates ({', '.join(f'{n} at {r:g} fps' for r, n in sorted(c.items()))}); "
        "each was resampled to 60 fps from its own header rate (pass --fps to override them all)"
        for archive, c in rates.items() if len(c) > 1
    ]


def _inferred_mapping_notes(entries: list[TakeEntry]) -> list[str]:
    """One line when takes were read with a mapping inferred from their joint names (``infer_mapping``)."""
    inferred = [e for e in entries if e.file and e.mapping == INFERRED_NAME]
    if not inferred:
        return []
    return [f"{len(inferred)} take(s) on a skeleton no mapping names (e.g. {inferred[0].source_file}) were read "
            f"with the mapping inferred from their joint names: check it with `data mapping FILE`"]


def _write_dataset_files(out: Path, report: PrepareReport, split: SplitSpec) -> None:
    train = [e for e in report.usable if e.split == "train"]
    if train:
        # Two passes over the takes (mean, then spread about it): memory stays one take's,
        # not the whole training set's (4 h of bandai2 + CMU is 0.7 GB in float64).
        offsets, total, count = [], np.zeros(MOTION_DIM), 0
        for frames in _training_frames(out, train, offsets):
            total += frames.sum(axis=0)
            count += len(frames)
        mean = total / count
        spread = np.zeros(MOTION_DIM)
        for frames in _training_frames(out, train):
            spread += ((frames - mean) ** 2).sum(axis=0)
        std = np.maximum(np.sqrt(spread / count), STD_FLOOR)
        # The canonical skeleton: one body for ground truth and prediction alike (protocol).
        _save_npz(out / "skeleton.npz", offsets=np.mean(offsets, axis=0).astype(np.float32))
        _save_npz(out / "stats.npz", mean=mean.astype(np.float32), std=std.astype(np.float32))
    manifest = {
        "version": CONVERTER_VERSION,
        "split": split.name,
        "left_out": report.left_out,
        "takes": [asdict(e) for e in report.entries],
    }
    atomic_write(out / "manifest.json", lambda tmp: Path(tmp).write_text(json.dumps(manifest, indent=1)))


def _training_frames(out: Path, train: list[TakeEntry], offsets: list | None = None):
    """Yield each training take's (T - 1, 132) float64 targets (and collect its offsets)."""
    for e in train:
        z = load_arrays(out / e.file, ("local_rot6d", "offsets"), what=f"the cached file of take {e.take}")
        if offsets is not None:
            offsets.append(z["offsets"].astype(np.float64))
        yield z["local_rot6d"][1:].reshape(-1, MOTION_DIM).astype(np.float64)


def load_manifest(cache: Path) -> dict:
    """The cache's manifest; ``FileNotFoundError`` if absent, ``ValueError`` (one line) if unreadable."""
    path = Path(cache) / "manifest.json"
    if not path.exists():
        raise FileNotFoundError(f"no dataset cache at {cache} (run `python -m had_lightning data prepare`)")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable manifest ({error}); run `data prepare` again") from error
    if not isinstance(manifest, dict) or not isinstance(manifest.get("takes"), list) or not all(
        isinstance(e, dict) and {"take", "split"} <= set(e) for e in manifest["takes"]
    ):
        raise ValueError(f"{path}: not a manifest of this project (no list of takes); run `data prepare` again")
    return manifest

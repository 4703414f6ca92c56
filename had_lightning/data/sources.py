"""Where motion files come from: folders, and zip archives read in place.

A source is a folder (every ``.bvh``/``.amc``/``.npz`` below it, and every ``.zip``
below it read as a folder of its own) or one ``.zip`` file. Zip members are read with
``zipfile`` into memory; nothing is extracted to disk.

Take ids are stable paths without the extension: a file's path relative to the source
folder (``cmu/bvh/daz/salsa/01``), and for a zip member the zip's folder relative to
the source followed by the member's path (``bandai2/data/dataset-2_walk_normal_001``
for ``bandai2/data.zip``). A zip given as the source itself takes the name of the
folder it sits in, so ``--source mocap`` and ``--source mocap/bandai2/data.zip`` give
the same ids.
"""

from __future__ import annotations

import functools
import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Iterable

MOTION_SUFFIXES = (".bvh", ".amc", ".npz")


class SourceError(ValueError):
    """A source that cannot be read at all (missing, a corrupt zip, no mocap): one line."""


@dataclass(frozen=True)
class MotionItem:
    """One motion file: on disk, or a ``member`` of the zip archive at ``path``."""

    take: str  # take id, see the module doc
    path: Path  # the file, or the zip archive
    member: str = ""  # the member's name in the archive; "" for a file on disk

    @property
    def name(self) -> str:
        """How messages name it: the file, or ``archive.zip:member``."""
        return f"{self.path}:{self.member}" if self.member else str(self.path)

    @property
    def suffix(self) -> str:
        return PurePosixPath(self.member).suffix.lower() if self.member else self.path.suffix.lower()

    def read_bytes(self) -> bytes:
        if not self.member:
            return self.path.read_bytes()
        return _open_zip(self.path).read(self.member)

    def sibling(self, name: str) -> "MotionItem | None":
        """The file (or member) ``name`` in this one's folder, if it exists (an AMC's ASF)."""
        if not self.member:
            other = self.path.with_name(name)
            return MotionItem(take="", path=other) if other.is_file() else None
        wanted = str(PurePosixPath(self.member).with_name(name))
        return MotionItem(take="", path=self.path, member=wanted) if wanted in _open_zip(self.path).NameToInfo else None

    def identity(self) -> str:
        """What the reuse fingerprint hashes: size and mtime on disk, size and CRC-32 in a zip."""
        if not self.member:
            st = self.path.stat()
            return f"{self.path.name}:{st.st_size}:{st.st_mtime_ns}"
        info = _open_zip(self.path).getinfo(self.member)
        return f"{self.member}:{info.file_size}:{info.CRC:08x}"


def discover(sources: Iterable[Path]) -> list[MotionItem]:
    """Every motion file under the sources, sorted by path within each source.

    Raises ``SourceError`` (one line) for a source that does not exist, a zip that is
    corrupt (given, or found in a folder), a zip given as the source that holds no motion
    files (one found in a folder is then skipped), and a folder with no motion file at all.
    """
    found: list[MotionItem] = []
    for root in sources:
        root = Path(root)
        if not root.exists():
            raise SourceError(f"{root}: source does not exist; pass --source FOLDER_OR_ZIP")
        if root.is_file():
            if root.suffix.lower() != ".zip":
                raise SourceError(f"{root}: a source is a folder or a .zip of motion files, not a single file")
            found += zip_members(root, root.parent.name)
            continue
        items: list[MotionItem] = []
        for path in sorted(root.rglob("*")):
            if not path.is_file():
                continue
            suffix = path.suffix.lower()
            if suffix in MOTION_SUFFIXES:
                items.append(MotionItem(take=path.relative_to(root).with_suffix("").as_posix(), path=path))
            elif suffix == ".zip":  # one without motion files (videos, docs) is not a source
                folder = path.parent.relative_to(root).as_posix()
                items += zip_members(path, "" if folder == "." else folder, required=False)
        if not items:
            raise SourceError(f"{root}: no motion files (.bvh, .amc, .npz, or a .zip of them) in the folder")
        found += items
    return found


def zip_members(archive: Path, prefix: str, required: bool = True) -> list[MotionItem]:
    """The motion members of a zip, as items with ids ``prefix/<member path>``.

    A zip that cannot be read is a ``SourceError``; so is one without motion members
    when ``required`` (the zip was given as the source), else it gives no items.
    """
    try:
        with zipfile.ZipFile(archive) as z:
            names = [info.filename for info in z.infolist() if not info.is_dir()]
            bad = z.testzip() if len(names) <= 64 else None  # CRC check of small archives only
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise SourceError(f"{archive}: not a readable zip archive ({error})") from error
    if bad is not None:
        raise SourceError(f"{archive}: corrupt zip archive (member {bad} fails its CRC check)")
    motions = sorted(n for n in names if PurePosixPath(n).suffix.lower() in MOTION_SUFFIXES and not _hidden(n))
    if not motions and not required:
        return []
    if not motions:
        raise SourceError(f"{archive}: the zip holds no motion files (.bvh, .amc, .npz) among its {len(names)} member(s)")
    stem = (prefix + "/") if prefix else ""
    return [MotionItem(take=stem + str(PurePosixPath(n).with_suffix("")), path=archive, member=n) for n in motions]


def _hidden(member: str) -> bool:
    """macOS resource forks (``__MACOSX/``, ``._name``) that zips made on a Mac carry."""
    parts = PurePosixPath(member).parts
    return parts[0] == "__MACOSX" or parts[-1].startswith("._")


def _open_zip(path: Path) -> zipfile.ZipFile:
    """One open archive per process and version of the file (its directory is read once, not per member)."""
    st = Path(path).stat()
    return _open_zip_version(Path(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=8)
def _open_zip_version(path: Path, mtime_ns: int, size: int) -> zipfile.ZipFile:
    return zipfile.ZipFile(path)


def content_hash(path: Path) -> str:
    return hashlib.sha1(path.read_bytes()).hexdigest()

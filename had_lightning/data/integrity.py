"""A cache that checks itself: per-take checksums, one-line faults, and a journal to resume from.

Every take file's SHA-1 is in its manifest entry (``checksum``). Reading a take
(:func:`load_cached`) checks it, so a file that was truncated, overwritten or deleted
after ``data prepare`` stops ``fit`` and ``test`` with one :class:`CacheError` line naming
the take and the repair (``data prepare`` again: it converts only the takes whose file is
missing or fails its checksum, and reuses the rest).

``prepare`` appends each take it has stored to a journal (:data:`JOURNAL`, one JSON line
a take) and removes the journal once the manifest is written: a run that was killed
leaves the takes it finished and the journal, and the next run reuses them.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

#: Takes stored by a ``prepare`` that has not finished (cache-relative; hidden).
JOURNAL = ".prepare-journal.jsonl"
#: What the one-line faults tell the user to run.
REPAIR = "run `python -m had_lightning data prepare` again with the same sources and split (it re-converts only such takes)"


class CacheError(ValueError):
    """A prepared cache whose file is missing or corrupt; ``str()`` is one line naming it and the fix."""


def checksum(data: bytes) -> str:
    """The hex SHA-1 of a take file's bytes (what the manifest's ``checksum`` holds)."""
    return hashlib.sha1(data).hexdigest()


def file_checksum(path: Path) -> str:
    return checksum(Path(path).read_bytes())


def load_cached(cache: Path, entry: dict, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Arrays ``keys`` of a manifest entry's take file, checked against its ``checksum``.

    Raises ``CacheError`` (one line) for a missing file, a checksum that does not match,
    or a file numpy cannot read (an entry from before checksums is only read).
    """
    cache = Path(cache)
    take, rel = entry.get("take", "?"), entry.get("file", "")
    path = cache / rel
    try:
        data = path.read_bytes()
    except OSError as error:
        why = "is missing" if isinstance(error, FileNotFoundError) else f"cannot be read ({error.strerror or error})"
        raise CacheError(f"{path}: the cached file of take {take} {why}; {REPAIR}") from None
    expected = entry.get("checksum")
    if expected and checksum(data) != expected:
        raise CacheError(f"{path}: the cached file of take {take} is corrupt (its checksum does not match the "
                         f"manifest's); {REPAIR}")
    return load_arrays(path, keys, data, f"the cached file of take {take}")


def load_arrays(path: Path, keys: tuple[str, ...], data: bytes | None = None, what: str = "a cache file"
                ) -> dict[str, np.ndarray]:
    """Arrays ``keys`` of an ``.npz`` (its bytes ``data``, or read from ``path``); ``CacheError`` if unreadable."""
    try:
        with np.load(io.BytesIO(data) if data is not None else path, allow_pickle=False) as z:
            return {key: z[key] for key in keys}
    except FileNotFoundError:
        raise CacheError(f"{path}: {what} is missing; {REPAIR}") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as error:
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise CacheError(f"{path}: {what} is corrupt ({detail}); {REPAIR}") from None


def entry_intact(cache: Path, entry: dict) -> bool:
    """Whether a manifest entry's file exists and matches its checksum (read whole: takes are small)."""
    rel, expected = entry.get("file"), entry.get("checksum")
    if not rel or not expected:
        return False
    try:
        return file_checksum(Path(cache) / rel) == expected
    except OSError:
        return False


def read_journal(cache: Path) -> dict[str, dict]:
    """Take id -> entry of the takes an unfinished ``prepare`` stored (a torn last line is skipped)."""
    path = Path(cache) / JOURNAL
    entries: dict[str, dict] = {}
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return entries
    for line in lines:
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(entry, dict) and isinstance(entry.get("take"), str):
            entries[entry["take"]] = entry
    return entries


class Journal:
    """Append-only record of the takes this ``prepare`` stored (opened on the first one)."""

    def __init__(self, cache: Path) -> None:
        self.path = Path(cache) / JOURNAL
        self._file = None

    def add(self, entry: dict) -> None:
        if self._file is None:
            self._file = open(self.path, "a", encoding="utf-8")
        self._file.write(json.dumps(entry) + "\n")
        self._file.flush()  # a killed process loses nothing the OS has

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def finish(self) -> None:
        """The manifest is written: the journal has nothing left to say."""
        self.close()
        self.path.unlink(missing_ok=True)

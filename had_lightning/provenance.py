"""Where a result came from: the command, the code's commit, the split's hash.

Every file of numbers the package writes (``test --out``'s ``scored_on.json``, ``compare``'s
JSON) carries ``record()``: the command line as typed, the git commit of the checkout it ran
in (with ``dirty`` when tracked files differ from it) and the package version, so a number
in a table can be traced to the code and the command that made it. Nothing here decides
whether two tables are "the same table" (``training.scored`` does that from what they
were scored on); a record only says how one was made.
"""

from __future__ import annotations

import hashlib
import shlex
import subprocess
import sys
from pathlib import Path

from .roots import CHECKOUT
from .version import __version__

#: The command line's arguments, set by ``cli.main`` (None: not run through the command line).
_COMMAND: list[str] | None = None


def set_command(arguments: list[str]) -> None:
    """Remember the ``python -m had_lightning`` arguments this process runs (``cli.main``)."""
    global _COMMAND
    _COMMAND = list(arguments)


def command_line(arguments: list[str] | None = None) -> str:
    """The command as a user would type it again: ``python -m had_lightning ARGS`` for the
    command line (``arguments``, default: what ``cli.main`` runs), else the Python program."""
    arguments = _COMMAND if arguments is None else arguments
    if arguments is not None:
        return shlex.join(["python", "-m", "had_lightning", *arguments])
    return shlex.join(["python", *sys.argv])


def git_commit(root: Path | None = CHECKOUT) -> dict[str, str | bool | None]:
    """{"commit": HEAD's sha or None outside a git checkout, "dirty": tracked files changed}."""
    if root is None or not (root / ".git").exists():
        return {"commit": None, "dirty": None}
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                             timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": sha or None, "dirty": bool(status.strip())}


def file_sha1(path: str | Path) -> str | None:
    """The file's sha1 (None when it does not exist)."""
    path = Path(path)
    return hashlib.sha1(path.read_bytes()).hexdigest() if path.is_file() else None


def sides_sha1(assignment: dict[str, str]) -> str:
    """A hash of {take: side}: two caches with the same hash hold the same split, whatever file made it."""
    digest = hashlib.sha1()
    for take in sorted(assignment):
        digest.update(f"{take}\t{assignment[take]}\n".encode())
    return digest.hexdigest()


def record(**extra) -> dict:
    """The command, the commit and the version, with ``extra`` items beside them."""
    return {"command": command_line(), **git_commit(), "version": __version__, **extra}

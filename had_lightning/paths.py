"""Where a config's paths point, in memory and as runs store them.

In memory every path is absolute. A relative path in a config file or override is relative
to the project root (``REPO_ROOT``), wherever the command runs from (``absolute``); one to a
shipped file the project does not hold (an installed wheel's ``configs/...``) is the
package's copy (``roots``). A run
stores its paths portably (``portable``): under the project, relative to it; under the
motion-capture root, as ``${mocap:}/...`` (an OmegaConf resolver: ``$HAD_MOCAP_ROOT``, by
default ``../shared/data/mocap`` beside the project). Reading a stored config resolves them
in this checkout (``localize``), and maps the absolute paths of another checkout or
machine (older checkpoints) into this one instead of using them as they are.
"""

from __future__ import annotations

import os

from omegaconf import OmegaConf

from .data.config import default_mocap_root
from .roots import REPO_ROOT, RESOURCE_ROOT, SHIPPED_FOLDERS

#: The config keys that hold paths (a str, an optional str or a list of str).
PATH_KEYS = ("run_dir", "data.sources", "data.cache_dir", "data.split", "data.smplh_model", "data.mappings",
             "train.branch_from")
#: How a stored config writes the motion-capture root (an OmegaConf resolver: ``${mocap:}/cmu``).
MOCAP_MARK = "${mocap:}"
#: Top-level project folders: a foreign path through one of them is mapped into this checkout.
PROJECT_FOLDERS = ("cache", "runs", "configs", "pretrained", "results", "sweeps")

OmegaConf.register_resolver("mocap", lambda: mocap_root(), replace=True)


def mocap_root() -> str:
    """The motion-capture root of this machine: ``$HAD_MOCAP_ROOT`` or ``../shared/data/mocap``."""
    return os.path.normpath(os.path.abspath(default_mocap_root()))


def _under(path: str, root: str) -> str | None:
    """``path`` relative to ``root`` (posix, "." for the root itself), or None if outside."""
    rel = os.path.relpath(path, root)
    return None if rel == ".." or rel.startswith(".." + os.sep) or os.path.isabs(rel) else rel.replace(os.sep, "/")


def absolute(path: str) -> str:
    """A path as the config holds it in memory: relative ones are relative to the project root,
    except a shipped file (``configs/...``, ``pretrained/...``) the project does not hold,
    which is the package's own copy (``roots.RESOURCE_ROOT``; the same folder in a checkout)."""
    path = os.path.expanduser(path)
    here = os.path.normpath(os.path.join(str(REPO_ROOT), path))
    if not os.path.isabs(path) and not os.path.exists(here) and path.split("/", 1)[0] in SHIPPED_FOLDERS:
        shipped = os.path.normpath(os.path.join(str(RESOURCE_ROOT), path))
        if os.path.exists(shipped):
            return shipped
    return here


def portable(path: str) -> str:
    """The stored form of ``path``: ``${mocap:}/...``, relative to the project (or to the
    package's shipped files, which ``absolute`` finds again), or absolute."""
    if path.startswith(MOCAP_MARK):
        return path
    path = absolute(path)
    for root, form in ((mocap_root(), lambda rel: MOCAP_MARK + ("" if rel == "." else "/" + rel)),
                       (str(REPO_ROOT), lambda rel: rel), (str(RESOURCE_ROOT), lambda rel: rel)):
        rel = _under(path, root)
        if rel is not None:
            return form(rel)
    return path


def _is_checkout(folder: str) -> bool:
    return os.path.isfile(os.path.join(folder, "had_lightning", "__init__.py")) and \
        os.path.isfile(os.path.join(folder, "pyproject.toml"))


def localize(path: str) -> str:
    """A stored path, resolved in this checkout.

    Relative paths are relative to the project root. An absolute path that is not under this
    checkout or this machine's mocap root is mapped when it names a place we know: the part
    after ``shared/data/mocap`` goes under the mocap root; a path inside another checkout
    (a folder holding ``had_lightning/`` and ``pyproject.toml``), or one that does not exist
    here and runs through a project folder (``cache/``, ``runs/``, ...), goes to the same
    place under this checkout. Anything else (the user's own data elsewhere) stays.
    """
    path = absolute(path)
    if _under(path, str(REPO_ROOT)) is not None or _under(path, mocap_root()) is not None:
        return path
    parts = path.split(os.sep)
    for i in range(len(parts) - 2):
        if parts[i:i + 3] == ["shared", "data", "mocap"]:
            return os.path.join(mocap_root(), *parts[i + 3:])
    parent = os.path.dirname(path)
    while parent != os.path.dirname(parent):
        if _is_checkout(parent):
            return os.path.normpath(os.path.join(str(REPO_ROOT), os.path.relpath(path, parent)))
        parent = os.path.dirname(parent)
    if not os.path.exists(path):
        for i, part in enumerate(parts):
            if part in PROJECT_FOLDERS:
                return absolute("/".join(parts[i:]))
    return path


def map_paths(tree: dict, fn) -> dict:
    """``tree`` (a plain config dict, changed in place) with ``fn`` applied to every PATH_KEYS value."""
    for key in PATH_KEYS:
        *parents, leaf = key.split(".")
        node = tree
        for name in parents:
            node = node.get(name) if isinstance(node, dict) else None
        if not isinstance(node, dict) or node.get(leaf) is None:
            continue
        value = node[leaf]
        node[leaf] = [fn(str(v)) for v in value] if isinstance(value, (list, tuple)) else fn(str(value))
    return tree

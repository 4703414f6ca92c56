"""Where the project and the package's shipped files are (stdlib only, so anything may import it).

Two roots. ``REPO_ROOT``, the project: relative config paths resolve there and ``runs/``,
``cache/`` are made there. ``RESOURCE_ROOT``: what the package ships beside its code
(``configs/``, ``pretrained/``, ``sweeps/``, ``examples/``). In a checkout (or an editable
install) both are the checkout. Installed from the wheel, the project is the working
directory and the shipped files are the wheel's copy under ``sys.prefix/share/had_lightning``
(``pyproject.toml`` ``[tool.setuptools.data-files]``).
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: The top-level folders the wheel carries beside the code.
SHIPPED_FOLDERS = ("configs", "pretrained", "sweeps", "examples")


def _checkout() -> Path | None:
    """The checkout the package runs from (its folder holds pyproject.toml and configs/), or None."""
    root = PACKAGE_DIR.parent
    return root if (root / "pyproject.toml").is_file() and (root / "configs").is_dir() else None


CHECKOUT = _checkout()
#: The project: relative config paths resolve here; runs/ and cache/ are made here.
REPO_ROOT = CHECKOUT or Path.cwd()
#: configs/, pretrained/, sweeps/, examples/: the checkout's, or the installed wheel's copy.
RESOURCE_ROOT = CHECKOUT or Path(sys.prefix) / "share" / "had_lightning"

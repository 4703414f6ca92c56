"""A view of a prepared cache that holds only some of its val/test takes.

For evaluations too slow for a whole split on this machine (Table 4's R = 1000): the
view shares the cache's sequences, skeleton and normalisation (symlink and copies) and
lists only the chosen takes on their sides; the rest of val and test is left out. The
training side is kept as it is (nothing here trains).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

EVAL_SIDES = ("val", "test")


def subset_cache(source: str | Path, out: str | Path, takes: list[str]) -> Path:
    """``out``: ``source`` with only ``takes`` left on the val/test sides. Idempotent."""
    source, out = Path(source).resolve(), Path(out)
    manifest = json.loads((source / "manifest.json").read_text())
    known = {e["take"]: e for e in manifest["takes"] if e.get("file")}
    missing = [t for t in takes if t not in known or known[t]["split"] not in EVAL_SIDES]
    if missing:
        raise ValueError(f"{source}: no val/test take(s) {missing}")
    for entry in manifest["takes"]:
        if entry["split"] in EVAL_SIDES and entry["take"] not in takes:
            entry["split"] = "excluded"
            entry["note"] = f"left out of this subset of {source}"
    manifest["subset_of"] = str(source)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("skeleton.npz", "stats.npz"):
        shutil.copyfile(source / name, out / name)
    link = out / "sequences"
    if not link.exists():
        link.symlink_to(source / "sequences", target_is_directory=True)
    # Written under a temporary name and renamed: workers may build the same view at once.
    fd, tmp = tempfile.mkstemp(dir=out, suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(manifest, f, indent=1)
    os.replace(tmp, out / "manifest.json")
    return out


def shortest_takes(cache: str | Path, per_side: int) -> list[str]:
    """The ``per_side`` shortest val and test takes of a cache (test fixtures)."""
    manifest = json.loads((Path(cache) / "manifest.json").read_text())
    out = []
    for side in EVAL_SIDES:
        entries = sorted((e for e in manifest["takes"] if e["split"] == side and e.get("file")),
                         key=lambda e: e["frames"])
        out += [e["take"] for e in entries[:per_side]]
    return out

"""Which take goes to train, val or test.

A split file (``configs/data/splits/*.yaml``) has any of:

* ``default``: the side of takes it does not list (``train``), or ``none`` to skip them;
* ``train`` / ``val`` / ``test``: lists of take ids (paths relative to the source
  folder, no extension);
* ``lists``: ``{train: [file, ...], test: [file, ...]}`` text files of AMASS paths, one
  per line (the AvatarPoser protocol-1 files);
* ``folders``: ``{train: [CMU, BioMotionLab_NTroje], test: [MPI_HDM05]}`` sides by the
  first folder of the id (the cross-dataset folds of Table 5);
* ``exclude``: ``{id: reason}`` takes never used;
* ``val_every``: k holds out every k-th training take (sorted by id) for validation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

SIDES = ("train", "val", "test")
EXCLUDED = "excluded"


@dataclass
class SplitSpec:
    default: str = "train"
    sides: dict[str, str] = field(default_factory=dict)  # take id -> side
    folders: dict[str, str] = field(default_factory=dict)  # first folder -> side
    exclude: dict[str, str] = field(default_factory=dict)  # take id -> reason
    val_every: int = 0
    name: str = ""

    def side(self, take_id: str) -> str:
        """'train', 'val', 'test' or 'excluded' for one take id."""
        if take_id in self.exclude:
            return EXCLUDED
        if take_id in self.sides:
            return self.sides[take_id]
        first = take_id.split("/", 1)[0]
        if first in self.folders:
            return self.folders[first]
        return EXCLUDED if self.default == "none" else self.default


def assign_sides(spec: SplitSpec, take_ids: list[str]) -> dict[str, str]:
    """Side of every take; with ``val_every: k`` every k-th training take (sorted) -> val."""
    sides = {take: spec.side(take) for take in take_ids}
    if spec.val_every:
        training = sorted(t for t, s in sides.items() if s == "train")
        for take in training[:: spec.val_every]:
            sides[take] = "val"
    return sides


def _strip(entry: str) -> str:
    entry = entry.strip()
    for suffix in (".npz", ".bvh", ".amc"):
        if entry.endswith(suffix):
            entry = entry[: -len(suffix)]
    return entry


def load_split(path: str | Path) -> SplitSpec:
    path = Path(path)
    data = yaml.safe_load(path.read_text()) or {}
    spec = SplitSpec(default=str(data.get("default", "train")), name=path.stem)
    if spec.default not in SIDES + ("none",):
        raise ValueError(f"{path}: default must be one of {SIDES + ('none',)}, not {spec.default!r}")
    for side in SIDES:
        for take in data.get(side, []) or []:
            spec.sides[_strip(str(take))] = side
    for side, files in (data.get("lists") or {}).items():
        for file in files:
            list_path = (path.parent / file) if not Path(file).is_absolute() else Path(file)
            for line in list_path.read_text().splitlines():
                if line.strip():
                    spec.sides[_strip(line)] = side
    spec.val_every = int(data.get("val_every", 0) or 0)
    for side, names in (data.get("folders") or {}).items():
        for name in names:
            spec.folders[str(name)] = side
    spec.exclude = {_strip(str(k)): str(v) for k, v in (data.get("exclude") or {}).items()}
    return spec

"""Which take goes to train, val or test.

A split file (``configs/data/splits/*.yaml``) has any of:

* ``default``: the side of takes it does not list (``train``), or ``none`` to skip them;
* ``train`` / ``val`` / ``test``: lists of take ids (paths relative to the source
  folder, no extension);
* ``lists``: ``{train: [file, ...], test: [file, ...]}`` text files of AMASS paths, one
  per line (the AvatarPoser protocol-1 files);
* ``folders``: ``{train: [CMU, BioMotionLab_NTroje], test: [MPI_HDM05]}`` sides by the
  first folder of the id (the cross-dataset folds of Table 5); ``none: [bandai2]`` leaves
  that folder's takes out (they are not read at all);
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
            side = self.folders[first]
            return EXCLUDED if side == "none" else side
        return EXCLUDED if self.default == "none" else self.default


    def leaves_out(self, take_id: str) -> bool:
        """True for a take of a folder the split names under ``folders: none``: not read, not listed."""
        return take_id not in self.sides and take_id not in self.exclude and self.folders.get(take_id.split("/", 1)[0]) == "none"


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


class SplitError(ValueError):
    """A split file that cannot be used; ``str()`` is one line naming the file and the fault."""


def load_split(path: str | Path) -> SplitSpec:
    """Read a split file (see the module doc); ``SplitError`` for a missing or malformed one."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise SplitError(f"{path}: cannot read the split file ({error.strerror or error})") from error
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise SplitError(f"{path}: not valid YAML{where}") from error
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise SplitError(f"{path}: a split file is a mapping (default/train/val/test/...), not a {type(data).__name__}")
    try:
        return _parse(data, path)
    except (TypeError, ValueError, AttributeError) as error:
        if isinstance(error, SplitError):
            raise
        raise SplitError(f"{path}: malformed split file ({error})") from error


_KEYS = {"default", *SIDES, "lists", "folders", "exclude", "val_every"}


def _parse(data: dict, path: Path) -> SplitSpec:
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise SplitError(f"{path}: unknown key(s) {unknown}; a split file has {sorted(_KEYS)}")
    spec = SplitSpec(default=str(data.get("default", "train")), name=path.stem)
    if spec.default not in SIDES + ("none",):
        raise SplitError(f"{path}: default must be one of {SIDES + ('none',)}, not {spec.default!r}")
    for side in SIDES:
        takes = data.get(side) or []
        if not isinstance(takes, list):
            raise SplitError(f"{path}: {side} must be a list of take ids")
        for take in takes:
            spec.sides[_strip(str(take))] = side
    for side, files in (data.get("lists") or {}).items():
        for file in files:
            list_path = (path.parent / file) if not Path(file).is_absolute() else Path(file)
            try:
                lines = list_path.read_text().splitlines()
            except OSError as error:
                raise SplitError(f"{path}: cannot read the list {list_path} ({error.strerror or error})") from error
            for line in lines:
                if line.strip():
                    spec.sides[_strip(line)] = side
    spec.val_every = int(data.get("val_every", 0) or 0)
    if spec.val_every < 0:
        raise SplitError(f"{path}: val_every must be >= 0, not {spec.val_every}")
    for side, names in (data.get("folders") or {}).items():
        if side not in SIDES + ("none",):
            raise SplitError(f"{path}: folders: {side!r} is not one of {SIDES + ('none',)}")
        for name in names:
            spec.folders[str(name)] = side
    spec.exclude = {_strip(str(k)): str(v) for k, v in (data.get("exclude") or {}).items()}
    return spec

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
    path: str = ""  # the split file ("" for one made in code, e.g. ``--all-split``)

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
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise SplitError(f"{path}: cannot read the split file ({error.strerror or error})") from error
    except UnicodeDecodeError as error:
        raise SplitError(f"{path}: not a text (YAML) split file: byte {error.start} is not UTF-8") from error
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
    spec = SplitSpec(default=str(data.get("default", "train")), name=path.stem, path=str(path))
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


#: How many unmatched ids an error or warning line shows.
SHOWN_IDS = 3


def check_split_matches(spec: SplitSpec, take_ids: list[str], sides: dict[str, str]) -> list[str]:
    """Refuse a split that does not fit the sources' takes; the warnings for one that partly does.

    ``SplitError`` (one line naming the file and a few ids) when the split lists take ids
    (or folders) and none is among ``take_ids``, or when a side it asks for (``val``,
    ``test``: by ids, folders, ``default`` or ``val_every``) gets no take in ``sides``.
    Returns one warning line when only some of the listed ids match.
    """
    where = spec.path or spec.name or "the split"
    present = set(take_ids)
    listed = sorted(set(spec.sides) | set(spec.exclude))
    unmatched = [t for t in listed if t not in present]
    folders = {f for f, side in spec.folders.items() if side != "none"}
    first_folders = {t.split("/", 1)[0] for t in take_ids}
    names_something = bool(listed or folders)
    matches_something = len(unmatched) < len(listed) or bool(folders & first_folders)
    if take_ids and names_something and not matches_something:
        if unmatched:
            what = f"none of its {len(listed)} take ids (e.g. {', '.join(unmatched[:SHOWN_IDS])})"
        else:
            what = f"none of its folders ({', '.join(sorted(folders)[:SHOWN_IDS])})"
        raise SplitError(f"{where}: {what} matches a take of the sources (their ids look like "
                         f"{', '.join(sorted(take_ids)[:2])}){_prefix_hint(unmatched, take_ids)}")
    counts = {side: sum(1 for s in sides.values() if s == side) for side in SIDES}
    for side in ("val", "test"):
        if _asks_for(spec, side) and counts[side] == 0 and take_ids:
            wanted = [t for t, s in spec.sides.items() if s == side]
            missing = [t for t in wanted if t not in present][:SHOWN_IDS]
            why = f"; its {side} ids are not among the sources (e.g. {', '.join(missing)})" if missing else ""
            raise SplitError(f"{where}: leaves {side} empty (train {counts['train']}, val {counts['val']}, "
                             f"test {counts['test']} takes){why}")
    if unmatched:
        return [f"{where}: {len(unmatched)} of its {len(listed)} listed take ids match no take of the sources "
                f"(e.g. {', '.join(unmatched[:SHOWN_IDS])}); those sides are smaller than the split intends"]
    return []


def _asks_for(spec: SplitSpec, side: str) -> bool:
    """Whether the split puts any take on ``side`` by its own words."""
    return (side in spec.sides.values() or side in spec.folders.values() or spec.default == side
            or (side == "val" and spec.val_every > 0))


def _prefix_hint(unmatched: list[str], take_ids: list[str]) -> str:
    """``; its ids start with 'cmu/': ...`` when the ids are the takes' under one more folder."""
    ids = set(take_ids)
    for listed in unmatched:
        parts = listed.split("/")
        for cut in range(1, len(parts)):
            if "/".join(parts[cut:]) in ids:
                prefix = "/".join(parts[:cut])
                return (f"; its ids start with '{prefix}/': give --source the folder that holds {prefix}/, "
                        "not the folder itself")
    return ""

"""What a ``metrics.json`` was scored on, so that ``test --out`` replaces a table only on purpose.

``test --out FOLDER`` writes ``scored_on.json`` beside ``metrics.json`` (a sidecar:
``metrics.json`` stays ``{method: {metric: value}}`` for every reader of it): the
checkpoint's weights (a hash), the cache (portable path), the split, its takes, the rows
and the sampler settings, and a ``record`` of how it was made (the command, the
commit, the checkpoint's step, each row's sampling plan, the split's hashes). A folder that already holds a table of something else (another
checkpoint, cache, split, take set, method set or sampler setting) is refused without
``--force``; the same table scored again (e.g. after a code fix) is not "something else".

An older table without the sidecar is read from what ``test`` wrote then: ``metrics.md``'s
first line ("8 test takes of cache/bundled") and ``metrics.json``'s rows, its sampler the
checkpoint's own (shipped tables were made without overrides); its checkpoint is unknown.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from ..config import ConfigError
from ..diffusion import SamplerConfig

SIDECAR = "scored_on.json"
_HEADER = re.compile(r"^(\d+) (\S+) takes of (.+)$")


def weights_stamp(state_dict: dict[str, torch.Tensor]) -> str:
    """A short hash of a state dict's tensors (the same as ``sweeps.objective.checkpoint_stamp``)."""
    digest = hashlib.sha1()
    for key in sorted(state_dict):
        digest.update(key.encode())
        digest.update(state_dict[key].detach().cpu().contiguous().view(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()[:12]


@dataclass(frozen=True)
class ScoredOn:
    checkpoint: str | None  # weights_stamp; None: unknown (an older table)
    cache: str  # portable path of the scored folder
    split: str
    takes: list[str] | int  # the take ids, or only their count (an older table)
    rows: list[str]  # metrics.json's keys, in order
    sampler: dict  # the effective sampler config
    eval_seed: int | None
    # How the table was made (provenance.record: command, commit, version; the checkpoint's
    # file, step and epoch; each row's sampling plan; the split's hashes). Not compared:
    # the same table scored again by another command or commit is still the same table.
    record: dict | None = None
    shift_m: float = 0.0  # eval.shift_m: each take moved this far across the room (0: the protocol)

    def write(self, folder: Path) -> None:
        (folder / SIDECAR).write_text(json.dumps(asdict(self), indent=1, allow_nan=False) + "\n")

    @classmethod
    def read(cls, folder: Path, own_sampler: dict, own_seed: int) -> ScoredOn | None:
        """What ``folder``'s table was scored on; None when it has no metrics.json. ValueError
        when it has one that cannot be told apart (no sidecar, no readable metrics.md)."""
        metrics = folder / "metrics.json"
        if not metrics.exists():
            return None
        sidecar = folder / SIDECAR
        if sidecar.exists():
            try:
                return cls(**json.loads(sidecar.read_text()))
            except (ValueError, TypeError) as err:
                raise ValueError(f"{sidecar} is unreadable ({err})") from None
        md = folder / "metrics.md"
        header = md.read_text().splitlines()[0].strip() if md.is_file() and md.stat().st_size else ""
        match = _HEADER.match(header)
        try:
            rows = list(json.loads(metrics.read_text()))
        except ValueError:
            rows = None
        if match is None or rows is None:
            raise ValueError(f"{metrics} is there, but not what it was scored on (no {SIDECAR}, "
                             "no metrics.md saying which takes)")
        count, split, cache = match.groups()
        return cls(None, cache, split, int(count), rows, own_sampler, own_seed)

    def differences(self, new: ScoredOn) -> list[str]:
        """In words, what ``new`` was scored on that this table was not (empty: the same table)."""
        out = []
        if self.checkpoint is not None and new.checkpoint is not None and self.checkpoint != new.checkpoint:
            out.append(f"another checkpoint (weights {new.checkpoint}, the table's {self.checkpoint})")
        if self.cache != new.cache:
            out.append(f"another cache ({new.cache}, the table's {self.cache})")
        if self.split != new.split:
            out.append(f"another split ({new.split}, the table's {self.split})")
        if isinstance(self.takes, list) and isinstance(new.takes, list):
            if self.takes != new.takes:
                out.append(f"other takes ({len(new.takes)}, the table's {len(self.takes)}, "
                           f"{len(set(new.takes) ^ set(self.takes))} not in both)")
        elif _count(self.takes) != _count(new.takes):
            out.append(f"other takes ({_count(new.takes)}, the table's {_count(self.takes)})")
        if self.rows != new.rows:
            out.append(f"other rows ({', '.join(new.rows)}; the table's {', '.join(self.rows)})")
        # A key a table's sampler lacks was added later (sampler.samples, .noise_scale): it meant the default.
        defaults = asdict(SamplerConfig())
        old, now = ({k: d.get(k, defaults.get(k)) for k in set(self.sampler) | set(new.sampler)}
                    for d in (self.sampler, new.sampler))
        changed = sorted(k for k in old if old[k] != now[k])
        if changed:
            out.append("other sampler settings (" + ", ".join(
                f"sampler.{k}={now[k]}, the table's {old[k]}" for k in changed) + ")")
        if self.eval_seed != new.eval_seed:
            out.append(f"another eval.seed ({new.eval_seed}, the table's {self.eval_seed})")
        if self.shift_m != new.shift_m:
            out.append(f"another eval.shift_m ({new.shift_m}, the table's {self.shift_m})")
        return out


def _count(takes: list[str] | int) -> int:
    return takes if isinstance(takes, int) else len(takes)


def check_same_table(out: Path, scored: ScoredOn, own: dict) -> None:
    """One ConfigError line when ``out`` holds a table of something other than ``scored``."""
    try:
        previous = ScoredOn.read(out, own["sampler"], own["eval"]["seed"])
    except ValueError as err:
        raise ConfigError(f"--out {out}: {err}; pass --force to replace it") from None
    differences = previous.differences(scored) if previous is not None else []
    if differences:
        raise ConfigError(f"--out {out} holds a table of something else: this one is of {'; '.join(differences)} "
                          "(pass --force to replace it, or pick another --out)")

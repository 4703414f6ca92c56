"""A take's motion type, for rows per motion (issue 22 §2: where the error on new motion comes from).

The first rule that matches names it, prefixed by the take's source:

* Bandai-Namco's clips (``dataset-2_<content>_<style>_<nnn>``, their file names): the content,
  e.g. ``bandai2: raise-up-both-hands``;
* any other take: the folder it sits in (``cmu/bvh/daz/salsa/05`` -> ``cmu: salsa``;
  ``cmu/asfamc/01/01_14`` -> ``cmu: 01``, a CMU subject), which is how most studios file
  their takes; a take with no folder is its source's.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from .paired import group_takes, source_of

#: Bandai-Namco's clip names: dataset-<n>_<content>_<style>_<take number>.
BANDAI_CLIP = re.compile(r"^dataset-\d+_(?P<content>.+)_(?P<style>[^_]+)_\d+$")


def motion_type(take: str, sources: Mapping[str, str] | None = None) -> str:
    """``"<source>: <motion>"`` of a take id (module doc)."""
    source = source_of(take, sources)
    parts = take.split("/")
    if match := BANDAI_CLIP.match(parts[-1]):
        return f"{source}: {match['content']}"
    return f"{source}: {parts[-2]}" if len(parts) > 2 else source


def by_motion(takes: Sequence[str], sources: Mapping[str, str] | None = None) -> dict[str, list[str]]:
    """{motion type: its takes}, sorted by name."""
    return dict(sorted(group_takes(takes, lambda take: motion_type(take, sources)).items()))

"""``eval.takes``: ``test`` scores only the takes whose id a regular expression finds.

A part of a split (one motion type, one subject) is a table of its own: the takes it scored
are the ones the pattern finds, its record lists them, and a pattern that finds none or is
no regular expression is one ``error:`` line.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from had_lightning.cli import main as cli_main
from had_lightning.sweeps.subset import shortest_takes, subset_cache

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py

SHIPPED = Path(__file__).resolve().parents[1] / "pretrained" / "had_cmu"


@pytest.fixture(scope="module")
def two_takes(prepared_cache, tmp_path_factory) -> tuple[Path, list[str]]:
    """A cache of the 2 shortest test takes (and 2 val takes)."""
    takes = shortest_takes(prepared_cache, 2)
    return subset_cache(prepared_cache, tmp_path_factory.mktemp("two_takes"), takes), takes[2:]


def test_only_the_takes_the_pattern_finds_are_scored_and_recorded(two_takes, tmp_path, capsys):
    cache, (first, second) = two_takes
    ckpt = str(SHIPPED / "checkpoints" / "best.ckpt")
    out = tmp_path / "part"
    pattern = re.escape(first.rsplit("/", 1)[-1]) + "$"
    assert cli_main(["test", "--ckpt", ckpt, "--cache", str(cache), "--method", "han_ap", "--out", str(out),
                     f"eval.takes={pattern}"]) == 0
    per_take = json.loads((out / "per_take.json").read_text())
    assert set(per_take["methods"]["han_ap"]) == {first} != {second}
    assert json.loads((out / "scored_on.json").read_text())["takes"] == [first]
    assert (out / "metrics.md").read_text().startswith("1 test takes")
    capsys.readouterr()
    assert cli_main(["test", "--ckpt", ckpt, "--cache", str(cache), "--method", "han_ap",
                     "eval.takes=no_such_take"]) == 2
    assert "finds none" in capsys.readouterr().err
    assert cli_main(["test", "--ckpt", ckpt, "--cache", str(cache), "--method", "han_ap", "eval.takes=(unclosed"]) == 2
    assert "eval.takes" in capsys.readouterr().err

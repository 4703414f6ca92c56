"""Fixtures shared by the whole suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from had_lightning.threads import torch_threads

REPO_ROOT = Path(__file__).resolve().parents[1]
#: Where the CMU data lives unless ``HAD_MOCAP_ROOT`` says otherwise (never inside the repo).
DEFAULT_MOCAP_ROOT = REPO_ROOT.parent / "shared" / "data" / "mocap"
BUNDLED_SPLIT = REPO_ROOT / "configs" / "data" / "splits" / "bundled.yaml"


@pytest.fixture
def one_thread():
    """The test body on one torch thread (steady timings; the same float sums in every process)."""
    with torch_threads(1):
        yield


@pytest.fixture(scope="session")
def mocap_root() -> Path:
    """The real motion-capture folder (``cmu/bvh/...``, ``cmu/asfamc/...``).

    It fails rather than skips when the folder is missing: the bundled data is the
    default input of every test and CI has it, so a missing folder is a broken setup,
    not an optional feature.
    """
    root = Path(os.environ.get("HAD_MOCAP_ROOT", DEFAULT_MOCAP_ROOT))
    if not (root / "cmu").is_dir():
        pytest.fail(
            f"no mocap data at {root}: the suite needs the bundled CMU data "
            "(../shared/data/mocap beside the repo, or set HAD_MOCAP_ROOT)",
            pytrace=False,
        )
    return root


@pytest.fixture(scope="session")
def prepared_cache(tmp_path_factory: pytest.TempPathFactory, mocap_root: Path) -> Path:
    """The bundled data prepared once per session with the bundled split (read-only for tests).

    Returns the cache folder (``manifest.json``, ``sequences/``, ``skeleton.npz``,
    ``stats.npz``). Tests that modify a cache work on a copy of it.
    """
    from had_lightning.data.cache import prepare
    from had_lightning.data.splits import load_split

    out = tmp_path_factory.mktemp("bundled_cache")
    with torch_threads(1):
        report = prepare([mocap_root], out, load_split(BUNDLED_SPLIT), progress=False)
    if not report.usable:
        pytest.fail(f"prepare converted nothing from {mocap_root}", pytrace=False)
    return out

"""Write cmu_bandai2.yaml, cmu_to_bandai2.yaml and bandai2_to_cmu.yaml (the rule is in their headers).

    .venv/bin/python configs/data/splits/make_cmu_bandai2.py [MOCAP_ROOT]

CMU keeps the sides of ``bundled.yaml`` (its val, test and exclusions are copied). For
bandai2 every content x style group (70 of them: 10 contents x 7 styles) is split by clip
id: ids run 1..n in a group, the last ids holding ~10 % of the group's frames go to test
(a clip joins while it overshoots 10 % by less than half its length), the ids before them
holding the next ~10 % to val, the rest to train. Blocks of
consecutive ids keep the takes recorded one after the other (the near-copies) on one
side; every content and every style is in every side. Frames come from the BVH headers.
"""

from __future__ import annotations

import re
import sys
import zipfile
from collections import defaultdict
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
MEMBER = re.compile(r"^data/dataset-2_(?P<content>.+)_(?P<style>[a-z]+)_(?P<id>\d+)\.bvh$")
SHARE = 0.10  # of each group's frames, for val and for test


def bandai2_sides(archive: Path) -> dict[str, str]:
    groups: dict[tuple[str, str], list[tuple[int, str, int]]] = defaultdict(list)
    with zipfile.ZipFile(archive) as z:
        for name in z.namelist():
            match = MEMBER.match(name)
            if match is None:
                continue
            head = z.open(name).read().decode("utf-8", "replace")
            frames = int(re.search(r"Frames:\s*(\d+)", head).group(1))
            take = "bandai2/" + name[: -len(".bvh")]
            groups[(match["content"], match["style"])].append((int(match["id"]), take, frames))
    sides = {}
    for clips in groups.values():
        clips.sort()
        total = sum(f for _, _, f in clips)
        held, side = 0, "test"
        for _, take, frames in reversed(clips):  # from the last id down
            if side != "train" and held + frames / 2 > SHARE * total:  # the clip would overshoot by more than half
                side, held = ("val" if side == "test" else "train"), 0
            sides[take] = side
            held += frames
    return sides


HEADER = """# {title}
# Written by make_cmu_bandai2.py (run it again to rebuild); take ids as `data prepare` makes
# them from the mocap root (../shared/data/mocap): cmu/... and bandai2/data/<clip>.
#
# CMU: the sides of bundled.yaml (salsa partners together, AMASS protocol-1 sides kept,
# duplicates and broken takes excluded), so CMU test numbers compare with the old ones.
# bandai2 (Bandai-Namco-Research-Motiondataset-2, CC BY-NC 4.0, non-commercial): no actor
# id in the names, so each content x style group (10 contents x 7 styles) is split by clip
# id: the last ids holding ~10 % of the group's frames are test, the ids before them
# holding the next ~10 % are val, the rest train. Blocks of consecutive ids keep takes
# recorded one after the other (near-copies) on one side, and every content and style is
# in every side.
{extra}"""


def main(root: Path) -> None:
    bundled = yaml.safe_load((HERE / "bundled.yaml").read_text())
    b2 = bandai2_sides(root / "bandai2" / "data.zip")
    b2_side = {s: sorted(t for t, v in b2.items() if v == s) for s in ("train", "val", "test")}
    cmu_exclude = dict(bundled["exclude"])
    write("cmu_bandai2.yaml", HEADER.format(title="CMU + bandai2, about 80/10/10 of the minutes by take (the default split).", extra=""), {
        "default": "train",
        "val": bundled["val"] + b2_side["val"],
        "test": bundled["test"] + b2_side["test"],
        "exclude": cmu_exclude,
    })
    cmu_test_out = {t: "a CMU test take: this split tests on bandai2" for t in bundled["test"]}
    write("cmu_to_bandai2.yaml", HEADER.format(
        title="Cross-dataset (Table 5): train and validate on CMU, test on bandai2's test takes.",
        extra="# Here: CMU's train and val takes as above (its test takes unused); bandai2's test takes\n"
              "# only (its train and val takes unused).\n"), {
        "default": "none",
        "folders": {"train": ["cmu"]},
        "val": bundled["val"],
        "test": b2_side["test"],
        "exclude": {**cmu_exclude, **cmu_test_out},
    })
    b2_test_out = {t: "a bandai2 test take: this split tests on CMU" for t in b2_side["test"]}
    write("bandai2_to_cmu.yaml", HEADER.format(
        title="Cross-dataset (Table 5): train and validate on bandai2, test on CMU's test takes.",
        extra="# Here: bandai2's train and val takes as above (its test takes unused); CMU's test takes\n"
              "# only (its other takes unused).\n"), {
        "default": "none",
        "folders": {"train": ["bandai2"]},
        "val": b2_side["val"],
        "test": bundled["test"],
        "exclude": b2_test_out,
    })


def write(name: str, header: str, data: dict) -> None:
    (HERE / name).write_text(header + yaml.safe_dump(data, sort_keys=False, width=120))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE.parents[3] / "shared" / "data" / "mocap")

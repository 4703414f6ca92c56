"""Regenerate ``tracking_salsa.csv``: 6 s of the three trackers of a test-split take.

    python examples/make_tracking_example.py [--model had_default | RUN | CKPT]

The trackers are measured on the model's skeleton, as ``reconstruct --from-mocap`` does,
and written in the ``amass`` convention (Z-up, right-handed), 60 fps.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import had_lightning
from had_lightning.apps.reconstruct import tracking_from_mocap
from had_lightning.apps.tracking_io import write_tracking

HERE = Path(__file__).resolve().parent
TAKE = HERE.parents[1] / "shared" / "data" / "mocap" / "cmu" / "bvh" / "daz" / "salsa" / "05.bvh"  # a test-split take
START_S, SECONDS = 10.0, 6.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--take", default=str(TAKE))
    parser.add_argument("--model", default="had_default",
                        help="whose skeleton to measure on: a name under pretrained/, a run folder or a .ckpt")
    parser.add_argument("--out", default=str(HERE / "tracking_salsa.csv"))
    args = parser.parse_args()
    offsets = had_lightning.load_pretrained(args.model).offsets.double()
    tracking, _ = tracking_from_mocap(args.take, offsets)
    first, count = int(START_S * tracking.fps), int(SECONDS * tracking.fps) + 1
    part = slice(first, first + count)
    time = (tracking.time[part] - tracking.time[first]).numpy()
    write_tracking(args.out, time, tracking.positions[part].numpy(), tracking.quaternions()[part].numpy())
    print(f"{args.out}: {count} frames from {args.take} at {START_S:g} s")


if __name__ == "__main__":
    main()

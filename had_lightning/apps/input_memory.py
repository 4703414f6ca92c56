"""How much memory ``reconstruct``'s input stage takes: ``python -m had_lightning.apps.input_memory FILE.csv``.

The input stage is everything before the model: reading the tracking file, its checks
and repairs, and the input rows of every window as ``reconstruct_chunks`` builds them.
Prints one JSON line: the frames and the growth of the process's peak resident memory
over the stage (bytes; Linux ``VmHWM``, reset first through ``/proc/self/clear_refs``). Run it
with ``MALLOC_MMAP_THRESHOLD_=65536``: glibc's moving threshold otherwise keeps freed blocks
resident at random. Measured so (one thread, 2-core machine): 32.2 MB for a 10-minute take
(36 000 frames) and 32.2 MB for 100 minutes streamed; 47.7 MB and 292 MB read whole.
``--whole`` measures the in-memory path instead (``read_tracking`` + ``tracking_from_arrays``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

#: Rows of input built at a time, as ``reconstruct_chunks`` builds them (64 windows of 196).
ROWS_PER_CHUNK = 64 * 196


def _status(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise OSError(f"no {key} in /proc/self/status")


def measure(path: str, whole: bool = False, rows_per_chunk: int = ROWS_PER_CHUNK) -> dict:
    """Frames and peak-memory growth (bytes) of the input stage on ``path`` (module doc), the
    input rows built ``rows_per_chunk`` at a time (64 windows of the model's N)."""
    import torch

    from .reconstruct import _sparse_rows

    torch.set_num_threads(1)
    Path("/proc/self/clear_refs").write_text("5")  # reset the peak to the current resident size
    before = _status("VmRSS")
    if whole:
        from .api import tracking_from_arrays
        from .tracking_io import read_tracking

        raw = read_tracking(path)
        tracking = tracking_from_arrays(raw.time, raw.positions, raw.quaternions, source=raw.source)
        del raw
    else:
        from .tracking_stream import StreamedTracking, csv_blocks

        tracking = StreamedTracking(csv_blocks(path), path)
    rows = tracking.num_frames - 1
    for lo in range(0, rows, rows_per_chunk):
        _sparse_rows(tracking, lo, min(rows, lo + rows_per_chunk))
    return {"frames": tracking.num_frames, "peak_growth_bytes": _status("VmHWM") - before}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv")
    parser.add_argument("--whole", action="store_true", help="the in-memory path (read_tracking + tracking_from_arrays)")
    parser.add_argument("--rows-per-chunk", type=int, default=ROWS_PER_CHUNK,
                        help=f"input rows built at a time (default {ROWS_PER_CHUNK}: 64 windows of 196)")
    args = parser.parse_args()
    print(json.dumps(measure(args.csv, args.whole, args.rows_per_chunk)))


if __name__ == "__main__":
    main()

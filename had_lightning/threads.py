"""Run a block with a given number of torch threads, restoring the previous count after."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import torch


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """On this 2-core class of machine one thread is often faster when another job runs
    beside us (OpenMP's spinning waits on it): used by ``data prepare``, benches and tests."""
    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)

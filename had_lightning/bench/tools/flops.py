"""FLOPs as PyTorch's FLOP counter sees them (matmuls, convolutions, attention)."""

from __future__ import annotations

from typing import Any, Callable

import torch
from torch.utils.flop_counter import FlopCounterMode


def count_flops(call: Callable[[], Any]) -> int:
    """FLOPs (a multiply-add is 2) of one ``call``, counted by ``FlopCounterMode``.

    The fused fast path of ``nn.TransformerEncoderLayer`` (one opaque op in eval mode) is
    switched off while counting, so AvatarPoser's matmuls are seen; outside the count it
    is restored.
    """
    fast_path = torch.backends.mha.get_fastpath_enabled()
    torch.backends.mha.set_fastpath_enabled(False)
    try:
        with FlopCounterMode(display=False) as counter:
            call()
    finally:
        torch.backends.mha.set_fastpath_enabled(fast_path)
    return int(counter.get_total_flops())

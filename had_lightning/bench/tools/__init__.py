"""The bench's instruments, shared by every measurement: how a call is timed (``timing``:
interleaved rounds, medians, percentiles), how its work is counted (``flops``: PyTorch's FLOP
counter), what the FLOP rates are read against (``matmul_peak``: this machine's square-matmul
peak per dtype), and what is timed (``subjects``: each method at a named size with random
weights, random tracker input). Nothing here measures a question of its own."""

"""The toy problem the sampler tests share (tests/test_diffusion.py, tests/test_inpaint.py)."""

import torch

from had_lightning.diffusion import NoiseSchedule, ScheduleConfig

K = 6  # toy motion size; the first half plays the upper body
MASK = torch.tensor([True, True, True, False, False, False])
COND = torch.zeros(2, 4, 3)  # (B, N, C)
SCHEDULE = NoiseSchedule.from_config(ScheduleConfig())

"""What making poses costs: ``inference``'s predictors timed, counted and profiled.

Each file answers one question (random weights unless it says otherwise: a network's cost
does not depend on them):

* ``offline_cost``: what does one pose cost offline, per method and size (ms, FLOPs, peak share)?
* ``cost_scaling``: how does that cost follow the windows per call, and HAN's size?
* ``online_latency``: what does one new frame cost online (sliding window, one thread)?
* ``operating_points``: HAD at each sampler R against AGRoL offline: cost and val accuracy
  (runnable alone: ``python -m had_lightning.bench.sampling.operating_points``);
* ``online_frontier``: online latency by trained window N, R and backend;
* ``compile_payoff``: does ``torch.compile`` pay for its compile time, after how many windows?
* ``bf16_accuracy``: what does bf16 inference cost in the protocol's metrics?
* ``vmapped_pair``: are PMR's two HAN calls faster as one vmapped call?
* ``kernel_swaps``: the kernel swaps behind the speed work, against what they replaced;
* ``time_by_op``: where a sampler's time goes (matmuls against the rest);
* ``roofline``: the figure, achieved FLOP/s of each call against the matmul peak;
* ``arm_ik_cost``: what the arm IK (``geometry.solve_arms``) adds per pose;
* ``join_seams``: the offline joins (blend, inpaint) of a trained model: seams at the window
  boundaries, MPJPE and the cost per frame (``bench --joins``).
"""

# AvatarPoser (protocol.md): Transformer over a causal 40-frame window; L1 rotation +
# L1 FK position + 0.02 x L1 global orientation; batch 256, Adam lr 1e-4, halved every 60k steps.
name: avatarposer
method: avatarposer
run_dir: runs/avatarposer
data: {batch_size: 256}
train:
  # torch.compile slows AvatarPoser's step (0.65x in one process, bench.json "training_ways"):
  # it trains eager, in fit's two processes (1.74x one process's samples/s).
  compile: false
  optim: {optimizer: adam, lr: 1.0e-4, decay_every: 60000, decay_factor: 0.5}

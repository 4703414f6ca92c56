# AGRoL-MLP (protocol.md): AGRoL's blocks without diffusion, sparse input -> motion, Adam.
# No wrists' FK term (the default's hand_weight 10): on the default data at 2048 steps it cost
# AGRoL-MLP +5.35 cm MPJPE and +22 jitter for -1.2 cm of hand PE (RESULTS.md "Shipped: the
# wrists' term"). Not diagnosed; its 6D loss is on real rotations, not normalised ones, so
# the same weight may weigh more against it.
name: agrol_mlp
method: agrol_mlp
run_dir: runs/agrol_mlp
agrol: {latent_dim: 512, num_blocks: 12}
data: {batch_size: 256}
train:
  optim: {optimizer: adam, lr: 3.0e-4}
  position_loss: {weight: 0.0, hand_weight: 0.0}

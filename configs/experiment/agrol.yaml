# AGRoL (protocol.md): 12 blocks x 512, cosine schedule, T = 1000, x0 loss,
# AdamW lr 3e-4, weight decay 1e-4, batch 256, lr / 30 after 225k steps, no gradient clip; 5 test steps.
name: agrol
method: agrol
run_dir: runs/agrol
agrol: {latent_dim: 512, num_blocks: 12}
data: {batch_size: 256}
train:
  optim: {optimizer: adamw, lr: 3.0e-4, weight_decay: 1.0e-4, decay_every: 225000, decay_factor: 0.0333333, grad_clip: 0}

# The paper's sizes, for a GPU (Sec. 4.3 and protocol.md): D = 512, N = 196, batch 256,
# T = 1000, R = 8 with 25 % PMR, Adam lr 3e-4. HAN's open sizes are the HANConfig
# defaults (see models/han.py for each choice and why).
name: had_paper
run_dir: runs/had_paper
han: {latent_dim: 512, ife_blocks: 4, hmr_dim: 256}
data: {window: 196, batch_size: 256, samples_per_epoch: 65536, num_workers: 4}
schedule: {steps: 1000}
sampler: {steps: 8, pmr_share: 0.25}
train:
  max_epochs: 100
  optim: {lr: 3.0e-4}
trainer: {accelerator: auto}

# The paper's sizes, for a GPU (Sec. 4.3 and protocol.md): D = 512, N = 196, batch 256,
# T = 1000, R = 8 with 25 % PMR. HAN's open sizes are the HANConfig defaults (see
# models/han.py for each choice and why). The optimiser is AGRoL's recipe, the one the paper
# builds on: lr 3e-4, / 30 after 225k steps, 300k steps in all. data.batch_size is the
# optimiser's batch over every process: trainer.devices=8 gives 32 windows a GPU.
name: had_paper
run_dir: runs/had_paper
han: {latent_dim: 512, ife_blocks: 4, hmr_dim: 256}
data: {window: 196, batch_size: 256, samples_per_epoch: 65536, num_workers: 4}
schedule: {steps: 1000}
sampler: {steps: 8, pmr_share: 0.25}
train:
  max_epochs: -1
  max_steps: 300000
  checkpoint_every_n_steps: 2000
  optim: {lr: 3.0e-4, decay_every: 225000, decay_factor: 0.0333333}
eval: {every_n_epochs: 16}
trainer: {accelerator: auto}

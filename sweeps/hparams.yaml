# TPE over HAN's learning rate, width D, IFE depth M and TFP scales S, with median pruning
# on val MPJPE after each validation of the HAD callback. Trains the HAN pair at the main
# job's CPU sizes otherwise, 6 epochs (~4 min a trial on 2 cores; a pruned trial stops early).
name: hparams
kind: train
table: ""
metric: mpjpe
direction: minimize
sampler: tpe
n_trials: 24
seeds: [0]
pruner: {kind: median, n_startup_trials: 4, n_warmup_steps: 1}
overrides: [trainer.enable_progress_bar=false, train.max_epochs=6, eval.every_n_epochs=3, train.position_loss.hand_weight=0.0]
space:
  train.optim.lr: {low: 1.0e-4, high: 3.0e-3, log: true}
  han.latent_dim: {choices: [96, 128, 192, 256]}
  han.ife_blocks: {low: 1, high: 4, int: true}
  han.tfp_scales: {choices: [[2], [2, 4], [2, 4, 8]]}

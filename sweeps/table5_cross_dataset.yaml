# Table 5 on the bundled data: folds by motion type, HAD and AGRoL side by side.
# Each fold trains on two of three motion types and tests on the third, as the paper's
# AMASS folds train on two of CMU/BMLrub/HDM05 (sweeps/table5_cross_dataset_amass.yaml):
#   dance      daz/salsa, daz/indian                      (17.7 min)
#   athletic   daz/martial, asfamc 01 playground, 11 kick  (10.2 min)
#   locomotion asfamc 02 walks/runs, max 131 stylised walks (2.2 min)
# Each fold has its own cache (prepared on first use, ~45 s). CPU sizes: HAD as `make fit`,
# AGRoL with config.py's CPU width (256 x 6) and the main job's batch; 6 epochs a trial.
# One fold (6 trials) took 15.8 min with --workers 2 on 2 cores (locomotion, RESULTS.md).
name: table5_cross_dataset
kind: train
table: table5
metric: mpjpe
direction: minimize
sampler: grid
seeds: [0, 1, 2]
overrides: [trainer.enable_progress_bar=false, train.max_epochs=6, eval.every_n_epochs=3, train.position_loss.hand_weight=0.0]
space:
  method:
    had: [method=had]
    agrol: [experiment=agrol, method=agrol, agrol.latent_dim=256, agrol.num_blocks=6, data.batch_size=64]
  fold:
    locomotion: [data.split=configs/data/splits/bundled_motion_locomotion.yaml, data.cache_dir=cache/bundled_motion_locomotion]
    athletic: [data.split=configs/data/splits/bundled_motion_athletic.yaml, data.cache_dir=cache/bundled_motion_athletic]
    dance: [data.split=configs/data/splits/bundled_motion_dance.yaml, data.cache_dir=cache/bundled_motion_dance]
